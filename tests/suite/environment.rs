//! Environment maps: the lookup convention and bilinear filter, the sampling distribution
//! against its own pdf (chi-square, through the real WGSL in shaders/env_test.wgsl), a
//! uniform map sampled uniformly, a furnace under a uniform map, camera visibility, the three
//! light-sampling strategies agreeing under a sky with a sun, and the bundled outdoor scene
//! against a Mitsuba 3 reference (scripts/reference_sky.py).

use std::f64::consts::PI;
use std::path::Path;

use bounce::gpu::{Buffer, BufferBinding, Context, Pipeline, Table, TableBinding};
use bounce::gpu_types::Environment;
use bounce::harness::TempFile;
use bounce::kernels::ENV_TEST;
use bounce::lower::EnvironmentArrays;
use bounce::output::{read_exr, write_exr, Image};
use bounce::render::{self, PreparedScene, RenderSettings, Sampling};
use bounce::scene::{EnvironmentMap, EnvironmentSettings};

use crate::common;
use crate::common::stats::{chi_square_pooled, Pooling};

/// Mirror of the kernel's `EnvTestParams`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    env: Environment,
    count: u32,
    seed: u32,
    mode: u32,
    _pad: u32,
}

const SAMPLE: u32 = 0;
const EVALUATE: u32 = 1;

/// A map on the device, rotated by `degrees`, for the test kernel.
struct DeviceMap {
    env: Environment,
    texels: Table,
    cdf: Buffer,
}

impl DeviceMap {
    fn new(context: &Context, map: &EnvironmentMap, degrees: f64) -> DeviceMap {
        let arrays = EnvironmentArrays::new(map);
        let radians = degrees.to_radians();
        DeviceMap {
            env: Environment {
                width: map.width,
                height: map.height,
                rotation_cos: radians.cos() as f32,
                rotation_sin: radians.sin() as f32,
                pmf: 1.0,
                ..Environment::default()
            },
            texels: context
                .upload_table("env texels", bytemuck::cast_slice(&arrays.texels))
                .unwrap(),
            cdf: context
                .upload("env cdf", bytemuck::cast_slice(&arrays.cdf))
                .unwrap(),
        }
    }

    /// Runs the kernel over `count` items; returns its two result entries per item.
    fn run(
        &self,
        context: &Context,
        mode: u32,
        count: u32,
        directions: &[[f32; 4]],
    ) -> Vec<[f32; 4]> {
        let pipeline = Pipeline::new(context, &ENV_TEST).unwrap();
        let results = context
            .zeroed("env results", 32 * u64::from(count))
            .unwrap();
        let dirs = context
            .upload(
                "env directions",
                bytemuck::cast_slice(&directions_or_one(directions)),
            )
            .unwrap();
        let group = pipeline
            .bind_group_with_tables(
                0,
                &[
                    BufferBinding::whole("env_results", &results),
                    BufferBinding::whole("env_directions", &dirs),
                    BufferBinding::whole("env_cdf", &self.cdf),
                ],
                &[TableBinding {
                    name: "light_table",
                    table: &self.texels,
                }],
            )
            .unwrap();
        let params = Params {
            env: self.env,
            count,
            seed: 7,
            mode,
            _pad: 0,
        };
        let groups = count.div_ceil(ENV_TEST.workgroup_size[0]);
        pipeline
            .dispatch(context, &group, bytemuck::bytes_of(&params), [groups, 1, 1])
            .unwrap();
        bytemuck::pod_collect_to_vec(&context.download(&results).unwrap()[..32 * count as usize])
    }

    fn sample(&self, context: &Context, count: u32) -> Vec<[f32; 4]> {
        self.run(context, SAMPLE, count, &[])
    }

    /// (radiance, pdf) at each direction.
    fn evaluate(&self, context: &Context, directions: &[[f32; 4]]) -> Vec<([f32; 3], f32)> {
        let out = self.run(context, EVALUATE, directions.len() as u32, directions);
        out.chunks(2)
            .map(|pair| ([pair[0][0], pair[0][1], pair[0][2]], pair[0][3]))
            .collect()
    }
}

fn directions_or_one(directions: &[[f32; 4]]) -> Vec<[f32; 4]> {
    if directions.is_empty() {
        vec![[0.0; 4]]
    } else {
        directions.to_vec()
    }
}

fn map_of(width: u32, height: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> EnvironmentMap {
    let texels = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let [r, g, b] = f(x, y);
            [r, g, b, 0.0]
        })
        .collect();
    EnvironmentMap::from_texels(Path::new("test.exr"), width, height, texels).unwrap()
}

/// A sky: a gradient varying in both directions, a bright 2x2-texel sun, and a black
/// lower quarter (where the pdf must be zero).
fn test_sky() -> EnvironmentMap {
    map_of(64, 32, |x, y| {
        if y >= 24 {
            return [0.0; 3];
        }
        if (10..12).contains(&x) && (6..8).contains(&y) {
            return [500.0, 450.0, 400.0];
        }
        let g = 0.2 + 0.8 * y as f32 / 24.0 + 0.3 * (x as f32 * 0.3).sin().abs();
        [0.5 * g, 0.7 * g, g]
    })
}

/// World direction of polar angle theta (from +Y) and azimuth phi = atan2(z, x).
fn direction(theta: f64, phi: f64) -> [f32; 4] {
    [
        (theta.sin() * phi.cos()) as f32,
        theta.cos() as f32,
        (theta.sin() * phi.sin()) as f32,
        0.0,
    ]
}

#[test]
fn lookups_follow_the_three_js_lat_long_convention_and_filter_bilinearly() {
    // Every texel distinct, so a misplaced lookup cannot pass by accident.
    let map = map_of(8, 4, |x, y| [x as f32, y as f32, (x * 10 + y) as f32 + 1.0]);
    let texel = |x: u32, y: u32| {
        let t = map.texels[(x + y * map.width) as usize];
        [t[0], t[1], t[2]]
    };
    let context = common::gpu();
    for degrees in [0.0, 90.0, -37.0] {
        let device = DeviceMap::new(&context, &map, degrees);
        // Texel (x, y) is centred at u = (x + .5)/8, v = (y + .5)/4: theta = pi v,
        // phi_map = 2 pi (u - .5); the world direction is turned by +degrees, which
        // lowers phi = atan2(z, x) by the same angle.
        let mut dirs = Vec::new();
        let mut expected = Vec::new();
        for y in 0..4 {
            for x in 0..8 {
                let theta = PI * (y as f64 + 0.5) / 4.0;
                let phi = 2.0 * PI * ((x as f64 + 0.5) / 8.0 - 0.5) - degrees.to_radians();
                dirs.push(direction(theta, phi));
                expected.push(texel(x, y));
                // Half-way to the next column (wrapping at the seam): the mean of the two.
                let phi_mid = phi + 2.0 * PI * 0.5 / 8.0;
                dirs.push(direction(theta, phi_mid));
                let (a, b) = (texel(x, y), texel((x + 1) % 8, y));
                expected.push([
                    0.5 * (a[0] + b[0]),
                    0.5 * (a[1] + b[1]),
                    0.5 * (a[2] + b[2]),
                ]);
            }
        }
        let got = device.evaluate(&context, &dirs);
        for (i, ((rgb, _), want)) in got.iter().zip(&expected).enumerate() {
            for c in 0..3 {
                assert!(
                    (rgb[c] - want[c]).abs() <= 2e-3 * want[c].abs().max(1.0),
                    "rotation {degrees}, lookup {i}: {rgb:?} vs {want:?}"
                );
            }
        }
    }
    // The named axes: +X looks up u = 0.5, +Z u = 0.75, -Z u = 0.25, +Y the top row.
    let device = DeviceMap::new(&context, &map, 0.0);
    let axes = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
    ];
    let got = device.evaluate(&context, &axes);
    // Between rows 1 and 2 at the equator, the boundary of columns 3|4, 5|6, 1|2; the
    // zenith clamps to row 0 (red = column, green = row).
    let lerp = |a: [f32; 3], b: [f32; 3]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let mid4 = |x0: u32| {
        let top = lerp(texel(x0, 1), texel(x0 + 1, 1));
        let bottom = lerp(texel(x0, 2), texel(x0 + 1, 2));
        [(top[0] + bottom[0]) / 2.0, (top[1] + bottom[1]) / 2.0]
    };
    for (i, want) in [mid4(3), mid4(5), mid4(1)].iter().enumerate() {
        let rgb = got[i].0;
        assert!(
            (rgb[0] - want[0]).abs() < 1e-3 && (rgb[1] - want[1]).abs() < 1e-3,
            "axis {i}: {rgb:?} vs {want:?}"
        );
    }
    assert!(
        got[3].0[1].abs() < 1e-6,
        "the zenith is row 0: {:?}",
        got[3].0
    );
}

#[test]
fn sampled_directions_follow_the_pdf_chi_square() {
    let map = test_sky();
    // 45 degrees is 8 of 64 columns: the histogram cells (each a quarter of a texel cell)
    // then line up with the texel cells, inside which pdf * sin(theta) is constant, so the
    // expected count of a cell is exactly its centre's pdf times the cell's measure.
    let degrees = 45.0;
    let (theta_bins, phi_bins) = (64usize, 128usize);
    let n: u32 = 1 << 20;
    let context = common::gpu();
    let device = DeviceMap::new(&context, &map, degrees);
    let samples = device.sample(&context, n);

    let mut observed = vec![0u64; theta_bins * phi_bins];
    let mut mismatched = 0;
    for pair in samples.chunks(2) {
        let [x, y, z, pdf] = pair[0];
        assert!(pdf > 0.0, "a sample with pdf {pdf}");
        // A lookup of the sampled direction must find the cell it was drawn from (up to
        // rounding at the cell edges), or next-event estimation and MIS would disagree.
        if (f64::from(pair[1][3]) / f64::from(pdf) - 1.0).abs() > 1e-3 {
            mismatched += 1;
        }
        let theta = f64::from(y.clamp(-1.0, 1.0)).acos();
        let phi = f64::from(z).atan2(f64::from(x));
        let ti = ((theta / PI * theta_bins as f64) as usize).min(theta_bins - 1);
        let pi = (((phi + PI) / (2.0 * PI) * phi_bins as f64) as usize).min(phi_bins - 1);
        observed[ti * phi_bins + pi] += 1;
    }

    println!("environment sampling: {mismatched} of {n} lookups found another cell");
    assert!(
        mismatched <= n / 10_000,
        "{mismatched} of {n} samples looked up in another cell"
    );
    let (d_theta, d_phi) = (PI / theta_bins as f64, 2.0 * PI / phi_bins as f64);
    let centres: Vec<[f32; 4]> = (0..theta_bins)
        .flat_map(|t| (0..phi_bins).map(move |p| (t, p)))
        .map(|(t, p)| direction((t as f64 + 0.5) * d_theta, -PI + (p as f64 + 0.5) * d_phi))
        .collect();
    let pdfs = device.evaluate(&context, &centres);
    let expected: Vec<f64> = pdfs
        .iter()
        .enumerate()
        .map(|(i, (_, pdf))| {
            let theta = ((i / phi_bins) as f64 + 0.5) * d_theta;
            f64::from(*pdf) * theta.sin() * d_theta * d_phi * f64::from(n)
        })
        .collect();
    let total: f64 = expected.iter().sum();
    assert!(
        (total / f64::from(n) - 1.0).abs() < 1e-4,
        "the pdf integrates to {}",
        total / f64::from(n)
    );
    let empty = expected.iter().filter(|e| **e == 0.0).count();
    assert!(
        empty >= 64 * 16,
        "the black quarter must have pdf 0 ({empty} empty cells)"
    );
    // Pooled in row order, so sparse cells near the poles form pools of their own.
    let r = chi_square_pooled(&observed, &expected, Pooling::Neighbours);
    println!(
        "environment sampling: chi-square {:.1}, {} dof, p {:.4}",
        r.statistic, r.dof, r.p_value
    );
    // A sample in a cell of pdf 0 makes the statistic infinite and p 0.
    assert!(
        r.p_value >= 0.01,
        "chi-square {} with {} dof: p {} < 0.01",
        r.statistic,
        r.dof,
        r.p_value
    );
}

#[test]
fn a_uniform_map_is_sampled_uniformly_over_the_sphere() {
    let map = map_of(32, 16, |_, _| [1.0; 3]);
    let context = common::gpu();
    let device = DeviceMap::new(&context, &map, 20.0);
    let samples = device.sample(&context, 4096);
    let rows = 16.0;
    for pair in samples.chunks(2) {
        // Each row's weight is sin(theta) at its centre, so within the row the density
        // varies as sin(centre) / sin(theta); times that ratio it is 1/(4 pi) up to the
        // midpoint rule's error over 16 rows (0.16%).
        let [_, y, _, pdf] = pair[0];
        let theta = f64::from(y).acos();
        let row = theta / PI * rows;
        if (row - row.round()).abs() < 1e-5 {
            continue; // on a row boundary, where rounding decides the row
        }
        let centre = (PI * (row.floor().min(rows - 1.0) + 0.5) / rows).sin();
        let uniform = f64::from(pdf) * theta.sin() / centre * 4.0 * PI;
        assert!(
            (uniform - 1.0).abs() < 3e-3,
            "pdf {uniform} x 1/(4 pi) at theta {theta}"
        );
        assert!(
            pair[1][..3].iter().all(|c| (c - 1.0).abs() < 1e-6),
            "{pair:?}"
        );
    }
    // The mean of 1 / pdf estimates the sphere's solid angle.
    let mean: f64 = samples
        .chunks(2)
        .map(|p| 1.0 / f64::from(p[0][3]))
        .sum::<f64>()
        / 4096.0;
    assert!((mean / (4.0 * PI) - 1.0).abs() < 0.01, "solid angle {mean}");
}

/// Writes `map` as an EXR in a temporary directory; returns its path.
fn write_map(test: &str, map: &EnvironmentMap) -> TempFile {
    let dir = common::temp_dir(test);
    let path = dir.join("env.exr");
    let image = Image {
        width: map.width,
        height: map.height,
        pixels: map.texels.iter().map(|t| [t[0], t[1], t[2], 1.0]).collect(),
    };
    write_exr(&path, &image, &Vec::new()).unwrap();
    dir.holding(path)
}

fn render_with(prepared: &PreparedScene, settings: RenderSettings) -> Image {
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

#[test]
fn a_white_sphere_under_a_uniform_map_is_white() {
    // The furnace test, with the background as an importance-sampled map: next-event
    // estimation and MIS are now in play, so the pixels are 1 only in expectation.
    let path = write_map("env-furnace", &map_of(32, 16, |_, _| [1.0; 3]));
    let env = EnvironmentSettings::new(path.to_path_buf());
    let prepared =
        PreparedScene::load_with_environment(&common::scene_path("furnace.gltf"), Some(&env))
            .unwrap();
    let settings = |seed| RenderSettings {
        width: Some(32),
        height: Some(32),
        spp: 64,
        seed,
        environment: Some(env.clone()),
        ..RenderSettings::default()
    };
    let a = render_with(&prepared, settings(1));
    let b = render_with(&prepared, settings(2));
    let (mean, sigma) = common::mean_and_sigma(&a, &b);
    println!("uniform-map furnace: mean {mean} +- {sigma}");
    assert!(sigma > 0.0, "MIS under a map is not zero-variance");
    assert!(
        (mean - 1.0).abs() <= 4.0 * sigma + 1e-6,
        "mean {mean} +- {sigma}"
    );
}

fn outdoor(spp: u32, seed: u32, sampling: Sampling, visible: bool, size: u32) -> Image {
    let settings = RenderSettings {
        sampling,
        ..RenderSettings::default()
    };
    outdoor_scene("outdoor.gltf", spp, seed, visible, size, settings)
}

/// A bundled scene under the bundled sky rotated 30 degrees, as the Mitsuba references are.
fn outdoor_scene(
    scene: &str,
    spp: u32,
    seed: u32,
    visible: bool,
    size: u32,
    settings: RenderSettings,
) -> Image {
    let mut env = EnvironmentSettings::new(common::scene_path("sky.exr"));
    env.rotation_degrees = 30.0;
    env.visible = visible;
    let prepared =
        PreparedScene::load_with_environment(&common::scene_path(scene), Some(&env)).unwrap();
    let settings = RenderSettings {
        width: Some(size),
        height: Some(size),
        spp,
        seed,
        environment: Some(env),
        ..settings
    };
    render_with(&prepared, settings)
}

#[test]
fn a_hidden_map_is_black_to_the_camera_and_still_lights_the_scene() {
    let shown = outdoor(4, 3, Sampling::Mis, true, 32);
    let hidden = outdoor(4, 3, Sampling::Mis, false, 32);
    // The top rows see only sky: black when hidden.
    for (i, (s, h)) in shown
        .pixels
        .iter()
        .zip(&hidden.pixels)
        .take(32 * 3)
        .enumerate()
    {
        assert_eq!(h[..3], [0.0; 3], "pixel {i} of the top rows");
        assert!(common::luminance(*s) > 0.1, "a sky pixel {s:?}");
    }
    let mut ground = 0;
    for (s, h) in shown.pixels.iter().zip(&hidden.pixels) {
        if s == h {
            // Same seed, same paths: the geometry is lit exactly as before.
            ground += 1;
        } else {
            // A pixel with sky in it: only its camera samples that escaped differ.
            assert!((0..3).all(|c| s[c] > h[c]), "{s:?} vs hidden {h:?}");
        }
    }
    assert!(ground > 32 * 16, "{ground} ground pixels");
}

#[test]
fn mis_bsdf_only_and_light_only_agree_under_a_sky_with_a_sun() {
    let modes = [
        (Sampling::Mis, 64),
        (Sampling::Light, 64),
        (Sampling::Bsdf, 1024),
    ];
    common::assert_strategies_agree("outdoor under the sky", &modes, |mode, spp, seed| {
        outdoor(spp, seed, mode, true, 16)
    });
}

#[test]
fn the_outdoor_scene_matches_the_mitsuba_reference() {
    assert_matches_mitsuba("outdoor", 256, RenderSettings::default());
}

/// The rough metal (roughness 0.3, GGX alpha 0.09) against Mitsuba's `roughconductor`. At
/// this roughness the separable Smith term Mitsuba uses and the height-correlated one of the
/// glTF model differ by far less than the noise; the comparison renders the specification's
/// model, without energy compensation, as Mitsuba has none.
#[test]
fn the_rough_metal_sphere_matches_the_mitsuba_reference() {
    let settings = RenderSettings {
        energy_compensation: false,
        ..RenderSettings::default()
    };
    assert_matches_mitsuba("outdoor-metal", 256, settings);
}

/// A smooth glass sphere (ior 1.5, with a volume) against Mitsuba's `dielectric`: refraction,
/// exact Fresnel and total internal reflection, with caustics of the sun on the ground.
#[test]
fn the_glass_sphere_matches_the_mitsuba_reference() {
    assert_matches_mitsuba("outdoor-glass", 512, RenderSettings::default());
}

/// Renders scenes/NAME.gltf twice at `spp` and compares it with tests/data/NAME-sky-ref.exr.
fn assert_matches_mitsuba(name: &str, spp: u32, settings: RenderSettings) {
    let file = format!("tests/data/{name}-sky-ref.exr");
    let (reference, _) = read_exr(&common::repo().join(&file))
        .unwrap_or_else(|e| panic!("{file} (made by scripts/reference_sky.py): {e}"));
    let size = reference.width;
    let scene = format!("{name}.gltf");
    let a = outdoor_scene(&scene, spp, 11, true, size, settings.clone());
    let b = outdoor_scene(&scene, spp, 12, true, size, settings);
    // As for the Cornell box: E[relMSE(a, ref)] = noise(a) + bias^2 (+ the reference's own
    // noise, 1/512 of ours), and E[relMSE(a, b)] = 2 noise(a).
    let noise = common::rel_mse(&a, &b, &reference) / 2.0;
    let error = (common::rel_mse(&a, &reference, &reference)
        + common::rel_mse(&b, &reference, &reference))
        / 2.0;
    let (mean, sigma) = common::mean_and_sigma(&a, &b);
    let reference_mean = common::mean_luminance(&reference);
    println!(
        "{name} vs Mitsuba: relMSE {error:.3e} (noise {noise:.3e}), mean {mean:.5} +- {sigma:.1e} vs {reference_mean:.5}"
    );
    assert!(
        error <= 1.2 * noise,
        "{name}: relMSE {error} against noise {noise}"
    );
    assert!(
        (mean - reference_mean).abs() <= 4.0 * sigma + 2e-4 * reference_mean,
        "{name}: mean luminance {mean} +- {sigma} vs {reference_mean}"
    );
}
