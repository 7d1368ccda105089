//! The wavefront stages (bounce::harness::Wavefront) render what the trace kernel renders,
//! bit for bit, and count the same rays: both run each path through the same
//! shaders/lib/path.wgsl, one in a loop inside one invocation, the other split into
//! generate / extend / shade / shadow dispatches with the state in device buffers. A lost
//! shadow contribution, a path dropped from a queue or shaded twice, or a stage reading state
//! another has not written yet changes the sums.

use std::path::PathBuf;

use bounce::film::FilmState;
use bounce::harness::{Wavefront, WavefrontOptions};
use bounce::render::{self, PreparedScene, RenderSettings, SamplerKind, Sampling};
use bounce::scene::EnvironmentSettings;

use crate::common;

fn settings(spp: u32) -> RenderSettings {
    RenderSettings {
        width: Some(24),
        height: Some(20),
        spp,
        seed: 5,
        ..RenderSettings::default()
    }
}

fn bits(values: &[[f32; 4]]) -> Vec<u32> {
    values.iter().flatten().map(|x| x.to_bits()).collect()
}

/// Renders `scene` both ways with `settings` and compares the sums and ray counts; `groups`
/// workgroups per wavefront stage (few, so that every invocation steps through its queue).
/// The wavefront runs twice: with a shade kernel per material class (`classes` of them) and
/// with one for the scene.
fn check(scene: PathBuf, settings: &RenderSettings, groups: u32, classes: usize) {
    let prepared =
        PreparedScene::load_with_environment(&scene, settings.environment.as_ref()).unwrap();
    let context = common::gpu();
    let (camera, size) = prepared.camera(settings).unwrap();
    let gpu_scene = prepared.upload(&context).unwrap();
    let state = FilmState::new(size.0, size.1, false, false);
    let (mega, stats) = render::render_state(
        &context,
        &gpu_scene,
        &camera,
        settings,
        state,
        &mut render::Quiet,
    )
    .unwrap();
    let name = scene.display();
    assert!(
        mega.film.iter().any(|p| p[0] + p[1] + p[2] > 0.0),
        "{name}: the reference image is black"
    );
    for split_by_material in [true, false] {
        let options = WavefrontOptions {
            groups: Some(groups),
            split_by_material,
        };
        let arrays = &prepared.arrays;
        let wavefront = Wavefront::new(
            &context, arrays, &gpu_scene, &camera, settings, size, options,
        )
        .unwrap();
        let shade_kernels = if split_by_material { classes } else { 1 };
        assert_eq!(
            wavefront.classes(),
            shade_kernels,
            "{name}: material classes"
        );
        // Split unevenly into passes: the sums must not depend on it.
        wavefront.pass(0, 1).unwrap();
        wavefront.pass(1, settings.spp - 1).unwrap();
        let wave = wavefront.film(settings.spp).unwrap();
        let name = format!("{name} ({shade_kernels} shade kernels)");
        assert!(
            bits(&wave.film) == bits(&mega.film),
            "{name}: the wavefront's radiance sums differ from the trace kernel's"
        );
        assert!(
            bits(&wave.moments) == bits(&mega.moments),
            "{name}: the wavefront's second moments differ from the trace kernel's"
        );
        assert_eq!(wavefront.rays().unwrap(), stats.rays, "{name}: rays traced");
    }
}

#[test]
fn wavefront_renders_the_cornell_box_as_the_trace_kernel_does() {
    check(common::scene_path("cornell-box.gltf"), &settings(4), 3, 1);
}

#[test]
fn wavefront_renders_glass_under_the_sky_as_the_trace_kernel_does() {
    let sky = EnvironmentSettings {
        rotation_degrees: 30.0,
        ..EnvironmentSettings::new(common::scene_path("sky.exr"))
    };
    let settings = RenderSettings {
        environment: Some(sky),
        ..settings(3)
    };
    check(common::scene_path("outdoor-glass.gltf"), &settings, 2, 2);
}

/// A path keeps the colour channel it picked in a dispersive volume from stage to stage.
#[test]
fn wavefront_renders_a_dispersive_prism_as_the_trace_kernel_does() {
    let dir = common::temp_dir("wavefront-prism");
    let scene = crate::dispersion::prism_scene(&dir, 1.5, 5.0, true);
    check(scene, &settings(4), 2, 2);
}

#[test]
fn wavefront_renders_with_each_sampler_and_strategy_as_the_trace_kernel_does() {
    for (sampler, sampling) in [
        (SamplerKind::Independent, Sampling::Mis),
        (SamplerKind::Sobol, Sampling::Bsdf),
        (SamplerKind::Sobol, Sampling::Light),
    ] {
        let settings = RenderSettings {
            sampler,
            sampling,
            max_bounces: 5,
            ..settings(3)
        };
        check(common::scene_path("blob-field.glb"), &settings, 4, 1);
    }
}

/// Sample models: textures and alpha tests (one class), and clearcoat beside plain
/// materials (several classes).
#[test]
fn wavefront_renders_textured_alpha_tested_and_clearcoated_models_as_the_trace_kernel_does() {
    let Some(assets) = common::gltf_assets() else {
        println!("skipped: no glTF sample models");
        return;
    };
    for (model, classes) in [
        ("AlphaBlendModeTest/AlphaBlendModeTest.glb", 1),
        ("ClearCoatTest/ClearCoatTest.glb", 2),
    ] {
        let scene = assets.join(model);
        if !scene.is_file() {
            println!("skipped: {} not found", scene.display());
            continue;
        }
        // The models have no lights: a white background lights them, as the command line's
        // default lighting would.
        let settings = RenderSettings {
            background: [1.0; 3],
            ..settings(2)
        };
        check(scene, &settings, 3, classes);
    }
}
