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
        without: &[f::TEXTURES, f::CLEARCOAT, f::SHEEN, f::AREA_LIGHTS],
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
