//! The command line: argument parsing (clap derive) and the wiring of library stages for each
//! subcommand. Exit codes: 0 success, 1 error (one-line cause chain on stderr), 2 bad usage.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use clap::{Parser, Subcommand};

use crate::bench;
use crate::gpu::{self, Context};
use crate::output::{self, PngSettings, Tonemap};
use crate::render::{self, PreparedScene, RenderSettings, RenderStats};

#[derive(Parser, Debug)]
#[command(
    name = "bounce",
    version,
    about = "A physically based path tracer for glTF scenes, on Vulkan compute"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a glTF 2.0 scene (.gltf or .glb) to PNG and/or EXR.
    Render(RenderArgs),
    /// Print what a scene contains and how its BVH came out.
    Info {
        /// The glTF scene.
        scene: PathBuf,
    },
    /// List the Vulkan devices (the index or a name substring goes to --device).
    Devices,
    /// Render the bundled scenes at fixed settings and report speed.
    Bench(bench::BenchArgs),
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The glTF scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Output image; the extension picks the format (.png tone mapped, .exr linear). Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Samples per pixel.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    /// Image width in pixels (default 1280, or from --height and the camera's aspect ratio).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: from the width and the camera's aspect ratio).
    #[arg(long)]
    pub height: Option<u32>,
    /// Most scattering events per path.
    #[arg(long, default_value_t = 16)]
    pub max_bounces: u32,
    /// Seed of the sample sequence; the same seed gives the same image.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Constant environment radiance, linear RGB.
    #[arg(long, value_name = "R,G,B", value_parser = parse_rgb, default_value = "0,0,0")]
    pub background: [f32; 3],
    /// glTF camera by name or index (default: the first; none: frame the scene).
    #[arg(long)]
    pub camera: Option<String>,
    /// Vulkan device by index or name substring (see `bounce devices`).
    #[arg(long)]
    pub device: Option<String>,
    /// Exposure for PNG output, in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Tone mapper for PNG output: agx, neutral (Khronos PBR Neutral) or clamp.
    #[arg(long, default_value = "agx")]
    pub tonemap: Tonemap,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parses "R,G,B" (or a single value for gray) into finite, non-negative radiance.
pub fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let values: Vec<f32> = parts
        .iter()
        .map(|p| {
            p.parse::<f32>()
                .map_err(|_| format!("{p:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let rgb = match values.as_slice() {
        [v] => [*v; 3],
        [r, g, b] => [*r, *g, *b],
        _ => return Err(format!("expected R,G,B (three numbers), got {s:?}")),
    };
    if rgb.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return Err(format!(
            "radiance must be finite and non-negative, got {s:?}"
        ));
    }
    Ok(rgb)
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(args) => render_command(&args),
        Command::Info { scene } => info_command(&scene),
        Command::Devices => devices_command(),
        Command::Bench(args) => bench::run(&args),
    }
}

fn print_warnings(path: &Path, warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
}

/// Refuses outputs that cannot be written before spending time on the render.
fn check_outputs(outputs: &[PathBuf]) -> Result<()> {
    for out in outputs {
        output::format_for(out)?;
        let dir = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            bail!(
                "cannot write {}: the directory {} does not exist",
                out.display(),
                dir.display()
            );
        }
        if out.is_dir() {
            bail!("cannot write {}: it is a directory", out.display());
        }
    }
    Ok(())
}

fn render_command(args: &RenderArgs) -> Result<()> {
    let outputs = if args.outputs.is_empty() {
        let stem = args.scene.file_stem().unwrap_or_default().to_string_lossy();
        vec![PathBuf::from(format!("{stem}.png"))]
    } else {
        args.outputs.clone()
    };
    check_outputs(&outputs)?;
    let settings = RenderSettings {
        width: args.width,
        height: args.height,
        spp: args.spp,
        max_bounces: args.max_bounces,
        seed: args.seed,
        background: args.background,
        camera: args.camera.clone(),
        batch: None,
    };
    let prepared = PreparedScene::load(&args.scene)?;
    print_warnings(&args.scene, &prepared.scene.warnings);
    // Settings errors (camera, size) before opening the device.
    prepared
        .camera(&settings)
        .with_context(|| args.scene.display().to_string())?;
    let context = Context::new(args.device.as_deref())?;
    let bar = progress_bar(args.quiet, args.spp);
    let (image, stats) =
        render::render_prepared(&context, &prepared, &settings, &mut |done, _| {
            bar.set_position(u64::from(done))
        })?;
    bar.finish_and_clear();
    let png = PngSettings {
        exposure_ev: args.exposure,
        tonemap: args.tonemap,
    };
    let metadata = vec![
        (
            "bounce:version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("bounce:spp".to_string(), stats.spp.to_string()),
        ("bounce:seed".to_string(), args.seed.to_string()),
        (
            "bounce:max_bounces".to_string(),
            args.max_bounces.to_string(),
        ),
        ("bounce:device".to_string(), context.info().name.clone()),
    ];
    for out in &outputs {
        output::write(out, &image, &png, &metadata)?;
    }
    let names: Vec<String> = outputs.iter().map(|p| p.display().to_string()).collect();
    println!("{} -> {}", summary(&stats), names.join(", "));
    Ok(())
}

fn progress_bar(quiet: bool, total: u32) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(u64::from(total)),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} spp  {per_sec}  elapsed {elapsed}  eta {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// The one-line summary of a render.
pub fn summary(stats: &RenderStats) -> String {
    format!(
        "{}x{}, {} spp, {}, {} samples/s, {} rays/s",
        stats.width,
        stats.height,
        stats.spp,
        format_duration(stats.wall),
        si(stats.samples_per_second()),
        si(stats.rays_per_second())
    )
}

pub fn format_duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// A count with an SI prefix: 1.23 M.
pub fn si(x: f64) -> String {
    if x >= 1e9 {
        format!("{:.2} G", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.2} M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.2} k", x / 1e3)
    } else {
        format!("{x:.1}")
    }
}

fn info_command(path: &Path) -> Result<()> {
    let prepared = PreparedScene::load(path)?;
    print_warnings(path, &prepared.scene.warnings);
    let scene = &prepared.scene;
    let stats = prepared.bvh.stats();
    let b = scene.bounds;
    println!("scene      {}", path.display());
    println!("triangles  {}", scene.positions.len());
    println!("meshes     {} (primitive instances)", scene.meshes.len());
    println!("materials  {}", scene.materials.len());
    println!(
        "emitters   {} emissive triangles",
        scene.emissive_triangle_count()
    );
    println!(
        "bounds     [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}]",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
    );
    match scene.select_camera(None)? {
        Some(c) => println!(
            "camera     {:?}, yfov {:.2}°, the first of {}",
            c.name,
            c.yfov.to_degrees(),
            scene.cameras.len()
        ),
        None => println!("camera     none: an automatic camera frames the bounds"),
    }
    println!(
        "bvh        {} nodes, {} leaves, depth {}, SAH cost {:.2}, largest leaf {}",
        stats.node_count, stats.leaf_count, stats.depth, stats.sah_cost, stats.max_leaf_size
    );
    println!(
        "time       load {}, BVH build {}",
        format_duration(prepared.load_time),
        format_duration(prepared.bvh_time)
    );
    Ok(())
}

fn devices_command() -> Result<()> {
    let devices = gpu::list_devices()?;
    if devices.is_empty() {
        return Err(gpu::GpuError::NoDevice.into());
    }
    let default = gpu::preferred(&devices);
    for (i, d) in devices.iter().enumerate() {
        let mark = if Some(i) == default {
            "  (default)"
        } else {
            ""
        };
        println!("{}{mark}", d.describe());
    }
    Ok(())
}
