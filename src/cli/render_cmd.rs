//! `bounce render`, `bounce resume` and `bounce merge`: their arguments, and settings from
//! those or from a checkpoint (refusing one that does not match). The job itself runs in job.rs.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context as _, Result};

use super::job::{header_value, run_job, scene_fingerprint, state_from_checkpoint, Job};
use super::Outcome;
use crate::output::{self, Format, PngSettings, Tonemap};
use crate::render::checkpoint::{self, Checkpoint};
use crate::render::{
    self, identity_differences, parse_duration, parse_sample_range, Aov, EnvironmentSettings,
    FilmState, PreparedScene, RenderSettings,
};

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The glTF scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Output image; the extension picks the format (.png tone mapped, .exr linear). Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Samples per pixel (default 64, or unlimited when --time or --noise is given).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..), conflicts_with = "sample_range")]
    pub spp: Option<u32>,
    /// Render exactly samples [START, END) of the sample sequence (for splitting a render).
    #[arg(long, value_name = "START..END", value_parser = parse_sample_range)]
    pub sample_range: Option<(u32, u32)>,
    /// Stop after the batch that crosses this wall time (e.g. 90s, 10m, 1h).
    #[arg(long, value_parser = parse_duration)]
    pub time: Option<Duration>,
    /// Stop when the estimated relative error falls below this (e.g. 0.02); pixels below it
    /// stop taking samples.
    #[arg(long, value_parser = parse_noise)]
    pub noise: Option<f32>,
    /// First-hit AOVs added as EXR layers: albedo, normal, depth (comma separated).
    #[arg(long, value_delimiter = ',')]
    pub aov: Vec<Aov>,
    /// Rewrite the outputs (and the checkpoint) this often during the render.
    #[arg(long, value_parser = parse_duration)]
    pub snapshot_every: Option<Duration>,
    /// Save the accumulation state here at every snapshot and at exit, for `bounce resume`.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue from this checkpoint; the other settings must match it.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Image width in pixels (default 1280, or from --height and the camera's aspect ratio).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (default: from the width and the camera's aspect ratio).
    #[arg(long)]
    pub height: Option<u32>,
    /// Most scattering events per path.
    #[arg(long, default_value_t = 16)]
    pub max_bounces: u32,
    /// How paths find light: mis (light sampling and BSDF sampling combined), bsdf or light.
    #[arg(long, default_value = "mis")]
    pub sampling: render::Sampling,
    /// Render the glTF specification's single-scattering BSDF, without compensating the
    /// energy rough GGX loses (what comparisons with other renderers' plain GGX use).
    #[arg(long)]
    pub no_energy_compensation: bool,
    /// Run the trace kernel with every feature compiled in instead of one specialised to the
    /// scene (same image, slower on CPU devices): for checking the specialisation.
    #[arg(long)]
    pub full_kernel: bool,
    /// Random numbers: sobol (Owen-scrambled Sobol points) or independent (a PCG stream).
    #[arg(long, default_value = "sobol")]
    pub sampler: render::SamplerKind,
    /// Cap each sample's largest channel at L to tame fireflies (biased; off by default).
    #[arg(long, value_name = "L", value_parser = parse_clamp)]
    pub clamp: Option<f32>,
    /// Seed of the sample sequence; the same seed gives the same image.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Constant environment radiance, linear RGB [default: 0,0,0; 1,1,1 for a scene without
    /// lights of its own, rendered without --env]
    #[arg(long, value_name = "R,G,B", value_parser = parse_rgb)]
    pub background: Option<[f32; 3]>,
    /// Environment map: an equirectangular HDR image (.exr or .hdr) around the scene, +Y up.
    #[arg(long, value_name = "FILE", conflicts_with = "background")]
    pub env: Option<PathBuf>,
    /// Turn the environment map about +Y by this many degrees (counter-clockwise from above).
    #[arg(long, value_name = "DEGREES", requires = "env", default_value_t = 0.0,
          allow_negative_numbers = true, value_parser = parse_finite)]
    pub env_rotate: f32,
    /// Scale the environment map's radiance.
    #[arg(long, value_name = "SCALE", requires = "env", default_value_t = 1.0,
          allow_negative_numbers = true, value_parser = parse_intensity)]
    pub env_intensity: f32,
    /// Whether camera rays see the environment map (it lights the scene either way).
    #[arg(long, value_name = "BOOL", requires = "env", default_value_t = true,
          action = clap::ArgAction::Set)]
    pub env_visible: bool,
    /// glTF camera by name or index (default: the first; none: frame the scene).
    #[arg(long)]
    pub camera: Option<String>,
    /// Place the camera here instead of the scene's (with --look-at).
    #[arg(long, value_name = "X,Y,Z", value_parser = render::parse_vec3, requires = "look_at",
          conflicts_with = "camera", allow_hyphen_values = true)]
    pub look_from: Option<glam::Vec3>,
    /// The point the camera placed by --look-from looks at.
    #[arg(long, value_name = "X,Y,Z", value_parser = render::parse_vec3, requires = "look_from",
          allow_hyphen_values = true)]
    pub look_at: Option<glam::Vec3>,
    /// Up direction of the camera placed by --look-from.
    #[arg(long, value_name = "X,Y,Z", value_parser = render::parse_vec3, requires = "look_from",
          default_value = "0,1,0", allow_hyphen_values = true)]
    pub up: glam::Vec3,
    /// Vertical field of view in degrees of a perspective camera [default: the scene camera's;
    /// 40 for one placed by --look-from]
    #[arg(long, value_name = "DEGREES", value_parser = parse_fov)]
    pub fov: Option<f32>,
    /// Depth of field: the radius of a thin lens, in scene units (0: a pinhole).
    #[arg(long, value_name = "RADIUS", value_parser = parse_radius, default_value_t = 0.0)]
    pub aperture: f32,
    /// Distance along the view direction that is sharp [default: to --look-at]
    #[arg(long, value_name = "DISTANCE", value_parser = parse_positive, requires = "aperture")]
    pub focus_distance: Option<f32>,
    /// Vulkan device by index or name substring (see `bounce devices`).
    #[arg(long)]
    pub device: Option<String>,
    /// Longest a single submission of GPU work may run (e.g. 100ms): batches are sized from
    /// measured times to stay under it, so a desktop GPU's watchdog never resets the device.
    #[arg(long, value_parser = parse_duration, default_value = "100ms")]
    pub max_submission: Duration,
    /// Exposure for PNG output, in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Tone mapper for PNG output: agx, neutral (Khronos PBR Neutral) or clamp.
    #[arg(long, default_value = "agx")]
    pub tonemap: Tonemap,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args, Debug)]
pub struct ResumeArgs {
    /// A checkpoint written by `bounce render --checkpoint`.
    pub checkpoint: PathBuf,
    /// New sample target (default: the one the render was started with).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Stop after the batch that crosses this wall time.
    #[arg(long, value_parser = parse_duration)]
    pub time: Option<Duration>,
    /// Rewrite the outputs and the checkpoint this often.
    #[arg(long, value_parser = parse_duration)]
    pub snapshot_every: Option<Duration>,
    /// Vulkan device by index or name substring.
    #[arg(long)]
    pub device: Option<String>,
    /// Longest a single submission of GPU work may run (e.g. 100ms): batches are sized from
    /// measured times to stay under it, so a desktop GPU's watchdog never resets the device.
    #[arg(long, value_parser = parse_duration, default_value = "100ms")]
    pub max_submission: Duration,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parses "R,G,B" (or a single value for gray) into finite, non-negative radiance.
pub fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let values: Vec<f32> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f32>()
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

fn parse_finite(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{s:?} is not a finite number")),
    }
}

fn parse_fov(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v > 0.0 && v < 180.0 => Ok(v),
        _ => Err(format!(
            "{s:?} is not a field of view between 0 and 180 degrees"
        )),
    }
}

fn parse_radius(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "{s:?} is not a lens radius (a number of at least 0)"
        )),
    }
}

fn parse_positive(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a positive number")),
    }
}

fn parse_intensity(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a non-negative scale")),
    }
}

/// Loads the environment map the settings name into the prepared scene, printing what
/// loading changed.
fn load_environment(prepared: &mut PreparedScene, settings: &RenderSettings) -> Result<()> {
    if let Some(env) = &settings.environment {
        let warnings = prepared.load_environment(env)?;
        print_warnings(&env.path, &warnings);
    }
    Ok(())
}

fn parse_clamp(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a positive radiance")),
    }
}

fn parse_noise(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 && v < 1.0 => Ok(v),
        _ => Err(format!(
            "{s:?} is not a relative error between 0 and 1 (e.g. 0.02)"
        )),
    }
}

pub fn print_warnings(path: &Path, warnings: &[String]) {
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

pub fn render(args: &RenderArgs) -> Result<Outcome> {
    let outputs = if args.outputs.is_empty() {
        let stem = args.scene.file_stem().unwrap_or_default().to_string_lossy();
        vec![PathBuf::from(format!("{stem}.png"))]
    } else {
        args.outputs.clone()
    };
    check_outputs(&outputs)?;
    let budgeted = args.time.is_some() || args.noise.is_some();
    let (sample_start, spp) = match (args.sample_range, args.spp) {
        (Some((start, count)), _) => (start, count),
        (None, Some(spp)) => (0, spp),
        (None, None) if budgeted => (0, u32::MAX),
        (None, None) => (0, 64),
    };
    let mut settings = RenderSettings {
        width: args.width,
        height: args.height,
        spp,
        sample_start,
        time: args.time,
        noise: args.noise,
        aovs: args.aov.clone(),
        max_bounces: args.max_bounces,
        sampling: args.sampling,
        clamp: args.clamp,
        sampler: args.sampler,
        energy_compensation: !args.no_energy_compensation,
        seed: args.seed,
        background: args.background.unwrap_or([0.0; 3]),
        environment: args.env.as_ref().map(|path| EnvironmentSettings {
            path: path.clone(),
            rotation_degrees: args.env_rotate,
            intensity: args.env_intensity,
            visible: args.env_visible,
        }),
        camera: args.camera.clone(),
        camera_overrides: render::CameraOverrides {
            look: args
                .look_from
                .zip(args.look_at)
                .map(|(from, at)| render::LookAt {
                    from,
                    at,
                    up: args.up,
                }),
            yfov: args.fov.map(f32::to_radians),
            aperture: args.aperture,
            focus_distance: args.focus_distance,
        },
        batch: None,
        full_kernel: args.full_kernel,
        max_submission: args.max_submission,
    };
    let mut prepared = PreparedScene::load(&args.scene)?;
    print_warnings(&args.scene, &prepared.scene.warnings);
    if args.background.is_none() && args.env.is_none() && !prepared.has_lights() {
        settings.background = render::DEFAULT_LIGHTING;
        eprintln!(
            "note: {} has no lights, so it is lit by a uniform white environment of radiance 1; \
             --background 0,0,0 renders it without",
            args.scene.display()
        );
    }
    load_environment(&mut prepared, &settings)?;
    let (camera, size) = prepared
        .camera(&settings)
        .with_context(|| args.scene.display().to_string())?;
    let job = Job {
        scene_fingerprint: scene_fingerprint(&prepared),
        scene_path: args.scene.clone(),
        prepared,
        settings,
        camera,
        size,
        outputs,
        png: PngSettings {
            exposure_ev: args.exposure,
            tonemap: args.tonemap,
        },
        checkpoint: args.checkpoint.clone().or_else(|| args.resume.clone()),
        snapshot_every: args.snapshot_every,
        device: args.device.clone(),
        quiet: args.quiet,
    };
    let state = match &args.resume {
        None => FilmState::new(
            size.0,
            size.1,
            !job.settings.aovs.is_empty(),
            job.settings.noise.is_some(),
        ),
        Some(path) => {
            let c = checkpoint::read_checkpoint(path)?;
            check_resumable(path, &c, &job)?;
            state_from_checkpoint(
                &c,
                !job.settings.aovs.is_empty(),
                job.settings.noise.is_some(),
            )?
        }
    };
    run_job(&job, state)
}

/// Refuses to continue a checkpoint with another scene or other settings, saying what differs.
fn check_resumable(path: &Path, c: &Checkpoint, job: &Job) -> Result<()> {
    let mut differences = Vec::new();
    if c.get("bounce_version") != Some(env!("CARGO_PKG_VERSION")) {
        differences.push(format!(
            "bounce version: {} vs {}",
            c.get("bounce_version").unwrap_or("?"),
            env!("CARGO_PKG_VERSION")
        ));
    }
    if c.get("scene_fingerprint") != Some(job.scene_fingerprint.as_str()) {
        differences.push(format!(
            "the scene data changed ({} was rendered from {})",
            path.display(),
            c.get("scene").unwrap_or("?")
        ));
    }
    differences.extend(identity_differences(
        c.get("identity").unwrap_or(""),
        &job.identity(),
    ));
    let stored = |key: &str| c.get(key).unwrap_or("").to_string();
    let noise = job
        .settings
        .noise
        .map(|n| n.to_string())
        .unwrap_or_default();
    if stored("noise") != noise {
        differences.push(format!("noise: {:?} vs {noise:?}", stored("noise")));
    }
    if stored("sample_start") != job.settings.sample_start.to_string() {
        differences.push(format!(
            "sample range start: {} vs {}",
            stored("sample_start"),
            job.settings.sample_start
        ));
    }
    if !differences.is_empty() {
        bail!(
            "cannot resume {}: it was made with different settings: {}",
            path.display(),
            differences.join("; ")
        );
    }
    Ok(())
}

pub fn resume(args: &ResumeArgs) -> Result<Outcome> {
    let c = checkpoint::read_checkpoint(&args.checkpoint)?;
    let ck = |key: &str| c.get(key).unwrap_or("").to_string();
    let scene_path = PathBuf::from(ck("scene"));
    let aovs: Vec<Aov> = ck("aovs")
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(anyhow::Error::msg))
        .collect::<Result<_>>()?;
    let noise: Option<f32> = match ck("noise").as_str() {
        "" => None,
        n => Some(n.parse().context("the checkpoint's noise target")?),
    };
    let settings = RenderSettings {
        width: Some(c.width),
        height: Some(c.height),
        spp: args.spp.map_or_else(|| header_value(&c, "spp"), Ok)?,
        sample_start: header_value(&c, "sample_start")?,
        time: args.time,
        noise,
        aovs,
        max_bounces: header_value(&c, "max_bounces")?,
        sampling: ck("sampling").parse().map_err(anyhow::Error::msg)?,
        sampler: ck("sampler").parse().map_err(anyhow::Error::msg)?,
        energy_compensation: header_value(&c, "energy_compensation")?,
        clamp: match ck("clamp").as_str() {
            "" => None,
            c => Some(c.parse().context("the checkpoint's clamp")?),
        },
        seed: header_value(&c, "seed")?,
        background: parse_rgb(&ck("background")).map_err(anyhow::Error::msg)?,
        environment: match ck("env").as_str() {
            "" => None,
            path => Some(EnvironmentSettings {
                path: PathBuf::from(path),
                rotation_degrees: header_value(&c, "env_rotate")?,
                intensity: header_value(&c, "env_intensity")?,
                visible: header_value(&c, "env_visible")?,
            }),
        },
        camera: Some(ck("camera")).filter(|s| !s.is_empty()),
        camera_overrides: render::CameraOverrides::parse(&ck("camera_overrides"))
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("the checkpoint {}", args.checkpoint.display()))?,
        batch: None,
        full_kernel: false,
        max_submission: args.max_submission,
    };
    let mut prepared = PreparedScene::load(&scene_path)
        .with_context(|| format!("resuming {}", args.checkpoint.display()))?;
    load_environment(&mut prepared, &settings)
        .with_context(|| format!("resuming {}", args.checkpoint.display()))?;
    let (camera, size) = prepared.camera(&settings)?;
    let outputs: Vec<PathBuf> = c
        .header
        .iter()
        .filter(|(k, _)| k.starts_with("output."))
        .map(|(_, v)| PathBuf::from(v))
        .collect();
    check_outputs(&outputs)?;
    let job = Job {
        scene_fingerprint: scene_fingerprint(&prepared),
        scene_path,
        prepared,
        settings,
        camera,
        size,
        outputs,
        png: PngSettings {
            exposure_ev: header_value(&c, "exposure")?,
            tonemap: ck("tonemap").parse().map_err(|e| anyhow::anyhow!("{e}"))?,
        },
        checkpoint: Some(args.checkpoint.clone()),
        snapshot_every: args.snapshot_every,
        device: args.device.clone(),
        quiet: args.quiet,
    };
    check_resumable(&args.checkpoint, &c, &job)?;
    let state = state_from_checkpoint(
        &c,
        !job.settings.aovs.is_empty(),
        job.settings.noise.is_some(),
    )?;
    if state.samples_done > job.settings.spp {
        bail!(
            "{} already has {} spp, more than the target {}",
            args.checkpoint.display(),
            state.samples_done,
            job.settings.spp
        );
    }
    run_job(&job, state)
}

pub fn merge(inputs: &[PathBuf], output: &Path) -> Result<()> {
    check_outputs(&[output.to_path_buf()])?;
    if output::format_for(output)? != Format::Exr {
        bail!(
            "cannot write {}: merged renders are EXR files",
            output.display()
        );
    }
    let merged = render::merge::merge(inputs, output)?;
    let ranges: Vec<String> = merged
        .ranges
        .iter()
        .map(|(a, b)| format!("{a}..{b}"))
        .collect();
    println!(
        "merged {} renders, samples {} ({} spp) -> {}",
        merged.inputs,
        ranges.join(","),
        merged.spp,
        output.display()
    );
    Ok(())
}
