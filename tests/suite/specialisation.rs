//! A trace kernel specialised to a scene renders what the full kernel renders, bit for bit:
//! every feature it leaves out gates code the scene cannot reach. The cases cover each
//! feature being left out and being kept (textures, alpha tests, glossy and transmissive
//! materials, clearcoat, sheen, area lights, an environment map, AOVs, adaptive sampling and
//! both samplers), and each checks that the kernel it ran really was specialised.

use std::path::PathBuf;

use bounce::film::{Aov, FilmState};
use bounce::kernel_features::{self as f, Feature, FeatureSet};
use bounce::render::{self, PreparedScene, RenderSettings, SamplerKind};
use bounce::scene::EnvironmentSettings;

use crate::common;

struct Case {
    scene: PathBuf,
    settings: RenderSettings,
    /// Features the specialised kernel must have left out, and must have kept.
    without: &'static [Feature],
    with: &'static [Feature],
}

fn base(spp: u32) -> RenderSettings {
    RenderSettings {
        width: Some(24),
        height: Some(24),
        spp,
        seed: 3,
        ..RenderSettings::default()
    }
}

fn asset(dir: &str, file: &str) -> Option<PathBuf> {
    let path = common::gltf_assets()?.join(dir).join(file);
    if path.is_file() {
        Some(path)
    } else {
        println!("skipped: {} not found", path.display());
        None
    }
}

/// The film sums (radiance, moments, AOVs) of `settings` on `prepared`.
fn render_sums(prepared: &PreparedScene, settings: &RenderSettings) -> (FilmState, FeatureSet) {
    let context = common::gpu();
    let (camera, (width, height)) = prepared.camera(settings).unwrap();
    let scene = prepared.upload(&context).unwrap();
    let state = FilmState::new(
        width,
        height,
        !settings.aovs.is_empty(),
        settings.noise.is_some(),
    );
    let features = render::kernel_features(&scene, settings, &state);
    let (state, _) = render::render_state(
        &context,
        &scene,
        &camera,
        settings,
        state,
        &mut render::Quiet,
    )
    .unwrap();
    (state, features)
}

fn bits(values: &[[f32; 4]]) -> Vec<u32> {
    values.iter().flatten().map(|x| x.to_bits()).collect()
}

fn check(case: &Case) {
    let prepared =
        PreparedScene::load_with_environment(&case.scene, case.settings.environment.as_ref())
            .unwrap();
    let name = case.scene.display();
    let (special, features) = render_sums(&prepared, &case.settings);
    for feature in case.without {
        assert!(
            !features.contains(*feature),
            "{name}: {} kept",
            feature.name
        );
    }
    for feature in case.with {
        assert!(
            features.contains(*feature),
            "{name}: {} left out",
            feature.name
        );
    }
    let full_settings = RenderSettings {
        full_kernel: true,
        ..case.settings.clone()
    };
    let (full, all) = render_sums(&prepared, &full_settings);
    assert_eq!(all, FeatureSet::all());
    assert!(
        special.film.iter().any(|p| p[0] > 0.0),
        "{name}: a black image proves nothing"
    );
    assert!(
        bits(&special.film) == bits(&full.film),
        "{name}: radiance differs"
    );
    assert!(
        bits(&special.moments) == bits(&full.moments),
        "{name}: moments differ"
    );
    match (&special.aovs, &full.aovs) {
        (Some(a), Some(b)) => {
            assert!(
                bits(&a.albedo_depth) == bits(&b.albedo_depth),
                "{name}: albedo, depth"
            );
            assert!(bits(&a.normal) == bits(&b.normal), "{name}: normal");
        }
        (None, None) => {}
        _ => panic!("{name}: AOVs in one render only"),
    }
    assert_eq!(special.active, full.active, "{name}: adaptive mask");
}

#[test]
fn a_lambertian_scene_runs_without_every_material_feature() {
    check(&Case {
        scene: common::scene_path("cornell-box.gltf"),
        settings: base(8),
        without: &[
            f::TEXTURES,
            f::ALPHA_TEST,
            f::GLOSSY,
            f::TRANSMISSION,
            f::CLEARCOAT,
            f::SHEEN,
            f::ANISOTROPY,
            f::UNLIT,
            f::PUNCTUAL_LIGHTS,
            f::ENVIRONMENT_MAP,
            f::AOVS,
            f::ADAPTIVE,
            f::INDEPENDENT,
        ],
        with: &[f::AREA_LIGHTS, f::SOBOL],
    });
}

#[test]
fn aovs_adaptive_sampling_and_the_independent_sampler_match_the_full_kernel() {
    check(&Case {
        scene: common::scene_path("cornell-box.gltf"),
        settings: RenderSettings {
            aovs: vec![Aov::Albedo, Aov::Normal, Aov::Depth],
            // Loose enough that tiles retire during the 96 samples.
            noise: Some(0.5),
            sampler: SamplerKind::Independent,
            ..base(96)
        },
        without: &[f::GLOSSY, f::SOBOL],
        with: &[f::AOVS, f::ADAPTIVE, f::INDEPENDENT],
    });
}

#[test]
fn glass_under_an_environment_map_matches_the_full_kernel() {
    let mut env = EnvironmentSettings::new(common::scene_path("sky.exr"));
    env.rotation_degrees = 30.0;
    check(&Case {
        scene: common::scene_path("outdoor-glass.gltf"),
        settings: RenderSettings {
            environment: Some(env),
            ..base(8)
        },
        without: &[
            f::TEXTURES,
            f::CLEARCOAT,
            f::SHEEN,
            f::AREA_LIGHTS,
            f::DISPERSION,
        ],
        with: &[f::GLOSSY, f::TRANSMISSION, f::ENVIRONMENT_MAP],
    });
}

#[test]
fn textured_layered_and_alpha_tested_assets_match_the_full_kernel() {
    let cases = [
        (
            asset("ClearCoatTest", "ClearCoatTest.glb"),
            &[f::SHEEN, f::TRANSMISSION][..],
            &[f::CLEARCOAT, f::TEXTURES][..],
        ),
        (
            asset("SheenChair", "SheenChair.gltf"),
            &[f::CLEARCOAT, f::TRANSMISSION][..],
            &[f::SHEEN, f::TEXTURES][..],
        ),
        (
            asset("AlphaBlendModeTest", "AlphaBlendModeTest.glb"),
            &[f::SHEEN, f::CLEARCOAT][..],
            &[f::ALPHA_TEST, f::TEXTURES][..],
        ),
    ];
    for (scene, without, with) in cases {
        let Some(scene) = scene else { continue };
        check(&Case {
            scene,
            // The default background lights scenes that bring no lights of their own.
            settings: RenderSettings {
                background: [1.0; 3],
                ..base(4)
            },
            without,
            with,
        });
    }
}

/// A diffusely transmitting sheet (KHR_materials_diffuse_transmission, thin-walled) over a
/// Lambertian floor, seen from above under a white background: light reaches the floor only
/// through the sheet.
fn sheet_over_floor(dir: &std::path::Path) -> PathBuf {
    use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
    use serde_json::json;
    let mut doc = Doc::default();
    let sheet = common::z_square(&mut doc, 0.6, 0.5, true);
    let floor = common::z_square(&mut doc, 2.0, 0.0, true);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let mut paper = common::lambertian_json([0.8, 0.7, 0.5]);
    paper["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.4);
    paper["extensions"]["KHR_materials_specular"] = json!({"specularFactor": 1.0});
    paper["extensions"]["KHR_materials_diffuse_transmission"] = json!({
        "diffuseTransmissionFactor": 0.7, "diffuseTransmissionColorFactor": [1.0, 0.6, 0.3]});
    let rest = json!({
        "extensionsUsed": ["KHR_materials_specular", "KHR_materials_diffuse_transmission"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0}, {"mesh": 1},
            {"camera": 0, "translation": [0.3, -0.2, 2.0]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": sheet}, "indices": indices, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": floor}, "indices": indices, "material": 1}]}
        ],
        "materials": [paper, common::lambertian_json([0.6, 0.6, 0.6])]
    });
    write_value(dir, "sheet", &doc, &rest, Container::ExternalBin)
}

#[test]
fn a_diffusely_transmitting_sheet_matches_the_full_kernel() {
    let dir = common::temp_dir("specialised-sheet");
    check(&Case {
        scene: sheet_over_floor(&dir),
        settings: RenderSettings {
            background: [1.0; 3],
            ..base(8)
        },
        without: &[
            f::TEXTURES,
            f::TRANSMISSION,
            f::CLEARCOAT,
            f::SHEEN,
            f::ANISOTROPY,
            f::AREA_LIGHTS,
        ],
        with: &[f::GLOSSY, f::DIFFUSE_TRANSMISSION],
    });
}

#[test]
fn a_dispersive_prism_matches_the_full_kernel() {
    let dir = common::temp_dir("specialised-prism");
    check(&Case {
        scene: crate::dispersion::prism_scene(&dir, 1.5, 5.0, true),
        settings: base(8),
        without: &[f::TEXTURES, f::CLEARCOAT, f::SHEEN, f::PASS_THROUGH],
        with: &[f::TRANSMISSION, f::DISPERSION, f::AREA_LIGHTS],
    });
}
