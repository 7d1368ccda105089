//! A render job as the CLI runs it: what to render and where the results go, the outputs
//! and checkpoints it writes, and the render loop with snapshots and signal handling.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context as _, Result};

use super::progress::ProgressDisplay;
use super::{summary, Outcome};
use crate::gpu::Context;
use crate::output::{self, Format, Metadata, PngSettings};
use crate::render::checkpoint::{self, Checkpoint};
use crate::render::{
    self, join_identity, AovSums, Camera, FilmState, GpuScene, Observer, PreparedScene,
    RenderError, RenderSettings, StopReason,
};

/// Everything a render job needs besides the device: what to render, how, and where to.
pub struct Job {
    pub scene_path: PathBuf,
    pub prepared: PreparedScene,
    pub settings: RenderSettings,
    pub camera: Camera,
    pub size: (u32, u32),
    pub outputs: Vec<PathBuf>,
    pub png: PngSettings,
    pub checkpoint: Option<PathBuf>,
    pub snapshot_every: Option<Duration>,
    pub device: Option<String>,
    pub quiet: bool,
    /// Hex fingerprint of the scene data the kernels read.
    pub scene_fingerprint: String,
}

pub fn scene_fingerprint(prepared: &PreparedScene) -> String {
    let a = &prepared.arrays;
    let mut parts = vec![
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.verts)),
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.shading)),
        checkpoint::fingerprint_bytes(bytemuck::cast_slice(&a.materials)),
        a.environment.as_ref().map_or(0, |(_, env)| {
            checkpoint::fingerprint_bytes(bytemuck::cast_slice(&env.texels))
                ^ (u64::from(env.width) << 32 | u64::from(env.height))
        }),
    ];
    // Textures and vertex attributes count only where a scene has them, so the fingerprint
    // of a scene without them is what it always was.
    let optional: [&[u8]; 4] = [
        bytemuck::cast_slice(&a.texture_refs),
        bytemuck::cast_slice(&a.texcoords),
        bytemuck::cast_slice(&a.colors),
        bytemuck::cast_slice(&a.tangents),
    ];
    parts.extend(
        optional
            .iter()
            .filter(|bytes| !bytes.is_empty())
            .map(|bytes| checkpoint::fingerprint_bytes(bytes)),
    );
    for t in &a.textures {
        let sampler = (t.sampler.wrap_s as u64) << 4
            | (t.sampler.wrap_t as u64) << 2
            | t.sampler.filter as u64;
        parts.push(u64::from(t.image) << 8 | sampler);
    }
    for image in &a.images {
        parts.push(u64::from(image.width) << 32 | u64::from(image.height));
        parts.push(checkpoint::fingerprint_bytes(bytemuck::cast_slice(
            &image.texels,
        )));
    }
    let bytes: Vec<u8> = parts.iter().flat_map(|p| p.to_le_bytes()).collect();
    format!("{:016x}", checkpoint::fingerprint_bytes(&bytes))
}

impl Job {
    pub fn identity(&self) -> String {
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
                Format::Exr => output::write_film_exr(
                    out,
                    state.width,
                    state.height,
                    state.layers(&self.settings.aovs),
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
                "energy_compensation".into(),
                s.energy_compensation.to_string(),
            ),
            (
                "clamp".into(),
                s.clamp.map(|c| c.to_string()).unwrap_or_default(),
            ),
            ("background".into(), {
                let [r, g, b] = s.background;
                format!("{r},{g},{b}")
            }),
            ("camera".into(), s.camera.clone().unwrap_or_default()),
            ("camera_overrides".into(), s.camera_overrides.to_header()),
            (
                "env".into(),
                s.environment
                    .as_ref()
                    .map(|e| e.path.display().to_string())
                    .unwrap_or_default(),
            ),
            (
                "env_rotate".into(),
                s.environment
                    .as_ref()
                    .map_or(0.0, |e| e.rotation_degrees)
                    .to_string(),
            ),
            (
                "env_intensity".into(),
                s.environment
                    .as_ref()
                    .map_or(1.0, |e| e.intensity)
                    .to_string(),
            ),
            (
                "env_visible".into(),
                s.environment.as_ref().is_none_or(|e| e.visible).to_string(),
            ),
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

    /// Where the film goes when the device is lost: the checkpoint asked for, else beside
    /// the first output (`out.png` -> `out.ckpt`).
    fn checkpoint_after_loss(&self) -> PathBuf {
        let beside = |out: &PathBuf| out.with_extension("ckpt");
        self.checkpoint.clone().unwrap_or_else(|| {
            self.outputs
                .first()
                .map_or_else(|| PathBuf::from("bounce.ckpt"), beside)
        })
    }

    /// Saves the film last read back as a checkpoint and returns the error that says what
    /// happened and how to go on (exit code `EXIT_DEVICE_LOST`).
    fn save_after_device_loss(&self, lost: render::DeviceLost) -> anyhow::Error {
        let path = self.checkpoint_after_loss();
        let state = &lost.last_good;
        let what = format!(
            "{} after {} of {} samples per pixel",
            lost.error,
            self.settings.sample_start + lost.samples_rendered,
            self.settings.sample_start.saturating_add(self.settings.spp)
        );
        let message = match checkpoint::write_checkpoint(&path, &self.checkpoint_of(state)) {
            Ok(()) => format!(
                "{what}; the film as last read back ({} per pixel) is saved in {}: \
                 continue with `bounce resume {}`",
                match state.samples_done {
                    1 => "1 sample".to_string(),
                    n => format!("{n} samples"),
                },
                path.display(),
                path.display()
            ),
            Err(e) => format!(
                "{what}; saving the film as last read back failed too: {}",
                super::error_message(&anyhow::Error::new(e))
            ),
        };
        anyhow::Error::new(super::DeviceLostError(message))
    }

    pub fn save(&self, state: &FilmState) -> Result<()> {
        self.write_outputs(state)?;
        if let Some(path) = &self.checkpoint {
            checkpoint::write_checkpoint(path, &self.checkpoint_of(state))?;
        }
        Ok(())
    }
}

/// The film state stored in a checkpoint.
pub fn state_from_checkpoint(c: &Checkpoint, aovs: bool, adaptive: bool) -> Result<FilmState> {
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

pub fn header_value<T: std::str::FromStr>(c: &Checkpoint, key: &str) -> Result<T> {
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
    /// A snapshot has failed and said so: later failures are not repeated.
    snapshot_warned: bool,
}

impl CliObserver<'_, '_> {
    /// Waits for the snapshot being written, if any. A failed snapshot (a full disk, a
    /// file-size limit, a directory removed) does not stop the render: the film is still on
    /// the device and the final write may yet succeed, so it prints one warning, the first
    /// time, and the render goes on.
    fn finish_snapshot(&mut self) {
        let Some(handle) = self.pending.take() else {
            return;
        };
        let result = handle
            .join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the snapshot writer panicked")));
        if let Err(e) = result {
            if !self.snapshot_warned {
                self.snapshot_warned = true;
                self.display.warn(&format!(
                    "a snapshot failed, rendering goes on: {}",
                    super::error_message(&e)
                ));
            }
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
        self.finish_snapshot();
        let (job, state) = (self.job, state.clone());
        self.pending = Some(self.scope.spawn(move || job.save(&state)));
        Ok(())
    }
    fn should_stop(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

pub fn run_job(job: &Job, state: FilmState) -> Result<Outcome> {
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
    if let Some(warning) = context.info().slow_driver_warning() {
        if !job.quiet {
            eprintln!("warning: {warning}");
        }
    }
    render::check_device_memory(&context, &job.prepared.arrays, &job.settings, job.size)?;
    let gpu_scene = GpuScene::upload(&context, &job.prepared.arrays)?;
    super::render_cmd::print_warnings(&job.scene_path, &gpu_scene.warnings);
    let (state, stats) = std::thread::scope(|scope| -> Result<_> {
        let mut observer = CliObserver {
            job,
            display: ProgressDisplay::new(job.quiet, job.settings.spp),
            stop,
            scope,
            pending: None,
            snapshot_warned: false,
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
        observer.finish_snapshot();
        observer.display.finish();
        match result {
            Err(RenderError::DeviceLost(lost)) => Err(job.save_after_device_loss(*lost)),
            result => Ok(result?),
        }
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
