//! The test's own model of what the albedo AOV of a textured plane must be: glTF sampling
//! written independently of bounce (integer wrap arithmetic, f64), evaluated at exactly the
//! points the kernel's camera rays hit (the pixel jitter comes from the CPU twin of the
//! kernel's Sobol sampler).

use std::path::Path;

use bounce::film::{Aov, FilmState};
use bounce::harness::sobol;
use bounce::render::{self, PreparedScene, RenderSettings};
use serde_json::Value;

use super::plane::{Plane, Texels};
use crate::common;

/// glTF sampler enums.
pub const NEAREST: u32 = 9728;
pub const LINEAR: u32 = 9729;
pub const REPEAT: u32 = 10497;
pub const MIRRORED_REPEAT: u32 = 33648;
pub const CLAMP_TO_EDGE: u32 = 33071;

/// The albedo comparison's tolerance per channel. The kernel's hit point and UV carry f32
/// rounding of a few ulps (UVs here are below 4: about 1e-6); a bilinear texture changes by at
/// most one unit per texel, i.e. by `width` per UV unit (16 here), so UV rounding moves it by
/// under 2e-5. The sRGB curve's pow is within a few ulps (Vulkan's precision rules), far below.
pub const TOLERANCE: f64 = 2e-5;

fn srgb_decode(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn wrap(i: i64, n: i64, mode: u32) -> i64 {
    match mode {
        CLAMP_TO_EDGE => i.clamp(0, n - 1),
        MIRRORED_REPEAT => {
            let m = i.rem_euclid(2 * n);
            if m >= n {
                2 * n - 1 - m
            } else {
                m
            }
        }
        _ => i.rem_euclid(n),
    }
}

fn field(sampler: &Value, key: &str, default: u32) -> u32 {
    sampler
        .get(key)
        .and_then(Value::as_u64)
        .map_or(default, |v| v as u32)
}

/// Texel (x, y) after wrapping; rgb sRGB-decoded when `srgb` (alpha is always linear).
fn texel(image: &Texels, sampler: &Value, x: i64, y: i64, srgb: bool) -> [f64; 4] {
    let x = wrap(x, i64::from(image.width), field(sampler, "wrapS", REPEAT));
    let y = wrap(y, i64::from(image.height), field(sampler, "wrapT", REPEAT));
    let t = image.texels[(y * i64::from(image.width) + x) as usize];
    let c = |i: usize| f64::from(t[i]) / 255.0;
    let rgb = |i: usize| if srgb { srgb_decode(c(i)) } else { c(i) };
    [rgb(0), rgb(1), rgb(2), c(3)]
}

/// glTF 2.0 texture sampling at `uv`: nearest or bilinear between texel centres.
pub fn sample(image: &Texels, sampler: &Value, uv: [f64; 2], srgb: bool) -> [f64; 4] {
    let (w, h) = (f64::from(image.width), f64::from(image.height));
    if field(sampler, "magFilter", LINEAR) == NEAREST {
        return texel(
            image,
            sampler,
            (uv[0] * w).floor() as i64,
            (uv[1] * h).floor() as i64,
            srgb,
        );
    }
    let (fx, fy) = (uv[0] * w - 0.5, uv[1] * h - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0, fy - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let mut out = [0.0; 4];
    for (dx, dy, weight) in [
        (0, 0, (1.0 - tx) * (1.0 - ty)),
        (1, 0, tx * (1.0 - ty)),
        (0, 1, (1.0 - tx) * ty),
        (1, 1, tx * ty),
    ] {
        let t = texel(image, sampler, x0 + dx, y0 + dy, srgb);
        for c in 0..4 {
            out[c] += weight * t[c];
        }
    }
    out
}

/// The range a quantity can take near a nearest-filter texel edge: evaluating `f` at UVs
/// nudged by +-`delta` covers both sides when the kernel's rounding lands on the other one.
pub fn range_near(
    f: &dyn Fn([f64; 2]) -> [f64; 3],
    uv: [f64; 2],
    delta: f64,
) -> ([f64; 3], [f64; 3]) {
    let mut lo = f(uv);
    let mut hi = lo;
    for du in [-delta, 0.0, delta] {
        for dv in [-delta, 0.0, delta] {
            let v = f([uv[0] + du, uv[1] + dv]);
            for c in 0..3 {
                lo[c] = lo[c].min(v[c]);
                hi[c] = hi[c].max(v[c]);
            }
        }
    }
    (lo, hi)
}

/// Renders the first-hit albedo of the scene at `path` (`size`², `spp` samples).
pub fn render_albedo(path: &Path, size: u32, spp: u32) -> (Vec<[f32; 3]>, PreparedScene) {
    render_albedo_with(path, size, spp, true)
}

/// As [`render_albedo`], with texture filtering by the rays' footprints on or off.
pub fn render_albedo_with(
    path: &Path,
    size: u32,
    spp: u32,
    texture_lod: bool,
) -> (Vec<[f32; 3]>, PreparedScene) {
    let prepared = PreparedScene::load(path).unwrap_or_else(|e| panic!("{e}"));
    let settings = RenderSettings {
        width: Some(size),
        height: Some(size),
        spp,
        max_bounces: 0,
        aovs: vec![Aov::Albedo],
        texture_lod,
        ..RenderSettings::default()
    };
    let (camera, (w, h)) = prepared.camera(&settings).unwrap();
    let context = common::gpu();
    let gpu_scene = prepared.upload(&context).unwrap();
    let state = FilmState::new(w, h, true, false);
    let (state, _) = render::render_state(
        &context,
        &gpu_scene,
        &camera,
        &settings,
        state,
        &mut render::Quiet,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let sums = state.aovs.unwrap();
    let n = state.samples_done as f32;
    let albedo = sums
        .albedo_depth
        .iter()
        .map(|a| [a[0] / n, a[1] / n, a[2] / n])
        .collect();
    (albedo, prepared)
}

/// The point of the plane z = 0 that sample `s` of pixel (px, py) sees: the kernel's camera
/// ray (shaders/lib/camera.wgsl) with the kernel's jitter.
fn hit_point(prepared: &PreparedScene, size: u32, px: u32, py: u32, s: u32) -> (f64, f64) {
    let settings = RenderSettings::default();
    let (camera, _) = prepared.camera(&settings).unwrap();
    let [o, r, u, f] = camera.gpu_vectors(1.0).map(|v| v.map(f64::from));
    let pixel = py * size + px;
    let [jx, jy] = sobol::Sampler::for_sample(pixel, s, settings.seed).next_2d();
    let ndc_x = (f64::from(px) + f64::from(jx)) / f64::from(size) * 2.0 - 1.0;
    let ndc_y = (f64::from(py) + f64::from(jy)) / f64::from(size) * 2.0 - 1.0;
    let d: [f64; 3] = std::array::from_fn(|i| f[i] + ndc_x * r[i] - ndc_y * u[i]);
    let t = -o[2] / d[2];
    (o[0] + t * d[0], o[1] + t * d[1])
}

/// Checks every pixel's albedo against the mean over its samples of `albedo_at(x, y)`
/// (bounded by `range_at` where a sample sits on a discontinuity).
pub fn check_albedo(
    what: &str,
    gpu: &[[f32; 3]],
    prepared: &PreparedScene,
    size: u32,
    spp: u32,
    range_at: &dyn Fn(f64, f64) -> ([f64; 3], [f64; 3]),
) {
    let mut worst = 0.0f64;
    for py in 0..size {
        for px in 0..size {
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for s in 0..spp {
                let (x, y) = hit_point(prepared, size, px, py, s);
                let (l, h) = range_at(x, y);
                for c in 0..3 {
                    lo[c] += l[c] / f64::from(spp);
                    hi[c] += h[c] / f64::from(spp);
                }
            }
            let got = gpu[(py * size + px) as usize];
            for c in 0..3 {
                let g = f64::from(got[c]);
                let miss = (lo[c] - g).max(g - hi[c]).max(0.0);
                worst = worst.max(miss);
                assert!(
                    miss <= TOLERANCE,
                    "{what}: pixel ({px}, {py}) channel {c}: {g} outside [{}, {}]",
                    lo[c],
                    hi[c]
                );
            }
        }
    }
    println!("{what}: worst deviation beyond the expected range {worst:.2e}");
}

/// The albedo model of `plane`'s base colour texture: factor × texture (through `transform`
/// of the UV set `set`) × COLOR_0, with `texels` as the image's decoded content.
pub fn plane_albedo<'a>(
    plane: &'a Plane,
    texels: &Texels,
    set: u32,
    transform: [[f64; 3]; 2],
) -> impl Fn(f64, f64) -> ([f64; 3], [f64; 3]) + 'a {
    let texels = texels.clone();
    move |x, y| {
        let uv = plane.uv_at(set, x, y);
        let st = [
            transform[0][0] * uv[0] + transform[0][1] * uv[1] + transform[0][2],
            transform[1][0] * uv[0] + transform[1][1] * uv[1] + transform[1][2],
        ];
        let color = plane.color_at(x, y);
        let factor = plane.base_color_factor;
        let f = |st: [f64; 2]| {
            let t = sample(&texels, &plane.sampler, st, true);
            std::array::from_fn(|c| f64::from(factor[c]) * t[c] * color[c])
        };
        if field(&plane.sampler, "magFilter", LINEAR) == NEAREST {
            // A texel edge is a discontinuity: look on both sides of it.
            let delta = 1e-4 / f64::from(texels.width.min(texels.height));
            range_near(&f, st, delta)
        } else {
            let v = f(st);
            (v, v)
        }
    }
}

/// The identity UV transform.
pub const IDENTITY: [[f64; 3]; 2] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
