//! Every real-world sample model under the shared assets directory loads, with its textures
//! and vertex attributes, and renders (tiny, one sample) on the device without an error or a
//! validation message. It checks robustness, not appearance (the reference comparisons and
//! closed forms check that). A model that requires an extension bounce lacks is skipped,
//! and the test says which and why.

use std::path::PathBuf;

use bounce::render::{self, PreparedScene, RenderSettings};
use bounce::scene::SceneError;

use crate::common;

#[test]
fn every_sample_model_renders() {
    let Some(dir) = common::gltf_assets() else {
        return;
    };
    let mut models: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .flat_map(|e| std::fs::read_dir(e.path()).into_iter().flatten().flatten())
        .map(|e| e.path())
        .filter(|p| matches!(p.extension().and_then(|x| x.to_str()), Some("gltf" | "glb")))
        .collect();
    models.sort();
    assert!(models.len() >= 10, "found only {models:?}");
    let settings = RenderSettings {
        width: Some(16),
        height: Some(16),
        spp: 1,
        background: [1.0; 3],
        ..RenderSettings::default()
    };
    let mut skipped = Vec::new();
    for model in &models {
        let prepared = match PreparedScene::load(model) {
            Ok(p) => p,
            Err(render::RenderError::Scene(e @ SceneError::UnsupportedExtension { .. })) => {
                skipped.push(e.to_string());
                continue;
            }
            Err(e) => panic!("{}: {e}", model.display()),
        };
        for w in &prepared.scene.warnings {
            println!("{}: warning: {w}", model.display());
        }
        let context = common::gpu();
        let gpu_scene = prepared
            .upload(&context)
            .unwrap_or_else(|e| panic!("{}: {e}", model.display()));
        for w in &gpu_scene.warnings {
            println!("{}: warning: {w}", model.display());
        }
        let (camera, size) = prepared.camera(&settings).unwrap();
        let (image, _) = render::render(
            &context,
            &gpu_scene,
            &camera,
            &settings,
            size,
            &mut render::Quiet,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", model.display()));
        assert!(
            image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())),
            "{}: non-finite pixels",
            model.display()
        );
        let scene = &prepared.scene;
        println!(
            "rendered {}: {} textures ({} texel bytes), attributes [{}]",
            model.display(),
            scene.textures.len(),
            scene.texel_bytes(),
            scene.attributes.present().join(", ")
        );
    }
    println!("skipped {} model(s): {skipped:#?}", skipped.len());
}
