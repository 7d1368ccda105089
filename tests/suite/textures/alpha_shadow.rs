//! alphaMode MASK seen by shadow rays: a cut-out square between a directional light and a
//! diffuse floor lets the light through exactly where its coverage is below alphaCutoff. With
//! one bounce and a delta light every sample is deterministic, so each floor sample is either
//! the closed form rho E cos(theta) / pi (as the floor without the occluder shows everywhere)
//! or black, as the occluder's texture says along the light's direction.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::render::{self, PreparedScene, RenderSettings};
use serde_json::json;

use super::plane::{Encoding, Texels};
use super::reference::{check_albedo, sample, NEAREST};
use crate::common;

const SIZE: u32 = 64;
const SPP: u32 = 4;
const ALBEDO: f64 = 0.5;
const IRRADIANCE: f64 = 2.0;
/// The light travels along (sin theta, 0, -cos theta) with tan theta = 2, so the occluder
/// (z = OCCLUDER_Z, x in [-3, -1]) lies outside the camera's view yet shadows the floor it sees.
const TAN_THETA: f64 = 2.0;
const OCCLUDER_Z: f64 = 1.0;
const CUTOFF: f64 = 0.5;
/// Hit points and shadow-ray origins move by f32 rounding (and the ray offset); a sample this
/// close to a texel or occluder edge may land on either side.
const POSITION_SLACK: f64 = 1e-4;

/// Alpha 255 and 0 in a 4 x 4 checker.
fn checker() -> Texels {
    let texels = (0..16)
        .map(|i| {
            [
                255,
                255,
                255,
                if (i % 4 + i / 4) % 2 == 0 { 255 } else { 0 },
            ]
        })
        .collect();
    Texels {
        width: 4,
        height: 4,
        texels,
    }
}

/// The occluder's UV at its point (x, y): u across x in [-3, -1], v down from y = 1.
fn occluder_uv(x: f64, y: f64) -> [f64; 2] {
    [(x + 3.0) / 2.0, (1.0 - y) / 2.0]
}

/// Floor (z = 0, 4 x 4 m, albedo 0.5) seen from z = 4 straight down, the directional light,
/// and with `occluder` the MASK square textured with `image`.
fn write_scene(dir: &Path, image: &Texels, occluder: bool) -> PathBuf {
    let z = OCCLUDER_Z as f32;
    let mut doc = Doc::default();
    let floor = common::z_square(&mut doc, 2.0, 0.0, true);
    let corners = [(-3.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (-3.0, 1.0)];
    let square = doc.floats(&corners.map(|(x, y)| [x as f32, y as f32, z]), true);
    let uvs = doc.floats(
        &corners.map(|(x, y)| occluder_uv(x, y).map(|c| c as f32)),
        false,
    );
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let png = doc.view(&image.encode(Encoding::Png), None);
    // Rotating the light's -z by -theta about y gives (sin theta, 0, -cos theta).
    let half = -TAN_THETA.atan() / 2.0;
    let mut primitives =
        vec![json!({"attributes": {"POSITION": floor}, "indices": indices, "material": 0})];
    if occluder {
        primitives.push(json!({
            "attributes": {"POSITION": square, "TEXCOORD_0": uvs},
            "indices": indices,
            "material": 1
        }));
    }
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "intensity": IRRADIANCE}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, 0.0, 4.0]},
            {"rotation": [0.0, half.sin(), 0.0, half.cos()],
             "extensions": {"KHR_lights_punctual": {"light": 0}}}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": primitives}],
        "materials": [
            common::lambertian_json([ALBEDO as f32; 3]),
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
             "alphaMode": "MASK", "alphaCutoff": CUTOFF, "doubleSided": true}
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": NEAREST, "minFilter": NEAREST}],
        "images": [{"bufferView": png, "mimeType": "image/png"}]
    });
    let name = if occluder { "shadow" } else { "open" };
    write_value(dir, name, &doc, &rest, Container::ExternalBin)
}

/// The floor's direct lighting, one sample per pixel per jitter, as RGB.
fn render_direct(prepared: &PreparedScene) -> Vec<[f32; 3]> {
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: SPP,
        max_bounces: 1,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, prepared, &settings, &mut render::Quiet).unwrap();
    image.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect()
}

#[test]
fn shadow_rays_pass_through_mask_cutouts() {
    let dir = common::temp_dir("alpha-shadow");
    let image = checker();
    let cos = 1.0 / (1.0 + TAN_THETA * TAN_THETA).sqrt();
    let lit = ALBEDO / PI * IRRADIANCE * cos;

    // Without the occluder the floor is lit everywhere, as the closed form says.
    let open = PreparedScene::load(&write_scene(&dir, &image, false)).unwrap();
    let direction = open.scene.lights[0].direction;
    assert!(
        (f64::from(-direction.z) - cos).abs() < 1e-6 && direction.x > 0.0,
        "light direction {direction}"
    );
    let uniform = |_: f64, _: f64| ([lit; 3], [lit; 3]);
    check_albedo(
        "no occluder",
        &render_direct(&open),
        &open,
        SIZE,
        SPP,
        &uniform,
    );

    // With it, a floor sample is lit where the line towards the light misses the occluder or
    // crosses it where the texture's alpha is below the cutoff.
    let shadowed = PreparedScene::load(&write_scene(&dir, &image, true)).unwrap();
    let sampler = json!({"magFilter": NEAREST});
    let lit_at = |x: f64, y: f64| {
        let xo = x - OCCLUDER_Z * TAN_THETA;
        let inside = (-3.0..=-1.0).contains(&xo) && (-1.0..=1.0).contains(&y);
        !inside || sample(&image, &sampler, occluder_uv(xo, y), false)[3] < CUTOFF
    };
    let model = |x: f64, y: f64| {
        let (mut lo, mut hi) = (lit, 0.0f64);
        for dx in [-POSITION_SLACK, 0.0, POSITION_SLACK] {
            for dy in [-POSITION_SLACK, 0.0, POSITION_SLACK] {
                let v = if lit_at(x + dx, y + dy) { lit } else { 0.0 };
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        ([lo; 3], [hi; 3])
    };
    let floor = render_direct(&shadowed);
    check_albedo("cut-out shadow", &floor, &shadowed, SIZE, SPP, &model);
    let dark = floor.iter().filter(|p| p[0] == 0.0).count();
    let bright = floor
        .iter()
        .filter(|p| (f64::from(p[0]) - lit).abs() < 1e-4)
        .count();
    println!("lit radiance {lit:.6}: {dark} pixels fully shadowed, {bright} fully lit");
    let least = (SIZE * SIZE / 8) as usize;
    assert!(dark > least && bright > least, "{dark} dark, {bright} lit");
}
