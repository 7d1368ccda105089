//! Measures the wavefront shape of the path tracer (bounce::harness::Wavefront: generate /
//! extend / shade / shadow stages with queues in device buffers) against the trace kernel
//! that renders (one invocation runs each path to its end), on the same scene, settings and
//! device, both specialised to the scene's features.
//!
//!     cargo run --release --example wavefront_probe -- [SCENE] [--env FILE.exr] [--size N]
//!         [--spp N] [--runs N] [--groups N] [--one-class]
//!
//! Defaults: the bundled Cornell box, 256x256, 16 spp, 16 bounces, 3 runs. Each run renders
//! the scene once each way in one process, alternating; the probe reports the median
//! samples/s of each after its first sample (kernel compile excluded) and how far the two
//! images are apart. `--one-class` shades every material with one kernel (the scene's, as the
//! trace kernel does) instead of one kernel per material class.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use bounce::gpu::Context;
use bounce::harness::{Wavefront, WavefrontOptions};
use bounce::render::{self, GpuScene, PreparedScene, RenderSettings};
use bounce::scene::EnvironmentSettings;

struct Args {
    scene: PathBuf,
    env: Option<PathBuf>,
    size: u32,
    spp: u32,
    runs: usize,
    groups: Option<u32>,
    one_class: bool,
}

fn parse_args() -> Result<Args> {
    let mut args = Args {
        scene: concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box.gltf").into(),
        env: None,
        size: 256,
        spp: 16,
        runs: 3,
        groups: None,
        one_class: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = || it.next().with_context(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--env" => args.env = Some(value()?.into()),
            "--size" => args.size = value()?.parse()?,
            "--spp" => args.spp = value()?.parse()?,
            "--runs" => args.runs = value()?.parse()?,
            "--groups" => args.groups = Some(value()?.parse()?),
            "--one-class" => args.one_class = true,
            flag if flag.starts_with("--") => bail!("unknown option {flag}"),
            _ => args.scene = arg.into(),
        }
    }
    if args.spp < 2 {
        bail!("--spp must be at least 2 (the first sample is the warm-up)");
    }
    Ok(args)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// What one wavefront render measured.
struct WavefrontRun {
    samples_per_s: f64,
    pixels: Vec<[f32; 4]>,
    groups: u32,
    classes: usize,
}

/// The wavefront's steady rate: the first sample alone (it pays for the pipelines' first
/// use), then the rest in passes of a few samples each.
fn wavefront_run(
    context: &Context,
    prepared: &PreparedScene,
    scene: &GpuScene,
    camera: &render::Camera,
    settings: &RenderSettings,
    args: &Args,
) -> Result<WavefrontRun> {
    let size = (args.size, args.size);
    let arrays = &prepared.arrays;
    let options = WavefrontOptions {
        groups: args.groups,
        split_by_material: !args.one_class,
    };
    let wavefront = Wavefront::new(context, arrays, scene, camera, settings, size, options)?;
    wavefront.pass(0, 1)?;
    let start = Instant::now();
    let mut done = 1;
    while done < args.spp {
        let count = (args.spp - done).min(4);
        wavefront.pass(done, count)?;
        done += count;
    }
    let took = start.elapsed();
    let film = wavefront.film(args.spp)?;
    let samples = f64::from(args.size * args.size) * f64::from(args.spp - 1);
    Ok(WavefrontRun {
        samples_per_s: rate(samples, took),
        pixels: film.image().pixels,
        groups: wavefront.groups(),
        classes: wavefront.classes(),
    })
}

fn rate(samples: f64, took: Duration) -> f64 {
    samples / took.as_secs_f64().max(1e-9)
}

fn main() -> Result<()> {
    let args = parse_args()?;
    let environment = args.env.clone().map(EnvironmentSettings::new);
    let settings = RenderSettings {
        width: Some(args.size),
        height: Some(args.size),
        spp: args.spp,
        environment,
        ..RenderSettings::default()
    };
    let prepared = PreparedScene::load_with_environment(&args.scene, settings.environment.as_ref())
        .with_context(|| args.scene.display().to_string())?;
    let context = Context::new(None)?;
    let (camera, size) = prepared.camera(&settings)?;
    let scene = prepared.upload(&context)?;
    let (mut mega, mut wave) = (Vec::new(), Vec::new());
    let mut images = None;
    let (mut groups, mut classes) = (0, 0);
    for _ in 0..args.runs {
        let (image, stats) = render::render(
            &context,
            &scene,
            &camera,
            &settings,
            size,
            &mut render::Quiet,
        )?;
        let pixels = f64::from(stats.width * stats.height);
        let steady = stats.wall.saturating_sub(stats.first_sample);
        mega.push(rate(stats.samples as f64 - pixels, steady));
        let run = wavefront_run(&context, &prepared, &scene, &camera, &settings, &args)?;
        wave.push(run.samples_per_s);
        (groups, classes) = (run.groups, run.classes);
        images = Some((image.pixels, run.pixels));
    }
    let (mega_image, wave_image) = images.context("--runs must be at least 1")?;
    let identical = mega_image
        .iter()
        .zip(&wave_image)
        .filter(|(a, b)| a == b)
        .count();
    let (mut diff, mut sum) = (0.0f64, 0.0f64);
    for (a, b) in mega_image.iter().zip(&wave_image) {
        for c in 0..3 {
            diff += f64::from((a[c] - b[c]).abs());
            sum += f64::from(a[c].abs());
        }
    }
    let (m, w) = (median(mega), median(wave));
    println!(
        "device {}, scene {}, {}x{}, {} spp, {} bounces, {} runs",
        context.info().name,
        args.scene.display(),
        args.size,
        args.size,
        args.spp,
        settings.max_bounces,
        args.runs
    );
    println!("megakernel  {:>12.0} samples/s", m);
    let path_bytes = bounce::kernels::WAVEFRONT_SHADE
        .struct_layout("StoredPath")
        .map_or(0, |s| s.size);
    println!(
        "wavefront   {w:>12.0} samples/s ({groups} workgroups per stage, {classes} material classes, {path_bytes} bytes of state per path)"
    );
    println!("wavefront / megakernel: {:.3}", w / m);
    println!(
        "images: {identical} of {} pixels bit-identical, mean relative difference {:.2e}",
        mega_image.len(),
        diff / sum.max(1e-30)
    );
    Ok(())
}
