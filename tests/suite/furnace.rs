//! White furnace: a diffuse sphere under a uniform background of radiance 1. With albedo 1 every
//! pixel is exactly 1 (a convex object never sees itself, so each path escapes after one
//! bounce); with albedo 0.5 the pixels the sphere fully covers are 0.5 and the others 1.
//! Tolerances come from the per-pixel variance measured between two independent renders.

use bounce::bvh::Ray;
use bounce::output::Image;
use bounce::render::{self, PreparedScene, RenderSettings};

use crate::common;

const SIZE: u32 = 48;
const SPP: u32 = 16;

fn furnace_with_albedo(albedo: f32) -> PreparedScene {
    let text = std::fs::read_to_string(common::scene_path("furnace.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] =
        serde_json::json!([albedo, albedo, albedo, 1.0]);
    let dir = common::temp_dir(&format!("furnace-{albedo}"));
    let path = dir.join("furnace.gltf");
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    PreparedScene::load(&path).unwrap()
}

fn render(prepared: &PreparedScene, seed: u32) -> Image {
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: SPP,
        seed,
        background: [1.0; 3],
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

/// The camera ray through a point of a size x size image of `prepared` (pixel coordinates,
/// y down), as the kernel's pinhole camera makes it; unit direction.
pub(crate) fn pixel_ray(prepared: &PreparedScene, size: u32, px: f32, py: f32) -> Ray {
    let settings = RenderSettings {
        width: Some(size),
        height: Some(size),
        ..RenderSettings::default()
    };
    let (camera, _) = prepared.camera(&settings).unwrap();
    let ndc = glam::Vec2::new(px, py) / size as f32 * 2.0 - 1.0;
    let (origin, dir) = camera.ray(ndc, glam::Vec2::ZERO, 1.0);
    Ray {
        origin,
        dir,
        tmax: f32::MAX,
    }
}

/// Does the sphere cover the whole pixel? Traced on the CPU at the pixel's corners and centre.
fn fully_covered(prepared: &PreparedScene, x: u32, y: u32) -> Option<bool> {
    let hits: Vec<bool> = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)]
        .iter()
        .map(|(dx, dy)| {
            let ray = pixel_ray(prepared, SIZE, x as f32 + dx, y as f32 + dy);
            prepared
                .bvh
                .intersect(&prepared.scene.positions, &ray)
                .is_some()
        })
        .collect();
    if hits.iter().all(|h| *h) {
        Some(true)
    } else if hits.iter().all(|h| !*h) {
        Some(false)
    } else {
        None
    }
}

/// Checks every pixel of known value against it within 4 standard errors of the mean (from
/// two independent renders) plus float rounding of a 16-sample sum.
fn check(prepared: &PreparedScene, expect_on_sphere: f32) {
    let a = render(prepared, 1);
    let b = render(prepared, 2);
    let mut checked = [0usize; 2];
    for y in 0..SIZE {
        for x in 0..SIZE {
            // Pixels the sphere's edge crosses mix both values; with albedo 1 they are 1 too.
            let (expect, covered) = match fully_covered(prepared, x, y) {
                Some(true) => (expect_on_sphere, true),
                Some(false) => (1.0, false),
                None if expect_on_sphere == 1.0 => (1.0, true),
                None => continue,
            };
            let (pa, pb) = (a.get(x, y), b.get(x, y));
            for c in 0..3 {
                // Var of one render's mean ≈ (a - b)^2 / 2.
                let sigma = (f64::from(pa[c] - pb[c]).powi(2) / 2.0).sqrt();
                let tolerance = 4.0 * sigma + 1e-5;
                let error = (f64::from(pa[c]) - f64::from(expect)).abs();
                assert!(
                    error <= tolerance,
                    "pixel ({x},{y}) channel {c}: {} but expected {expect} (tolerance {tolerance})",
                    pa[c]
                );
            }
            checked[covered as usize] += 1;
        }
    }
    assert!(
        checked[1] > 200,
        "too few sphere pixels checked: {checked:?}"
    );
    assert!(
        checked[0] > 100,
        "too few background pixels checked: {checked:?}"
    );
}

#[test]
fn white_sphere_in_a_white_furnace_is_invisible() {
    check(&furnace_with_albedo(1.0), 1.0);
}

#[test]
fn half_albedo_sphere_reflects_half() {
    check(&furnace_with_albedo(0.5), 0.5);
}
