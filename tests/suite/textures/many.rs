//! A scene with 300 textures renders, each quad showing its own texture: on the device's
//! usual single page, spread over several texel pages, without some mip chains on smaller
//! pages, and downscaled to fit tiny pages.

use std::path::{Path, PathBuf};

use bounce::film::{Aov, FilmState};
use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::render::{self, PreparedScene, RenderSettings};
use serde_json::json;

use super::plane::Texels;
use crate::common;

const COLUMNS: u32 = 20;
const ROWS: u32 = 15;
/// Pixels per quad side.
const SCALE: u32 = 4;

/// The uniform colour of quad k's texture (distinct for every k).
fn colour(k: u32) -> [u8; 4] {
    [
        (k % COLUMNS * 12 + 10) as u8,
        (k / COLUMNS * 16 + 10) as u8,
        (k * 37 % 256) as u8,
        255,
    ]
}

/// COLUMNS x ROWS unit quads in z = 0, quad k at column k % COLUMNS, row k / COLUMNS from the
/// top, each with its own material, texture and 4x4 PNG; a camera sees exactly the grid.
fn write_grid(dir: &Path) -> PathBuf {
    let count = COLUMNS * ROWS;
    let mut doc = Doc::default();
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for k in 0..count {
        let (x, y) = ((k % COLUMNS) as f32, (ROWS - 1 - k / COLUMNS) as f32);
        for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            positions.push([x + dx, y + dy, 0.0]);
            uvs.push([dx, 1.0 - dy]);
        }
    }
    let p = doc.floats(&positions, true);
    let t = doc.floats(&uvs, false);
    let (mut primitives, mut materials, mut textures, mut images) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..count {
        let base = 4 * k;
        let indices = doc.indices(&[0, 1, 2, 0, 2, 3].map(|i| base + i), UNSIGNED_SHORT);
        primitives.push(json!({"attributes": {"POSITION": p, "TEXCOORD_0": t},
                               "indices": indices, "material": k}));
        materials.push(json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": k}}}));
        textures.push(json!({"source": k}));
        let png = Texels {
            width: 4,
            height: 4,
            texels: vec![colour(k); 16],
        }
        .encode(super::plane::Encoding::Png);
        let view = doc.view(&png, None);
        images.push(json!({"bufferView": view, "mimeType": "image/png"}));
    }
    // The camera looks down -z at the grid's centre; its field of view spans the rows.
    let distance = 20.0f32;
    let yfov = 2.0 * (ROWS as f32 / 2.0 / distance).atan();
    let rest = json!({
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0},
                  {"camera": 0, "translation": [COLUMNS as f32 / 2.0, ROWS as f32 / 2.0, distance]}],
        "cameras": [{"type": "perspective", "perspective":
            {"yfov": yfov, "aspectRatio": COLUMNS as f32 / ROWS as f32, "znear": 0.1}}],
        "meshes": [{"primitives": primitives}],
        "materials": materials,
        "textures": textures,
        "images": images
    });
    write_value(dir, "grid", &doc, &rest, Container::ExternalBin)
}

/// Renders the grid's albedo with pages of at most `page_bytes` (`None`: the device's);
/// checks every quad shows its colour; returns the upload's warnings.
fn render_and_check(prepared: &PreparedScene, page_bytes: Option<u64>) -> Vec<String> {
    let settings = RenderSettings {
        width: Some(COLUMNS * SCALE),
        height: Some(ROWS * SCALE),
        spp: 1,
        max_bounces: 0,
        aovs: vec![Aov::Albedo],
        ..RenderSettings::default()
    };
    let (camera, (w, h)) = prepared.camera(&settings).unwrap();
    let context = common::gpu();
    let gpu_scene = match page_bytes {
        Some(limit) => prepared.upload_with_page_limit(&context, limit),
        None => prepared.upload(&context),
    }
    .unwrap();
    let state = FilmState::new(w, h, true, false);
    let (state, _) = render::render_state(
        &context,
        &gpu_scene,
        &camera,
        &settings,
        state,
        &mut render::Quiet,
    )
    .unwrap();
    let albedo = &state.aovs.as_ref().unwrap().albedo_depth;
    let decode = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    for k in 0..COLUMNS * ROWS {
        // The inner pixels of quad k see only its texture.
        let (px, py) = (k % COLUMNS * SCALE + 1, k / COLUMNS * SCALE + 1);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let got = albedo[((py + dy) * w + px + dx) as usize];
            let want = colour(k);
            for c in 0..3 {
                assert!(
                    (f64::from(got[c]) - decode(want[c])).abs() < 1e-5,
                    "pages of {page_bytes:?} bytes: quad {k}: {got:?} vs {want:?}"
                );
            }
        }
    }
    gpu_scene.warnings
}

#[test]
fn three_hundred_textures_render_across_pages() {
    let dir = common::temp_dir("many-textures");
    let prepared = PreparedScene::load(&write_grid(&dir)).unwrap();
    assert_eq!(prepared.scene.textures.len(), 300);
    assert_eq!(prepared.scene.texel_bytes(), 300 * 16 * 4);
    assert!(render_and_check(&prepared, None).is_empty());
    // With their mip chains (4x4, 2x2, 1x1: 84 bytes) 85 images fit a page of 7 KiB: four
    // pages, nothing dropped.
    assert!(render_and_check(&prepared, Some(7 * 1024)).is_empty());
    // Pages of 6 KiB hold 73 chained images each: some lose their chains, none is halved.
    let warnings = render_and_check(&prepared, Some(6 * 1024));
    assert!(!warnings.is_empty());
    assert!(
        warnings.iter().all(|w| w.contains("has no mip maps")),
        "{warnings:?}"
    );
    // Four pages of 1 KiB hold less than 300 textures need even at 2x2 (4800 bytes): the
    // largest are halved until all fit, every image to 2x2 and some on to 1x1, each keeping
    // its colour.
    let warnings = render_and_check(&prepared, Some(1024));
    let downscaled: Vec<&String> = warnings
        .iter()
        .filter(|w| w.contains("downscaled from 4x4 to"))
        .collect();
    assert_eq!(downscaled.len(), 300, "{warnings:?}");
    assert!(downscaled.iter().any(|w| w.contains("to 1x1")));
    assert!(downscaled.iter().any(|w| w.contains("to 2x2")));
}
