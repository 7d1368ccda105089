//! A render job as the CLI runs it: the outputs and checkpoints it writes (what they say is
//! the library's `record`), denoised when asked, and the render loop with snapshots, the
//! live viewer and signal handling.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};

use super::progress::ProgressDisplay;
use super::{summary, Outcome};
use bounce::denoise::{self, DenoiseError, Denoiser};
use bounce::film::checkpoint;
use bounce::film::FilmState;
use bounce::gpu::Context;
use bounce::output::{self, Format};
use bounce::record::RenderRecord;
use bounce::render::{self, Observer, PreparedScene, RenderError, RenderSettings, StopReason};
use bounce::viewer::Viewer;

/// How long the end of a render waits for the viewer to take the final image.
const VIEWER_FINAL_WAIT: Duration = Duration::from_secs(10);

/// Where to stream the film while rendering, and how often.
pub struct ViewerSettings {
    /// HOST:PORT of a listening tev.
    pub address: String,
    pub every: Duration,
}

/// Everything a render job needs besides the device: the record of what to render and where
/// the results go, the scene, and how the command runs it.
pub struct Job {
    pub record: RenderRecord,
    pub prepared: PreparedScene,
    pub checkpoint: Option<PathBuf>,
    pub snapshot_every: Option<Duration>,
    pub device: Option<String>,
    pub quiet: bool,
    /// Loaded when the record asks for denoising.
    pub denoiser: Option<Denoiser>,
    pub viewer: Option<ViewerSettings>,
}

impl Job {
    fn settings(&self) -> &RenderSettings {
        &self.record.settings
    }

    /// Writes every output of `state`: the film's layers, and with a denoiser the denoised
    /// beauty as one more EXR layer and as what the PNGs show. Returns why denoising failed,
    /// if it did: the raw outputs are written regardless, so a render is never lost to it.
    fn write_outputs(&self, state: &FilmState) -> Result<Option<DenoiseError>> {
        let metadata = self.record.exr_metadata(state);
        let (width, height) = (state.width, state.height);
        let mut layers = state.layers(&self.settings().aovs);
        let mut failed = None;
        let png_image = match self
            .denoiser
            .as_ref()
            .map(|d| d.denoised_layer(width, height, &layers))
        {
            Some(Ok(denoised)) => {
                let image = denoise::layer_image(width, height, &denoised);
                layers.push(denoised);
                image
            }
            Some(Err(e)) => {
                failed = Some(e);
                state.image()
            }
            None => state.image(),
        };
        for out in &self.record.outputs {
            match output::format_for(out)? {
                Format::Exr => {
                    output::write_film_exr(out, width, height, layers.clone(), &metadata)?
                }
                Format::Png => output::write_png(out, &png_image, &self.record.png)?,
            }
        }
        Ok(failed)
    }

    /// The name the viewer shows the image under: the first output's file name.
    fn viewer_image_name(&self) -> String {
        self.record
            .outputs
            .first()
            .and_then(|p| p.file_name())
            .map_or_else(|| "bounce".into(), |n| n.to_string_lossy().into_owned())
    }

    /// Where the film goes when the device is lost: the checkpoint asked for, else beside
    /// the first output (`out.png` -> `out.ckpt`).
    fn checkpoint_after_loss(&self) -> PathBuf {
        let beside = |out: &PathBuf| out.with_extension("ckpt");
        self.checkpoint.clone().unwrap_or_else(|| {
            self.record
                .outputs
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
            self.settings().sample_start + lost.samples_rendered,
            self.settings()
                .sample_start
                .saturating_add(self.settings().spp)
        );
        let message = match checkpoint::write_checkpoint(&path, &self.record.checkpoint(state)) {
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
        let denoise_failed = self.write_outputs(state)?;
        if let Some(path) = &self.checkpoint {
            checkpoint::write_checkpoint(path, &self.record.checkpoint(state))?;
        }
        match denoise_failed {
            None => Ok(()),
            Some(e) => Err(anyhow::Error::new(e)
                .context("the outputs are written with the raw image only: --denoise failed")),
        }
    }
}

/// Stops the render loop on SIGINT or SIGTERM, takes snapshots and feeds the viewer. A
/// snapshot is written on a background thread from a copy of the state, so encoding and
/// writing the files overlaps the next batches instead of stalling the device. The film is
/// read back at the shorter of the two intervals; files are written at their own.
struct CliObserver<'scope, 'env> {
    job: &'env Job,
    display: ProgressDisplay,
    stop: Arc<AtomicBool>,
    scope: &'scope std::thread::Scope<'scope, 'env>,
    pending: Option<std::thread::ScopedJoinHandle<'scope, Result<()>>>,
    /// A snapshot has failed and said so: later failures are not repeated.
    snapshot_warned: bool,
    viewer: Option<Viewer>,
    last_files: Instant,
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

    /// Prints why the viewer's stream ended, once, when it has.
    fn report_viewer(&self) {
        if let Some(warning) = self.viewer.as_ref().and_then(Viewer::take_warning) {
            self.display.warn(&warning);
        }
    }
}

impl Observer for CliObserver<'_, '_> {
    fn progress(&mut self, progress: &render::Progress) {
        self.display.update(progress);
        self.report_viewer();
    }
    fn snapshot_every(&self) -> Option<Duration> {
        // A stream that has ended needs no more readbacks.
        let live = self.viewer.as_ref().is_some_and(|v| !v.is_gone());
        let view = self.job.viewer.as_ref().filter(|_| live).map(|v| v.every);
        match (self.job.snapshot_every, view) {
            (Some(files), Some(view)) => Some(files.min(view)),
            (files, view) => files.or(view),
        }
    }
    fn snapshot(&mut self, state: &FilmState) -> Result<(), RenderError> {
        if let Some(viewer) = self.viewer.as_ref().filter(|v| !v.is_gone()) {
            viewer.show(&state.image());
        }
        let files_due = self
            .job
            .snapshot_every
            .is_some_and(|every| self.last_files.elapsed() >= every);
        // A snapshot still being written (denoising a large image takes seconds on a CPU)
        // is not waited for: this one is skipped, and the next falls due an interval later.
        let writing = self.pending.as_ref().is_some_and(|p| !p.is_finished());
        if files_due && !writing {
            self.finish_snapshot();
            let (job, state) = (self.job, state.clone());
            self.pending = Some(self.scope.spawn(move || job.save(&state)));
            self.last_files = Instant::now();
        }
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
    let record = &job.record;
    render::check_device_memory(
        &context,
        &job.prepared.arrays,
        &record.settings,
        record.size,
    )?;
    let gpu_scene = job.prepared.upload(&context)?;
    super::print_warnings(&record.scene_path, &gpu_scene.warnings);
    let (state, stats, viewer) = std::thread::scope(|scope| -> Result<_> {
        let mut observer = CliObserver {
            job,
            display: ProgressDisplay::new(job.quiet, record.settings.spp),
            stop,
            scope,
            pending: None,
            snapshot_warned: false,
            viewer: job
                .viewer
                .as_ref()
                .map(|v| Viewer::connect(&v.address, &job.viewer_image_name(), record.size)),
            last_files: Instant::now(),
        };
        let result = render::render_state(
            &context,
            &gpu_scene,
            &record.camera,
            &record.settings,
            state,
            &mut observer,
        );
        // The last snapshot must land before the final outputs, never after them.
        observer.finish_snapshot();
        observer.display.finish();
        observer.report_viewer();
        match result {
            Err(RenderError::DeviceLost(lost)) => Err(job.save_after_device_loss(*lost)),
            result => {
                let (state, stats) = result?;
                Ok((state, stats, observer.viewer.take()))
            }
        }
    })?;
    if let Some(viewer) = &viewer {
        viewer.show(&state.image());
    }
    // The viewer gets the final image even when writing the outputs fails.
    let saved = job.save(&state);
    if let Some(warning) = viewer.and_then(|v| v.finish(VIEWER_FINAL_WAIT)) {
        eprintln!("warning: {warning}");
    }
    saved?;
    let mut names: Vec<String> = record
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
