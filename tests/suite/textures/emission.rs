//! Emissive textures: what the camera sees of a textured emitter is emissiveFactor × strength ×
//! the sRGB-decoded texture, and the light it casts is the same whether paths find it by
//! BSDF sampling (the hit evaluates the texture) or by next-event estimation (the light
//! sample evaluates it at the sampled point, chosen by a coarse texture-weighted power).

use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::output::Image;
use bounce::render::{self, PreparedScene, RenderSettings, Sampling};
use serde_json::json;

use super::plane::{merge, Encoding, Plane, Texels};
use super::reference::{check_albedo, range_near, sample, NEAREST};
use crate::common;

const SIZE: u32 = 32;

#[test]
fn an_emissive_texture_shows_in_the_radiance() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": NEAREST});
    plane.material = json!({"emissiveTexture": {"index": 0}, "emissiveFactor": [1.0, 0.5, 0.25],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}});
    plane.extensions_used = vec!["KHR_materials_emissive_strength"];
    let dir = common::temp_dir("tex-emissive");
    let prepared = PreparedScene::load(&plane.write(&dir, "plane")).unwrap();
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: 4,
        max_bounces: 0,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    drop(context);
    let radiance: Vec<[f32; 3]> = image.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    let model = |x: f64, y: f64| {
        let f = |uv: [f64; 2]| {
            let t = sample(&plane.image, &plane.sampler, uv, true);
            std::array::from_fn(|c| [1.0, 0.5, 0.25][c] * 2.0 * t[c])
        };
        range_near(&f, plane.uv_at(0, x, y), 1e-4 / 4.0)
    };
    check_albedo("emissive texture", &radiance, &prepared, SIZE, 4, &model);
}

/// A diffuse floor (z = 0, 4 x 4) under a downward-facing emitter (z = 1, 1 x 1) whose
/// emissive texture is bright in one quarter only, seen from above.
fn lit_floor(dir: &std::path::Path) -> std::path::PathBuf {
    let mut texels = vec![[0, 0, 0, 255]; 16];
    for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        texels[y * 4 + x] = [255, 230, 200, 255];
    }
    let png = Texels {
        width: 4,
        height: 4,
        texels,
    }
    .encode(Encoding::Png);
    let mut doc = Doc::default();
    // Floor: counter-clockwise from +z. Emitter: counter-clockwise from -z (it faces down).
    let floor = common::z_square(&mut doc, 2.0, 0.0, true);
    let emitter_positions = common::z_square(&mut doc, 0.5, 1.0, false);
    let uvs = doc.floats(&[[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], false);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let image = doc.view(&png, None);
    let mut emitter = json!({"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]},
        "emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": 0}});
    merge(
        &mut emitter,
        &json!({"extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 20.0}}}),
    );
    let rest = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.0, 0.0, 4.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": floor}, "indices": indices, "material": 0},
            {"attributes": {"POSITION": emitter_positions, "TEXCOORD_0": uvs}, "indices": indices, "material": 1}
        ]}],
        "materials": [common::lambertian_json([0.8; 3]), emitter],
        "textures": [{"source": 0}],
        "images": [{"bufferView": image, "mimeType": "image/png"}]
    });
    write_value(dir, "lit", &doc, &rest, Container::ExternalBin)
}

fn render_with(prepared: &PreparedScene, sampling: Sampling, spp: u32, seed: u32) -> Image {
    common::render_direct(prepared, SIZE, sampling, spp, seed)
}

#[test]
fn light_sampling_and_bsdf_sampling_see_the_same_textured_emitter() {
    let dir = common::temp_dir("tex-lit");
    let prepared = PreparedScene::load(&lit_floor(&dir)).unwrap();
    // The light table weights the emitter's two triangles by their mean texture; the bright
    // quarter lies in one of them.
    let lights = &prepared.arrays.lights.lights;
    assert_eq!(lights.len(), 2);
    let pmf: Vec<f32> = lights.iter().map(|l| l.emission[3]).collect();
    assert!(pmf.iter().any(|&p| p > 0.6), "{pmf:?}");
    let modes = [
        (Sampling::Mis, 64),
        (Sampling::Light, 64),
        (Sampling::Bsdf, 512),
    ];
    common::assert_strategies_agree("textured emitter", &modes, |mode, spp, seed| {
        render_with(&prepared, mode, spp, seed)
    });
}
