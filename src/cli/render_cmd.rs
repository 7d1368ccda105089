//! `bounce render`, `bounce resume` and `bounce merge`: settings from arguments or from a
//! checkpoint, the render loop with snapshots and signal handling, and the outputs.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context as _, Result};

use super::progress::ProgressDisplay;
use super::{summary, Outcome};
use crate::gpu::Context;
use crate::output::{self, Format, Metadata, PngSettings, Tonemap};
use crate::render::checkpoint::{self, Checkpoint};
use crate::render::{
    self, identity_differences, join_identity, parse_duration, parse_sample_range, Aov, AovSums,
    FilmState, GpuScene, Observer, PinholeCamera, PreparedScene, RenderError, RenderSettings,
    StopReason,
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
    /// Random numbers: sobol (Owen-scrambled Sobol points) or independent (a PCG stream).
    #[arg(long, default_value = "sobol")]
    pub sampler: render::SamplerKind,
    /// Cap each sample's largest channel at L to tame fireflies (biased; off by default).
    #[arg(long, value_name = "L", value_parser = parse_clamp)]
    pub clamp: Option<f32>,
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

/// Everything a render job needs besides the device: what to render, how, and where to.
struct Job {
    scene_path: PathBuf,
    prepared: PreparedScene,
    settings: RenderSettings,
    camera: PinholeCamera,
    size: (u32, u32),
    outputs: Vec<PathBuf>,
    png: PngSettings,
    checkpoint: Option<PathBuf>,
    snapshot_every: Option<Duration>,
    device: Option<String>,
    quiet: bool,
    /// Hex fingerprint of the scene data the kernels read.
    scene_fingerprint: String,
}

fn scene_fingerprint(prepared: &PreparedScene) -> String {
    let a = &prepared.arrays;
    let parts = [
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.verts)),
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.shading)),
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.materials)),
    ];
    let bytes: Vec<u8> = parts.iter().flat_map(|p| p.to_le_bytes()).collect();
    format!("{:016x}", checkpoint::fingerprint_bytes(&bytes))
}

impl Job {
    fn identity(&self) -> String {
        join_identity(&self.settings.identity(self.size, &self.camera))
    }

    fn metadata(&self, state: &FilmState) -> Metadata {
        let start = self.settings.sample_start;
        vec![
            ("bounce:version".into(), env!("CARGO_PKG_VERSION").into()),
            ("bounce:scene".into(), self.scene_fingerprint.clone()),
            ("bounce:settings".into(), self.identity()),
            (
                "bounce:sample_range".into(),
                format!("{start}..{}", start + state.samples_done),
            ),
            ("bounce:spp".into(), state.samples_done.to_string()),
        ]
    }

    fn write_outputs(&self, state: &FilmState) -> Result<()> {
        let metadata = self.metadata(state);
        for out in &self.outputs {
            match output::format_for(out)? {
                Format::Exr => output::write_exr_layers(
                    out,
                    state.width,
                    state.height,
                    &state.layers(&self.settings.aovs),
                    &metadata,
                )?,
                Format::Png => output::write_png(out, &state.image(), &self.png)?,
            }
        }
        Ok(())
    }

    fn checkpoint_of(&self, state: &FilmState) -> Checkpoint {
        let s = &self.settings;
        let mut header: Vec<(String, String)> = vec![
            ("bounce_version".into(), env!("CARGO_PKG_VERSION").into()),
            ("scene".into(), self.scene_path.display().to_string()),
            ("scene_fingerprint".into(), self.scene_fingerprint.clone()),
            ("identity".into(), self.identity()),
            ("width".into(), self.size.0.to_string()),
            ("height".into(), self.size.1.to_string()),
            ("seed".into(), s.seed.to_string()),
            ("max_bounces".into(), s.max_bounces.to_string()),
            ("sampling".into(), s.sampling.to_string()),
            ("sampler".into(), s.sampler.to_string()),
            (
                "clamp".into(),
                s.clamp.map(|c| c.to_string()).unwrap_or_default(),
            ),
            ("background".into(), {
                let [r, g, b] = s.background;
                format!("{r},{g},{b}")
            }),
            ("camera".into(), s.camera.clone().unwrap_or_default()),
            (
                "aovs".into(),
                s.aovs
                    .iter()
                    .map(|a| a.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
            ),
            (
                "noise".into(),
                s.noise.map(|n| n.to_string()).unwrap_or_default(),
            ),
            ("sample_start".into(), s.sample_start.to_string()),
            ("spp".into(), s.spp.to_string()),
            ("samples_done".into(), state.samples_done.to_string()),
            ("exposure".into(), self.png.exposure_ev.to_string()),
            ("tonemap".into(), self.png.tonemap.to_string()),
        ];
        for (i, out) in self.outputs.iter().enumerate() {
            header.push((format!("output.{i}"), out.display().to_string()));
        }
        let mut buffers = vec![
            ("film".to_string(), state.film.clone()),
            ("moments".to_string(), state.moments.clone()),
        ];
        if let Some(sums) = &state.aovs {
            buffers.push(("albedo_depth".into(), sums.albedo_depth.clone()));
            buffers.push(("normal".into(), sums.normal.clone()));
        }
        Checkpoint {
            header,
            width: state.width,
            height: state.height,
            buffers,
        }
    }

    fn save(&self, state: &FilmState) -> Result<()> {
        self.write_outputs(state)?;
        if let Some(path) = &self.checkpoint {
            checkpoint::write_checkpoint(path, &self.checkpoint_of(state))?;
        }
        Ok(())
    }
}

/// The film state stored in a checkpoint.
fn state_from_checkpoint(c: &Checkpoint, aovs: bool, adaptive: bool) -> Result<FilmState> {
    let buffer = |name: &str| -> Result<Vec<[f32; 4]>> {
        Ok(c.buffer(name)
            .with_context(|| format!("the checkpoint has no {name} buffer"))?
            .to_vec())
    };
    let samples_done: u32 = header_value(c, "samples_done")?;
    let film = buffer("film")?;
    // A pixel adaptive sampling retired has fewer samples than the passes run.
    let active = adaptive.then(|| {
        film.iter()
            .map(|p| u32::from(p[3] >= samples_done as f32))
            .collect()
    });
    Ok(FilmState {
        width: c.width,
        height: c.height,
        samples_done,
        film,
        moments: buffer("moments")?,
        aovs: if aovs {
            Some(AovSums {
                albedo_depth: buffer("albedo_depth")?,
                normal: buffer("normal")?,
            })
        } else {
            None
        },
        active,
    })
}

fn header_value<T: std::str::FromStr>(c: &Checkpoint, key: &str) -> Result<T> {
    let text = c
        .get(key)
        .with_context(|| format!("the checkpoint has no {key:?}"))?;
    text.parse()
        .map_err(|_| anyhow::anyhow!("the checkpoint's {key:?} is not valid: {text:?}"))
}

/// Stops the render loop on SIGINT or SIGTERM and takes snapshots. A snapshot is written on
/// a background thread from a copy of the state, so encoding and writing the files overlaps
/// the next batches instead of stalling the device.
struct CliObserver<'scope, 'env> {
    job: &'env Job,
    display: ProgressDisplay,
    stop: Arc<AtomicBool>,
    scope: &'scope std::thread::Scope<'scope, 'env>,
    pending: Option<std::thread::ScopedJoinHandle<'scope, Result<()>>>,
}

impl CliObserver<'_, '_> {
    /// Waits for the snapshot being written, if any, and reports its failure.
    fn finish_snapshot(&mut self) -> Result<()> {
        match self.pending.take() {
            Some(handle) => handle
                .join()
                .map_err(|_| anyhow::anyhow!("the snapshot writer panicked"))?
                .context("writing a snapshot"),
            None => Ok(()),
        }
    }
}

impl Observer for CliObserver<'_, '_> {
    fn progress(&mut self, progress: &render::Progress) {
        self.display.update(progress);
    }
    fn snapshot_every(&self) -> Option<Duration> {
        self.job.snapshot_every
    }
    fn snapshot(&mut self, state: &FilmState) -> Result<(), RenderError> {
        self.finish_snapshot()
            .map_err(|e| RenderError::Settings(format!("{e:#}")))?;
        let (job, state) = (self.job, state.clone());
        self.pending = Some(self.scope.spawn(move || job.save(&state)));
        Ok(())
    }
    fn should_stop(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

fn run_job(job: &Job, state: FilmState) -> Result<Outcome> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The first signal asks for a clean stop; a second one, while that is under way,
        // exits at once (registered first, so it sees the flag before the first sets it).
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&stop))
            .context("installing the signal handler")?;
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    let context = Context::new(job.device.as_deref())?;
    let gpu_scene = GpuScene::upload(&context, &job.prepared.arrays)?;
    let (state, stats) = std::thread::scope(|scope| -> Result<_> {
        let mut observer = CliObserver {
            job,
            display: ProgressDisplay::new(job.quiet, job.settings.spp),
            stop,
            scope,
            pending: None,
        };
        let result = render::render_state(
            &context,
            &gpu_scene,
            &job.camera,
            &job.settings,
            state,
            &mut observer,
        );
        // The last snapshot must land before the final outputs, never after them.
        let snapshot = observer.finish_snapshot();
        observer.display.finish();
        let rendered = result?;
        snapshot?;
        Ok(rendered)
    })?;
    job.save(&state)?;
    let mut names: Vec<String> = job
        .outputs
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    if let Some(c) = &job.checkpoint {
        names.push(format!("checkpoint {}", c.display()));
    }
    let stopped = match stats.stop {
        StopReason::Samples => String::new(),
        StopReason::Time => " (time budget)".into(),
        StopReason::Noise => " (noise target)".into(),
        StopReason::Interrupted => " (interrupted)".into(),
    };
    println!("{}{stopped} -> {}", summary(&stats), names.join(", "));
    Ok(if stats.stop == StopReason::Interrupted {
        Outcome::Interrupted
    } else {
        Outcome::Done
    })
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
    let settings = RenderSettings {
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
        seed: args.seed,
        background: args.background,
        camera: args.camera.clone(),
        batch: None,
    };
    let prepared = PreparedScene::load(&args.scene)?;
    print_warnings(&args.scene, &prepared.scene.warnings);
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
        clamp: match ck("clamp").as_str() {
            "" => None,
            c => Some(c.parse().context("the checkpoint's clamp")?),
        },
        seed: header_value(&c, "seed")?,
        background: parse_rgb(&ck("background")).map_err(anyhow::Error::msg)?,
        camera: Some(ck("camera")).filter(|s| !s.is_empty()),
        batch: None,
    };
    let prepared = PreparedScene::load(&scene_path)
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
