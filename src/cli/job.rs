//! A render job as the CLI runs it: the outputs and checkpoints it writes (what they say is
//! the library's `record`), and the render loop with snapshots and signal handling.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context as _, Result};

use super::progress::ProgressDisplay;
use super::{summary, Outcome};
use bounce::film::checkpoint;
use bounce::film::FilmState;
use bounce::gpu::Context;
use bounce::output::{self, Format};
use bounce::record::RenderRecord;
use bounce::render::{self, Observer, PreparedScene, RenderError, RenderSettings, StopReason};

/// Everything a render job needs besides the device: the record of what to render and where
/// the results go, the scene, and how the command runs it.
pub struct Job {
    pub record: RenderRecord,
    pub prepared: PreparedScene,
    pub checkpoint: Option<PathBuf>,
    pub snapshot_every: Option<Duration>,
    pub device: Option<String>,
    pub quiet: bool,
}

impl Job {
    fn settings(&self) -> &RenderSettings {
        &self.record.settings
    }

    fn write_outputs(&self, state: &FilmState) -> Result<()> {
        let metadata = self.record.exr_metadata(state);
        for out in &self.record.outputs {
            match output::format_for(out)? {
                Format::Exr => output::write_film_exr(
                    out,
                    state.width,
                    state.height,
                    state.layers(&self.settings().aovs),
                    &metadata,
                )?,
                Format::Png => output::write_png(out, &state.image(), &self.record.png)?,
            }
        }
        Ok(())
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
        self.write_outputs(state)?;
        if let Some(path) = &self.checkpoint {
            checkpoint::write_checkpoint(path, &self.record.checkpoint(state))?;
        }
        Ok(())
    }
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
    let record = &job.record;
    render::check_device_memory(
        &context,
        &job.prepared.arrays,
        &record.settings,
        record.size,
    )?;
    let gpu_scene = job.prepared.upload(&context)?;
    super::print_warnings(&record.scene_path, &gpu_scene.warnings);
    let (state, stats) = std::thread::scope(|scope| -> Result<_> {
        let mut observer = CliObserver {
            job,
            display: ProgressDisplay::new(job.quiet, record.settings.spp),
            stop,
            scope,
            pending: None,
            snapshot_warned: false,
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
        match result {
            Err(RenderError::DeviceLost(lost)) => Err(job.save_after_device_loss(*lost)),
            result => Ok(result?),
        }
    })?;
    job.save(&state)?;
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
