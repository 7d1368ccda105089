//! Helpers shared by the integration tests: one validated device for the whole run, scene
//! paths, temporary directories, running the binary, and (in stats.rs) the chi-square test.

#![allow(dead_code)]

pub mod stats;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard, OnceLock};

use bounce::gpu::{Context, Validation};
use bounce::output::Image;

/// The device every GPU test shares, behind a lock: lavapipe on two cores gains nothing from
/// running several renders at once, and one instance keeps the validation layer loaded once.
/// Validation is always on; `BOUNCE_VALIDATION=sync` adds synchronization validation.
pub fn gpu() -> MutexGuard<'static, Context> {
    static CONTEXT: OnceLock<Mutex<Context>> = OnceLock::new();
    let context = CONTEXT.get_or_init(|| {
        let validation = match Validation::from_env() {
            Validation::Sync => Validation::Sync,
            _ => Validation::On,
        };
        let device = std::env::var("BOUNCE_TEST_DEVICE").ok();
        let context = Context::with_validation(device.as_deref(), validation)
            .unwrap_or_else(|e| panic!("the GPU tests need a Vulkan device: {e}"));
        Mutex::new(context)
    });
    // A test that failed while holding the lock leaves the device usable.
    context.lock().unwrap_or_else(|e| e.into_inner())
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scene_path(name: &str) -> PathBuf {
    repo().join("scenes").join(name)
}

pub use bounce::harness::temp_dir;

/// Runs the bounce binary with validation on.
pub fn bounce(args: &[&str]) -> Output {
    bounce_with_env(args, &[])
}

/// [`bounce`] with extra environment variables.
pub fn bounce_with_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(args)
        .env("BOUNCE_VALIDATION", validation_env())
        .envs(env.iter().copied())
        .output()
        .expect("run bounce")
}

fn validation_env() -> &'static str {
    match Validation::from_env() {
        Validation::Sync => "sync",
        _ => "1",
    }
}

/// Runs `bounce render SCENE -o OUT ARGS... --quiet` and checks that it succeeded; returns
/// what it printed on stderr.
pub fn render_ok(scene: &Path, out: &Path, args: &[&str]) -> String {
    let mut all = vec![
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    all.push("--quiet");
    let o = bounce(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    stderr(&o)
}

/// Runs `bounce resume CHECKPOINT ARGS... --quiet` and checks that it succeeded.
pub fn resume_ok(checkpoint: &Path, args: &[&str]) {
    let mut all = vec!["resume", checkpoint.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push("--quiet");
    let o = bounce(&all);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The pixels of the EXR at `path`.
pub fn exr_pixels(path: &Path) -> Vec<[f32; 4]> {
    bounce::output::read_exr(path).unwrap().0.pixels
}

/// The settings identity a film EXR at `path` records (its `bounce:settings` attribute).
pub fn recorded_settings(path: &Path) -> String {
    let (_, _, _, metadata) = bounce::output::read_film_exr(path).unwrap();
    metadata
        .into_iter()
        .find(|(k, _)| k == "bounce:settings")
        .unwrap()
        .1
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Rec. 709 luminance.
pub fn luminance(p: [f32; 4]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

pub fn mean_luminance(image: &Image) -> f64 {
    image.pixels.iter().map(|p| luminance(*p)).sum::<f64>() / image.pixels.len() as f64
}

/// Relative MSE over pixels and channels: mean of (a - b)^2 / (reference^2 + eps), the form
/// pbrt and Mitsuba report (eps keeps black pixels from dominating).
pub fn rel_mse(a: &Image, b: &Image, reference: &Image) -> f64 {
    const EPS: f64 = 1e-2;
    let mut sum = 0.0;
    for ((pa, pb), pr) in a.pixels.iter().zip(&b.pixels).zip(&reference.pixels) {
        for c in 0..3 {
            let d = f64::from(pa[c]) - f64::from(pb[c]);
            let r = f64::from(pr[c]);
            sum += d * d / (r * r + EPS);
        }
    }
    sum / (3 * a.pixels.len()) as f64
}

/// Mean luminance of the average of two independent renders, and its standard error.
pub fn mean_and_sigma(a: &Image, b: &Image) -> (f64, f64) {
    let n = a.pixels.len() as f64;
    let var_sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| (luminance(*pa) - luminance(*pb)).powi(2) / 2.0)
        .sum();
    let mean = (mean_luminance(a) + mean_luminance(b)) / 2.0;
    // The mean of two renders: half the variance of one.
    (mean, (var_sum / (n * n) / 2.0).sqrt())
}

/// The film sums (radiance, second moments, the AOVs `settings` asks for) of a render of
/// `prepared`, with no adaptive sampling.
pub fn render_film(
    prepared: &bounce::render::PreparedScene,
    settings: &bounce::render::RenderSettings,
) -> bounce::film::FilmState {
    use bounce::render;
    let context = gpu();
    let (camera, (width, height)) = prepared.camera(settings).unwrap();
    let scene = prepared.upload(&context).unwrap();
    let state = bounce::film::FilmState::new(width, height, !settings.aovs.is_empty(), false);
    render::render_state(
        &context,
        &scene,
        &camera,
        settings,
        state,
        &mut render::Quiet,
    )
    .unwrap()
    .0
}

/// A `size`² render of `prepared` with one bounce (direct light only), by `sampling`.
pub fn render_direct(
    prepared: &bounce::render::PreparedScene,
    size: u32,
    sampling: bounce::render::Sampling,
    spp: u32,
    seed: u32,
) -> Image {
    use bounce::render::{self, RenderSettings};
    let settings = RenderSettings {
        width: Some(size),
        height: Some(size),
        spp,
        seed,
        sampling,
        max_bounces: 1,
        ..RenderSettings::default()
    };
    let context = gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

/// Renders the scene with each light-sampling strategy (two independent renders of `spp`
/// samples each, seeds distinct across strategies) and panics unless every two of them
/// agree on the mean luminance within 4 standard errors: unbiased estimators converge to the
/// same image. `render(sampling, spp, seed)` makes one render.
pub fn assert_strategies_agree(
    what: &str,
    modes: &[(bounce::render::Sampling, u32)],
    render: impl Fn(bounce::render::Sampling, u32, u32) -> Image,
) {
    let stats: Vec<(f64, f64)> = modes
        .iter()
        .enumerate()
        .map(|(k, &(mode, spp))| {
            let seed = 2 * k as u32 + 1;
            mean_and_sigma(&render(mode, spp, seed), &render(mode, spp, seed + 1))
        })
        .collect();
    println!("{what}: mean luminance of {modes:?}: {stats:?}");
    for i in 0..stats.len() {
        for j in i + 1..stats.len() {
            let ((a, sa), (b, sb)) = (stats[i], stats[j]);
            let sigma = (sa * sa + sb * sb).sqrt();
            assert!(
                (a - b).abs() <= 4.0 * sigma,
                "{what}: {:?} vs {:?}: {a} vs {b} (sigma {sigma})",
                modes[i].0,
                modes[j].0
            );
        }
    }
}

/// Reads the whole of a file, for byte comparisons.
pub fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// A scene of bare triangles: one white diffuse material, face normals.
pub fn scene_of_triangles(positions: Vec<[glam::Vec3; 3]>) -> bounce::scene::Scene {
    use bounce::scene::{Bounds, Material, Scene};
    let normals = positions
        .iter()
        .map(|[a, b, c]| [(*b - *a).cross(*c - *a).normalize_or(glam::Vec3::Z); 3])
        .collect();
    let mut min = glam::Vec3::splat(f32::MAX);
    let mut max = glam::Vec3::splat(f32::MIN);
    for p in positions.iter().flatten() {
        min = min.min(*p);
        max = max.max(*p);
    }
    Scene {
        triangle_materials: vec![0; positions.len()],
        normals,
        positions,
        attributes: Default::default(),
        materials: vec![Material::lambertian("white", glam::Vec3::ONE)],
        textures: Vec::new(),
        images: Vec::new(),
        extensions_used: Vec::new(),
        material_variants: Vec::new(),
        chosen_variant: None,
        animations: Vec::new(),
        chosen_animation: None,
        meshes: Vec::new(),
        shared_meshes: Vec::new(),
        instances: Vec::new(),
        cameras: Vec::new(),
        lights: Vec::new(),
        bounds: Bounds { min, max },
        warnings: Vec::new(),
    }
}

/// A square of side 2 `half` in the plane z = `z`, centred on the z axis, as a POSITION accessor
/// of `doc` (bounds included): counter-clockwise seen from +z when `facing_up`, else from -z.
/// Drawn with indices 0 1 2 0 2 3.
pub fn z_square(
    doc: &mut bounce::harness::gltf_doc::Doc,
    half: f32,
    z: f32,
    facing_up: bool,
) -> usize {
    let mut corners = [
        [-half, -half, z],
        [half, -half, z],
        [half, half, z],
        [-half, half, z],
    ];
    if !facing_up {
        corners = [corners[0], corners[3], corners[2], corners[1]];
    }
    doc.floats(&corners, true)
}

/// A glTF material that is exactly Lambertian with albedo `rgb`: the dielectric without its
/// specular layer (metallic 0, KHR_materials_specular factor 0). A scene using it lists
/// KHR_materials_specular in extensionsUsed.
pub fn lambertian_json(rgb: [f32; 3]) -> serde_json::Value {
    serde_json::json!({
        "pbrMetallicRoughness": {"baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0], "metallicFactor": 0.0},
        "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}
    })
}

/// The shared glTF sample models (`BOUNCE_GLTF_ASSETS`, default `../shared/gltf-assets`), or
/// None, saying so, where they are absent.
pub fn gltf_assets() -> Option<PathBuf> {
    let dir = std::env::var_os("BOUNCE_GLTF_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("../shared/gltf-assets"));
    if dir.is_dir() {
        Some(dir)
    } else {
        println!(
            "skipped: {} not found (set BOUNCE_GLTF_ASSETS)",
            dir.display()
        );
        None
    }
}
