//! alphaMode BLEND as stochastic transparency: a ray counts a hit with probability alpha, so
//! a square of coverage a over a background converges to a × its radiance + (1 - a) × the
//! background with exactly the binomial noise of independent decisions, the same for every
//! batching; and light through a blended occluder is what every sampling strategy agrees on:
//! (1 - a) per crossing.

use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::output::Image;
use bounce::render::{self, PreparedScene, RenderSettings, Sampling};
use serde_json::json;

use super::plane::{Plane, Texels};
use crate::common;

const SIZE: u32 = 64;
/// The constant environment behind the blended square.
const BACKGROUND: f32 = 0.25;

/// A white-emitting BLEND square filling the view: texture alpha 153 / 255 = 0.6 times
/// factor alpha 0.5, coverage 0.3.
fn blended_plane() -> (Plane, f64) {
    let texels = vec![[255, 255, 255, 153]; 4];
    let mut plane = Plane::new(Texels {
        width: 2,
        height: 2,
        texels,
    });
    plane.base_color_factor = [1.0, 1.0, 1.0, 0.5];
    plane.material = json!({"alphaMode": "BLEND", "emissiveFactor": [1.0, 1.0, 1.0]});
    (plane, 0.5 * 153.0 / 255.0)
}

fn render_camera_rays(prepared: &PreparedScene, spp: u32, batch: Option<u32>) -> Image {
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp,
        max_bounces: 0,
        background: [BACKGROUND; 3],
        batch,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

#[test]
fn blend_converges_to_alpha_with_binomial_noise_for_any_batching() {
    const SPP: u32 = 16;
    let (plane, a) = blended_plane();
    let dir = common::temp_dir("alpha-blend");
    let prepared = PreparedScene::load(&plane.write(&dir, "blend")).unwrap();
    let whole = render_camera_rays(&prepared, SPP, Some(SPP));
    let single = render_camera_rays(&prepared, SPP, Some(1));
    assert!(
        whole.pixels == single.pixels,
        "batches of 16 and of 1 samples differ"
    );

    // Each sample sees 1 with probability a, else the background: mean a + (1 - a) b,
    // variance a (1 - a) (1 - b)^2, independent between samples and pixels.
    let b = f64::from(BACKGROUND);
    let expected = a + (1.0 - a) * b;
    let sample_var = a * (1.0 - a) * (1.0 - b).powi(2);
    let values: Vec<f64> = whole.pixels.iter().map(|p| f64::from(p[1])).collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sigma = (sample_var / (n * f64::from(SPP))).sqrt();
    println!("mean pixel {mean:.5}, expected {expected:.5}, sigma {sigma:.2e}");
    assert!(
        (mean - expected).abs() <= 4.0 * sigma,
        "mean {mean} vs {expected} (sigma {sigma})"
    );
    // The spread of pixel means shows whether decisions are independent: correlated samples
    // in a pixel would spread them up to SPP times wider. The variance estimate of n values
    // has relative standard deviation sqrt((kurtosis - 1) / n); for a binomial mean of 16
    // samples at p = 0.3 the excess kurtosis is (1 - 6 p (1 - p)) / (16 p (1 - p)) ~ -0.04,
    // so sqrt(2 / n) ~ 2.2% here: allow 4 of them.
    let pixel_var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let predicted = sample_var / f64::from(SPP);
    let tolerance = 4.0 * (2.0 / n).sqrt();
    println!("pixel variance {pixel_var:.3e}, predicted {predicted:.3e}");
    assert!(
        (pixel_var / predicted - 1.0).abs() <= tolerance,
        "pixel variance {pixel_var} vs {predicted} predicted (tolerance {tolerance})"
    );
}

/// A diffuse floor (z = 0, albedo 0.8) lit by a downward-facing emitter (z = 1), seen from
/// z = 4; with `alpha`, a black BLEND square of that coverage at z = 0.5 spans every path
/// from the camera to the floor and from the floor to the emitter.
fn lit_floor(dir: &std::path::Path, alpha: Option<f64>) -> PreparedScene {
    let mut doc = Doc::default();
    let floor = common::z_square(&mut doc, 2.0, 0.0, true);
    let emitter = common::z_square(&mut doc, 0.5, 1.0, false);
    let occluder = common::z_square(&mut doc, 20.0, 0.5, true);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let primitive = |position: usize, material: usize| json!({"attributes": {"POSITION": position}, "indices": indices, "material": material});
    let mut primitives = vec![primitive(floor, 0), primitive(emitter, 1)];
    if alpha.is_some() {
        primitives.push(primitive(occluder, 2));
    }
    let a = alpha.unwrap_or(1.0);
    let rest = json!({
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.0, 0.0, 4.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": primitives}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0]}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]},
             "emissiveFactor": [1.0, 1.0, 1.0]},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, a]},
             "alphaMode": "BLEND", "doubleSided": true}
        ]
    });
    let name = if alpha.is_some() { "blend" } else { "open" };
    let path = write_value(dir, name, &doc, &rest, Container::ExternalBin);
    PreparedScene::load(&path).unwrap()
}

fn render_lit(prepared: &PreparedScene, sampling: Sampling, spp: u32, seed: u32) -> Image {
    common::render_direct(prepared, 32, sampling, spp, seed)
}

#[test]
fn light_through_a_blended_occluder_is_one_minus_alpha_per_crossing_for_every_strategy() {
    const ALPHA: f64 = 0.4;
    let dir = common::temp_dir("alpha-blend-lit");
    let blended = lit_floor(&dir, Some(ALPHA));
    let open = lit_floor(&dir, None);
    let modes = [
        (Sampling::Mis, 64),
        (Sampling::Light, 64),
        (Sampling::Bsdf, 256),
    ];
    common::assert_strategies_agree("blended occluder", &modes, |mode, spp, seed| {
        render_lit(&blended, mode, spp, seed)
    });
    // The camera ray and the light's path each cross the square once, so the floor keeps
    // (1 - a)^2 of its light without it (the square is black: it reflects nothing).
    let (with, s_with) = common::mean_and_sigma(
        &render_lit(&blended, Sampling::Mis, 64, 11),
        &render_lit(&blended, Sampling::Mis, 64, 12),
    );
    let (without, s_without) = common::mean_and_sigma(
        &render_lit(&open, Sampling::Mis, 64, 13),
        &render_lit(&open, Sampling::Mis, 64, 14),
    );
    let k = (1.0 - ALPHA).powi(2);
    let sigma = (s_with.powi(2) + (k * s_without).powi(2)).sqrt();
    println!(
        "with {with:.5} ± {s_with:.1e}, without {without:.5} ± {s_without:.1e}, ratio {}",
        with / without
    );
    assert!(
        (with - k * without).abs() <= 4.0 * sigma,
        "{with} vs (1 - a)^2 × {without} = {} (sigma {sigma})",
        k * without
    );
}

/// A blended emitter: BSDF samples find it with probability alpha, so light sampling must
/// weight its samples by alpha for the strategies to agree (without that, light sampling
/// sees the emitter fully there and converges 1 / alpha too bright).
#[test]
fn a_blended_emitter_gives_the_same_light_to_every_strategy() {
    const ALPHA: f64 = 0.4;
    let dir = common::temp_dir("alpha-blend-emitter");
    // The open scene (written as open.gltf), with its emitter made blended.
    lit_floor(&dir, None);
    let text = std::fs::read_to_string(dir.join("open.gltf")).unwrap();
    let mut gltf: serde_json::Value = serde_json::from_str(&text).unwrap();
    gltf["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.0, 0.0, 0.0, ALPHA]);
    gltf["materials"][1]["alphaMode"] = json!("BLEND");
    let path = dir.join("emitter.gltf");
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    let blended = PreparedScene::load(&path).unwrap();
    let modes = [
        (Sampling::Mis, 64),
        (Sampling::Light, 64),
        (Sampling::Bsdf, 256),
    ];
    common::assert_strategies_agree("blended emitter", &modes, |mode, spp, seed| {
        render_lit(&blended, mode, spp, seed)
    });
}
