//! The progressive accumulation loop: sample passes over every film band until the sample,
//! time or noise budget is met (whichever first) or the caller asks to stop, with snapshots
//! of the state along the way. The batch size adapts to the measured dispatch time, which
//! never changes the image: each pixel adds its samples one by one onto its stored sums, in
//! sample order, and noise checks happen at fixed sample counts.

use std::time::{Duration, Instant};

use crate::gpu::Context;
use crate::output::Image;

use super::camera::PinholeCamera;
use super::gpu_scene::GpuScene;
use super::session::Session;
use super::settings::RenderSettings;
use super::state::{next_milestone, FilmState};
use super::RenderError;

/// A dispatch should take about this long: short for a GPU watchdog, long enough that
/// submission overhead stays small.
const TARGET_DISPATCH: Duration = Duration::from_millis(40);

/// What a render measured.
#[derive(Clone, Debug)]
pub struct RenderStats {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel in the image (passes; inactive pixels may have fewer).
    pub spp: u32,
    /// Pipeline creation to the final readback (this run only, when resumed).
    pub wall: Duration,
    /// Pipeline creation (shader compile) to the end of the first dispatch.
    pub first_sample: Duration,
    /// Camera and bounce rays traced in this run.
    pub rays: u64,
    /// Pixel samples taken in this run.
    pub samples: u64,
    /// Kernel dispatches (one sample pass over one film band each).
    pub dispatches: u32,
    /// Submissions: each batch of dispatches the loop waited for.
    pub batches: u32,
    /// The noise estimate at the end (see `FilmState::noise`), when it was computed.
    pub noise: Option<f64>,
    pub stop: StopReason,
}

impl RenderStats {
    pub fn samples_per_second(&self) -> f64 {
        self.samples as f64 / self.wall.as_secs_f64().max(1e-9)
    }

    pub fn rays_per_second(&self) -> f64 {
        self.rays as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    Samples,
    Time,
    Noise,
    Interrupted,
}

/// Where the render stands, for progress displays.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub done: u32,
    pub target: u32,
    pub elapsed: Duration,
    pub samples_per_second: f64,
    pub noise: Option<f64>,
    pub active_pixels: Option<usize>,
}

/// What the loop reports to and asks of its driver. The defaults do nothing.
pub trait Observer {
    fn progress(&mut self, _progress: &Progress) {}
    /// Snapshot interval; `None` takes none.
    fn snapshot_every(&self) -> Option<Duration> {
        None
    }
    /// Called with the state read back every `snapshot_every`.
    fn snapshot(&mut self, _state: &FilmState) -> Result<(), RenderError> {
        Ok(())
    }
    /// Polled after every pass; true ends the render after that pass.
    fn should_stop(&self) -> bool {
        false
    }
}

/// An observer that does nothing.
pub struct Quiet;

impl Observer for Quiet {}

/// Continues `state` (fresh or from a checkpoint) on the device until a budget in `settings`
/// is met; returns the final state, read back.
pub fn render_state(
    context: &Context,
    scene: &GpuScene,
    camera: &PinholeCamera,
    settings: &RenderSettings,
    mut state: FilmState,
    observer: &mut dyn Observer,
) -> Result<(FilmState, RenderStats), RenderError> {
    if settings.spp == 0 {
        return Err(RenderError::Settings("--spp must be at least 1".into()));
    }
    let start = Instant::now();
    let session = Session::new(context, scene, camera, settings, &state)?;
    let pixels = u64::from(state.width) * u64::from(state.height);
    let mut batch = settings.batch.unwrap_or(1).max(1);
    let mut first_sample = None;
    let mut dispatches = 0u32;
    let mut batches = 0u32;
    let mut samples = 0u64;
    let mut noise = None;
    let mut active_pixels = state
        .active
        .as_ref()
        .map(|a| a.iter().filter(|x| **x != 0).count());
    let mut last_snapshot = Instant::now();
    let stop = loop {
        if state.samples_done >= settings.spp {
            break StopReason::Samples;
        }
        if active_pixels == Some(0) {
            break StopReason::Noise;
        }
        let mut count = batch.min(settings.spp - state.samples_done);
        let milestone = next_milestone(state.samples_done);
        if settings.noise.is_some() {
            // Noise checks happen at fixed counts, so no batch runs past one.
            count = count.min(milestone - state.samples_done);
        }
        let slowest = session.pass(settings.sample_start + state.samples_done, count)?;
        first_sample.get_or_insert_with(|| start.elapsed());
        dispatches += session.band_count() as u32 * count;
        batches += session.band_count() as u32;
        samples += active_pixels.map_or(pixels, |a| a as u64) * u64::from(count);
        state.samples_done += count;

        let mut reached_noise = false;
        if let Some(target) = settings.noise {
            if state.samples_done == milestone {
                session.download_sums(&mut state)?;
                noise = state.noise();
                reached_noise = noise.is_some_and(|n| n <= f64::from(target));
                if let Some(mask) = &state.active {
                    let before = mask.clone();
                    active_pixels = Some(state.update_active(f64::from(target)));
                    if state.active.as_ref() != Some(&before) {
                        session.upload_mask(state.active.as_deref().unwrap_or(&[]))?;
                    }
                }
            }
        }
        observer.progress(&Progress {
            done: state.samples_done,
            target: settings.spp,
            elapsed: start.elapsed(),
            samples_per_second: samples as f64 / start.elapsed().as_secs_f64().max(1e-9),
            noise,
            active_pixels,
        });
        if reached_noise {
            break StopReason::Noise;
        }
        if settings.time.is_some_and(|t| start.elapsed() >= t) {
            break StopReason::Time;
        }
        if observer.should_stop() {
            break StopReason::Interrupted;
        }
        if observer
            .snapshot_every()
            .is_some_and(|every| last_snapshot.elapsed() >= every)
            && state.samples_done < settings.spp
        {
            session.download(&mut state)?;
            observer.snapshot(&state)?;
            last_snapshot = Instant::now();
        }
        if settings.batch.is_none() {
            // Aim the next batch at the target time, growing at most twofold per step so
            // one fast measurement cannot overshoot a real GPU's watchdog; near a time
            // budget, keep the batch within what is left.
            let per_sample = slowest.as_secs_f64() / f64::from(count);
            let mut fit = TARGET_DISPATCH.as_secs_f64() / per_sample.max(1e-9);
            if let Some(t) = settings.time {
                let left = t.saturating_sub(start.elapsed()).as_secs_f64();
                let passes_left = left / (per_sample * session.band_count() as f64).max(1e-9);
                fit = fit.min(passes_left.max(1.0));
            }
            batch = (fit.floor() as u32).clamp(1, count.saturating_mul(2));
        }
    };
    session.download(&mut state)?;
    if settings.noise.is_some() || noise.is_some() {
        noise = state.noise();
    }
    let stats = RenderStats {
        width: state.width,
        height: state.height,
        spp: state.samples_done,
        wall: start.elapsed(),
        first_sample: first_sample.unwrap_or_default(),
        rays: session.rays()?,
        samples,
        dispatches,
        batches,
        noise,
        stop,
    };
    Ok((state, stats))
}

/// Renders `settings.spp` samples per pixel of a `width`×`height` image from scratch.
pub fn render(
    context: &Context,
    scene: &GpuScene,
    camera: &PinholeCamera,
    settings: &RenderSettings,
    (width, height): (u32, u32),
    observer: &mut dyn Observer,
) -> Result<(Image, RenderStats), RenderError> {
    let state = FilmState::new(
        width,
        height,
        !settings.aovs.is_empty(),
        settings.noise.is_some(),
    );
    let (state, stats) = render_state(context, scene, camera, settings, state, observer)?;
    Ok((state.image(), stats))
}
