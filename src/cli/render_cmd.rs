//! `bounce render`, `bounce resume` and `bounce merge`: their arguments, and settings from
//! those or from a checkpoint (the library's `record` reads it and refuses one that does not
//! match). The job itself runs in job.rs.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};

use super::job::{run_job, Job};
use super::{print_warnings, Outcome};
use bounce::denoise::{DenoiseQuality, Denoiser};
use bounce::film::checkpoint;
use bounce::film::{Aov, FilmState};
use bounce::output::{self, Format, PngSettings, Tonemap};
use bounce::record::{
    film_state, parse_sample_range, scene_fingerprint, RecordError, RenderRecord, StoredRender,
};
use bounce::render::{
    self, parse_duration, parse_rgb, Camera, CameraError, PreparedScene, RenderError,
    RenderSettings, SettingsError,
};
use bounce::scene::EnvironmentSettings;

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
    /// Read every texture at full resolution, without mip maps chosen by the rays' footprints
    /// (distant textures then alias into noise): for checking the filtering.
    #[arg(long)]
    pub no_texture_lod: bool,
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
    /// KHR_materials_variants variant by name or index (default: the primitives' own
    /// materials; `bounce info` lists the variants).
    #[arg(long)]
    pub variant: Option<String>,
    /// Pose the scene at this time on an animation's timeline, in seconds (skins, morph
    /// targets and node animations; default: the nodes' own transforms).
    #[arg(long, value_name = "SECONDS", value_parser = parse_frame_time)]
    pub frame_time: Option<f32>,
    /// The animation --frame-time poses, by name or index (default: the first; `bounce
    /// info` lists them). Alone, it poses the animation at time 0.
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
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
    #[command(flatten)]
    pub denoise: DenoiseArgs,
    #[command(flatten)]
    pub display: DisplayArgs,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Denoising the outputs.
#[derive(clap::Args, Debug)]
pub struct DenoiseArgs {
    /// Also denoise the image with Intel Open Image Denoise, guided by the albedo and normal
    /// AOVs (rendered for it): EXRs get a `denoised` layer beside the raw beauty, PNGs show it.
    #[arg(long)]
    pub denoise: bool,
    /// Denoising network: high (final frames), balanced, or fast (previews; about 3x faster).
    #[arg(
        long,
        value_name = "QUALITY",
        default_value = "high",
        requires = "denoise"
    )]
    pub denoise_quality: DenoiseQuality,
}

impl DenoiseArgs {
    pub fn quality(&self) -> Option<DenoiseQuality> {
        self.denoise.then_some(self.denoise_quality)
    }
}

/// Streaming the film to a running tev viewer.
#[derive(clap::Args, Debug)]
pub struct DisplayArgs {
    /// Stream the film to the tev viewer listening at HOST:PORT (tev's default is
    /// 127.0.0.1:14158) while rendering; a viewer that goes away costs one warning.
    #[arg(long, value_name = "HOST:PORT")]
    pub display: Option<String>,
    /// Longest time between two updates sent to the viewer.
    #[arg(long, value_parser = parse_duration, default_value = "1s", requires = "display")]
    pub display_every: Duration,
}

impl DisplayArgs {
    fn viewer(&self) -> Option<super::job::ViewerSettings> {
        self.display
            .clone()
            .map(|address| super::job::ViewerSettings {
                address,
                every: self.display_every,
            })
    }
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
    #[command(flatten)]
    pub display: DisplayArgs,
    /// No progress display.
    #[arg(long, short)]
    pub quiet: bool,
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

fn parse_frame_time(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{s:?} is not a time in seconds")),
    }
}

fn parse_intensity(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a non-negative scale")),
    }
}

/// Loads and lowers the scene at `path` with the environment map the settings name, printing
/// what loading changed. The scene's warnings come first, so that they are printed even when
/// the map then fails to load.
fn prepare(path: &Path, settings: &RenderSettings) -> Result<PreparedScene> {
    let started = Instant::now();
    let options = bounce::scene::LoadOptions {
        variant: settings.variant.clone(),
        animation: settings.animation.clone(),
        ..Default::default()
    };
    let scene = bounce::scene::load_with_options(path, &options)?;
    print_warnings(path, &scene.warnings);
    let prepared =
        PreparedScene::from_scene_with_environment(scene, started, settings.environment.as_ref())?;
    if let Some(env) = &settings.environment {
        print_warnings(&env.path, &prepared.environment_warnings);
    }
    Ok(prepared)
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

/// The camera and image size `settings` give the scene; a camera override that cannot be
/// applied is named by the options that asked for it.
fn camera_of(prepared: &PreparedScene, settings: &RenderSettings) -> Result<(Camera, (u32, u32))> {
    prepared.camera(settings).map_err(|e| match &e {
        RenderError::Settings(SettingsError::Camera(refused)) => {
            anyhow::anyhow!("{refused} ({})", camera_flags(refused))
        }
        _ => e.into(),
    })
}

/// The options behind a refused camera override.
fn camera_flags(error: &CameraError) -> &'static str {
    match error {
        CameraError::FovOnOrthographic => "--fov",
        CameraError::FocusWithoutLens => "--focus-distance needs --aperture above 0",
        CameraError::LensOnOrthographic => "--aperture",
        CameraError::LensWithoutFocus => "--aperture needs --focus-distance or --look-at",
        CameraError::FocusBehind(_) => "--focus-distance",
        CameraError::SamePoint => "--look-from, --look-at",
        CameraError::ZeroUp | CameraError::UpAlongView => "--up",
    }
}

/// The denoiser, when `--denoise` asks for one; a missing library is an error naming how
/// to install it.
fn load_denoiser(quality: Option<DenoiseQuality>) -> Result<Option<Denoiser>> {
    match quality {
        None => Ok(None),
        Some(quality) => Ok(Some(Denoiser::load(quality).context("--denoise")?)),
    }
}

/// The AOVs asked for, with the albedo and normal that guide the denoiser when denoising.
fn with_denoising_aovs(asked: &[Aov], denoise: bool) -> Vec<Aov> {
    let mut aovs = asked.to_vec();
    if denoise {
        for aov in [Aov::Albedo, Aov::Normal] {
            if !aovs.contains(&aov) {
                aovs.push(aov);
            }
        }
    }
    aovs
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
    // Before the render, so a missing library costs no render time.
    let denoiser = load_denoiser(args.denoise.quality())?;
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
        aovs: with_denoising_aovs(&args.aov, args.denoise.denoise),
        max_bounces: args.max_bounces,
        sampling: args.sampling,
        clamp: args.clamp,
        sampler: args.sampler,
        energy_compensation: !args.no_energy_compensation,
        texture_lod: !args.no_texture_lod,
        seed: args.seed,
        background: args.background.unwrap_or([0.0; 3]),
        environment: args.env.as_ref().map(|path| EnvironmentSettings {
            path: path.clone(),
            rotation_degrees: args.env_rotate,
            intensity: args.env_intensity,
            visible: args.env_visible,
        }),
        camera: args.camera.clone(),
        variant: args.variant.clone(),
        animation: (args.frame_time.is_some() || args.animation.is_some()).then(|| {
            bounce::scene::AnimationChoice {
                animation: args.animation.clone(),
                time: args.frame_time.unwrap_or(0.0),
            }
        }),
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
    let prepared = prepare(&args.scene, &settings)?;
    // Recorded by name, so a variant chosen by its index resumes and merges with it by name.
    settings.variant.clone_from(&prepared.scene.chosen_variant);
    if let (Some(choice), Some((name, _))) =
        (&mut settings.animation, &prepared.scene.chosen_animation)
    {
        choice.animation = Some(name.clone());
    }
    if args.background.is_none() && args.env.is_none() && !prepared.has_lights() {
        settings.background = render::DEFAULT_LIGHTING;
        eprintln!(
            "note: {} has no lights, so it is lit by a uniform white environment of radiance 1; \
             --background 0,0,0 renders it without",
            args.scene.display()
        );
    }
    let (camera, size) =
        camera_of(&prepared, &settings).with_context(|| args.scene.display().to_string())?;
    let job = Job {
        record: RenderRecord {
            scene_path: args.scene.clone(),
            scene_fingerprint: scene_fingerprint(&prepared.arrays),
            settings,
            size,
            camera,
            outputs,
            png: PngSettings {
                exposure_ev: args.exposure,
                tonemap: args.tonemap,
            },
            denoise: args.denoise.quality(),
        },
        prepared,
        checkpoint: args.checkpoint.clone().or_else(|| args.resume.clone()),
        snapshot_every: args.snapshot_every,
        device: args.device.clone(),
        quiet: args.quiet,
        denoiser,
        viewer: args.display.viewer(),
    };
    let state = match &args.resume {
        None => FilmState::new(
            size.0,
            size.1,
            !job.record.settings.aovs.is_empty(),
            job.record.settings.noise.is_some(),
        ),
        Some(path) => resumed_state(path, &checkpoint::read_checkpoint(path)?, &job.record)?,
    };
    run_job(&job, state)
}

/// The film of checkpoint `c` (read from `path`), when `record` may continue it.
fn resumed_state(
    path: &Path,
    c: &checkpoint::Checkpoint,
    record: &RenderRecord,
) -> Result<FilmState> {
    record.check_resumable(path, c)?;
    let settings = &record.settings;
    film_state(c, !settings.aovs.is_empty(), settings.noise.is_some())
        .with_context(|| path.display().to_string())
}

pub fn resume(args: &ResumeArgs) -> Result<Outcome> {
    let path = &args.checkpoint;
    let c = checkpoint::read_checkpoint(path)?;
    let stored = StoredRender::from_checkpoint(&c).with_context(|| path.display().to_string())?;
    let denoiser = load_denoiser(stored.denoise)?;
    let settings = RenderSettings {
        spp: args.spp.unwrap_or(stored.settings.spp),
        time: args.time,
        max_submission: args.max_submission,
        ..stored.settings
    };
    let resuming = || format!("resuming {}", path.display());
    let prepared = prepare(&stored.scene_path, &settings).with_context(resuming)?;
    let (camera, size) = camera_of(&prepared, &settings)?;
    check_outputs(&stored.outputs)?;
    let job = Job {
        record: RenderRecord {
            scene_fingerprint: scene_fingerprint(&prepared.arrays),
            scene_path: stored.scene_path,
            settings,
            size,
            camera,
            outputs: stored.outputs,
            png: stored.png,
            denoise: stored.denoise,
        },
        prepared,
        checkpoint: Some(path.clone()),
        snapshot_every: args.snapshot_every,
        device: args.device.clone(),
        quiet: args.quiet,
        denoiser,
        viewer: args.display.viewer(),
    };
    let state = resumed_state(path, &c, &job.record)?;
    // `render --resume` past its target only rewrites the outputs; `resume` asks for more.
    if state.samples_done > job.record.settings.spp {
        return Err(RecordError::PastTarget {
            path: path.clone(),
            done: state.samples_done,
            target: job.record.settings.spp,
        }
        .into());
    }
    run_job(&job, state)
}

pub fn merge(inputs: &[PathBuf], output: &Path, denoise: &DenoiseArgs) -> Result<()> {
    check_outputs(&[output.to_path_buf()])?;
    if output::format_for(output)? != Format::Exr {
        bail!(
            "cannot write {}: merged renders are EXR files",
            output.display()
        );
    }
    let merged = match load_denoiser(denoise.quality())? {
        Some(denoiser) => bounce::film::merge::merge_denoised(inputs, output, &denoiser)?,
        None => bounce::film::merge::merge(inputs, output)?,
    };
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
