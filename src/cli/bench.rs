//! `bounce bench`: renders the bundled scenes (and Sponza, from the sample models, lit by the
//! bundled sky) at fixed settings, several times each, and reports the median BVH build time,
//! time to first sample (kernel compile included), samples/s and rays/s. The project's
//! benchmark: quote it when a change is about speed.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};

use super::{format_duration, si};
use bounce::gpu::Context;
use bounce::render::{self, Camera, PreparedScene, RenderSettings};
use bounce::scene::EnvironmentSettings;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Only the scenes whose file name contains one of these, ignoring case (e.g. `cornell
    /// sponza`).
    pub only: Vec<String>,
    /// Print one JSON object per scene instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Runs per scene; the median is reported.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: u32,
    /// Directory holding the bundled scenes.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))]
    pub scenes: PathBuf,
    /// Directory holding the glTF sample models (Sponza).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/gltf-assets"))]
    pub assets: PathBuf,
    /// Vulkan device by index or name substring.
    #[arg(long)]
    pub device: Option<String>,
}

/// Where a benchmark scene comes from.
#[derive(Clone, Copy)]
enum Source {
    /// A bundled scene, in `--scenes`.
    Bundled(&'static str),
    /// A sample model in `--assets` (skipped, with a note, when that is absent).
    Asset(&'static str),
}

/// How the scene is seen.
#[derive(Clone, Copy)]
enum View {
    /// The scene's camera, or the framing one.
    Scene,
    /// From inside the bounds, a fifth of the way along x and low down, looking along +x:
    /// Sponza's atrium, which no camera of the file shows.
    Inside,
}

/// A scene and the fixed settings it is benchmarked at.
struct Case {
    source: Source,
    width: u32,
    height: u32,
    spp: u32,
    background: [f32; 3],
    /// Lit by the bundled sky (scenes/sky.exr, turned 30°).
    sky: bool,
    view: View,
}

const CASES: &[Case] = &[
    Case {
        source: Source::Bundled("cornell-box.gltf"),
        width: 256,
        height: 256,
        spp: 16,
        background: [0.0; 3],
        sky: false,
        view: View::Scene,
    },
    Case {
        source: Source::Bundled("furnace.gltf"),
        width: 256,
        height: 256,
        spp: 16,
        background: [1.0; 3],
        sky: false,
        view: View::Scene,
    },
    Case {
        source: Source::Bundled("blob-field.glb"),
        width: 320,
        height: 180,
        spp: 8,
        background: [0.0; 3],
        sky: false,
        view: View::Scene,
    },
    Case {
        source: Source::Bundled("blob-forest.glb"),
        width: 320,
        height: 180,
        spp: 8,
        background: [0.0; 3],
        sky: false,
        view: View::Scene,
    },
    Case {
        source: Source::Bundled("outdoor.gltf"),
        width: 256,
        height: 256,
        spp: 16,
        background: [0.0; 3],
        sky: true,
        view: View::Scene,
    },
    Case {
        source: Source::Asset("Sponza/Sponza.gltf"),
        width: 320,
        height: 180,
        spp: 4,
        background: [0.0; 3],
        sky: true,
        view: View::Inside,
    },
];

/// Whether `only` (words from the command line) selects the scene file `name`: every scene
/// when empty, else those whose name contains one of the words, ignoring case.
fn is_selected(name: &str, only: &[String]) -> bool {
    let name = name.to_lowercase();
    only.is_empty() || only.iter().any(|part| name.contains(&part.to_lowercase()))
}

fn inside_camera(bounds: &bounce::scene::Bounds) -> Camera {
    let extent = bounds.max - bounds.min;
    let centre = (bounds.min + bounds.max) * 0.5;
    Camera {
        position: glam::Vec3::new(
            bounds.min.x + 0.2 * extent.x,
            bounds.min.y + 0.15 * extent.y,
            centre.z,
        ),
        forward: glam::Vec3::X,
        right: glam::Vec3::Z,
        up: glam::Vec3::Y,
        projection: bounce::scene::Projection::Perspective {
            yfov: 60f32.to_radians(),
        },
        znear: 0.0,
        aperture: 0.0,
        focus_distance: 0.0,
    }
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

pub fn run(args: &BenchArgs) -> Result<()> {
    let context = Context::new(args.device.as_deref())?;
    if let Some(warning) = context.info().slow_driver_warning() {
        eprintln!("warning: {warning}");
    }
    if !args.json {
        println!("device: {}", context.info().describe());
        println!(
            "{:<18} {:>9} {:>6} {:>10} {:>10} {:>12} {:>14} {:>12}",
            "scene", "size", "spp", "BVH build", "build/s", "first sample", "samples/s", "rays/s"
        );
    }
    for case in CASES {
        let (path, name) = match case.source {
            Source::Bundled(file) => (args.scenes.join(file), file),
            Source::Asset(file) => (args.assets.join(file), file),
        };
        if !is_selected(name, &args.only) {
            continue;
        }
        if matches!(case.source, Source::Asset(_)) && !path.is_file() {
            eprintln!(
                "skipped {name}: {} not found (give --assets)",
                path.display()
            );
            continue;
        }
        let environment = case.sky.then(|| EnvironmentSettings {
            rotation_degrees: 30.0,
            ..EnvironmentSettings::new(args.scenes.join("sky.exr"))
        });
        let settings = RenderSettings {
            width: Some(case.width),
            height: Some(case.height),
            spp: case.spp,
            background: case.background,
            environment,
            ..RenderSettings::default()
        };
        let (mut bvh, mut first, mut sps, mut rps) = (vec![], vec![], vec![], vec![]);
        let (mut triangles, mut placed) = (0, 0);
        for _ in 0..args.runs {
            let prepared =
                PreparedScene::load_with_environment(&path, settings.environment.as_ref())
                    .with_context(|| format!("bench scene {}", path.display()))?;
            triangles = prepared.scene.positions.len();
            placed = prepared.scene.placed_triangle_count();
            let (mut camera, size) = prepared.camera(&settings)?;
            if let View::Inside = case.view {
                camera = inside_camera(&prepared.scene.bounds);
            }
            let gpu_scene = prepared.upload(&context)?;
            let (_, stats) = render::render(
                &context,
                &gpu_scene,
                &camera,
                &settings,
                size,
                &mut render::Quiet,
            )?;
            bvh.push(prepared.bvh_time.as_secs_f64());
            first.push(stats.first_sample.as_secs_f64());
            sps.push(stats.samples_per_second());
            rps.push(stats.rays_per_second());
        }
        let (bvh, first, sps, rps) = (median(bvh), median(first), median(sps), median(rps));
        // Build rate: the triangles the trees were built over (each unique one once).
        let built = triangles as f64 / bvh.max(1e-9);
        if args.json {
            println!(
                "{{\"scene\":\"{}\",\"triangles\":{triangles},\"placed_triangles\":{placed},\"width\":{},\"height\":{},\"spp\":{},\"runs\":{},\"device\":{:?},\"bvh_build_s\":{bvh:.6},\"build_triangles_per_s\":{built:.0},\"first_sample_s\":{first:.6},\"samples_per_s\":{sps:.1},\"rays_per_s\":{rps:.1}}}",
                name, case.width, case.height, case.spp, args.runs, context.info().name
            );
        } else {
            println!(
                "{:<18} {:>9} {:>6} {:>10} {:>10} {:>12} {:>14} {:>12}",
                name,
                format!("{}x{}", case.width, case.height),
                case.spp,
                format_duration(Duration::from_secs_f64(bvh)),
                format!("{}tri", si(built)),
                format_duration(Duration::from_secs_f64(first)),
                si(sps),
                si(rps)
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::is_selected;

    #[test]
    fn scene_words_select_by_file_name_ignoring_case() {
        let words = |w: &[&str]| w.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(is_selected("Sponza/Sponza.gltf", &[]));
        assert!(is_selected("Sponza/Sponza.gltf", &words(&["sponza"])));
        assert!(is_selected("cornell-box.gltf", &words(&["CORNELL", "sky"])));
        assert!(!is_selected("outdoor.gltf", &words(&["cornell", "sponza"])));
    }
}
