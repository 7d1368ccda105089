//! The progressive accumulation loop: sample passes over every film band until the sample,
//! time or noise budget is met (whichever first) or the caller asks to stop, with snapshots
//! of the state along the way. The batch size adapts to the measured dispatch time, which
//! never changes the image: each pixel adds its samples one by one onto its stored sums, in
//! sample order, and noise checks happen at fixed sample counts.

use std::time::{Duration, Instant};

use crate::gpu::Context;
use crate::output::Image;

use super::camera::Camera;
use super::gpu_scene::GpuScene;
use super::session::Session;
use super::settings::{RenderSettings, SettingsError};
use super::{DeviceLost, RenderError};
use crate::film::{next_milestone, FilmState};
use crate::gpu::GpuError;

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
    /// Kernel dispatches (one sample over one film band, or over a part of one).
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
    camera: &Camera,
    settings: &RenderSettings,
    mut state: FilmState,
    observer: &mut dyn Observer,
) -> Result<(FilmState, RenderStats), RenderError> {
    if settings.spp == 0 {
        return Err(SettingsError::NoSamples.into());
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
    // Samples per pixel in the sums on the host: what survives if the device is lost.
    let mut on_host = state.samples_done;
    // A lost device ends the render with the film last read back (see `lost`).
    macro_rules! on_device {
        ($call:expr) => {
            match $call {
                Ok(v) => v,
                Err(e) => return Err(lost(e, state, on_host)),
            }
        };
    }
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
        // A fixed batch is submitted as asked; else every submission is kept within the bound.
        let bound = settings.batch.is_none().then_some(settings.max_submission);
        let times =
            on_device!(session.pass(settings.sample_start + state.samples_done, count, bound));
        first_sample.get_or_insert_with(|| start.elapsed());
        dispatches += times.dispatches;
        batches += times.submissions;
        samples += active_pixels.map_or(pixels, |a| a as u64) * u64::from(count);
        state.samples_done += count;

        let mut reached_noise = false;
        if let Some(target) = settings.noise {
            if state.samples_done == milestone {
                // With AOVs, everything comes back, so the host state is one whole film.
                if state.aovs.is_some() {
                    on_device!(session.download(&mut state));
                } else {
                    on_device!(session.download_sums(&mut state));
                }
                on_host = state.samples_done;
                noise = state.noise();
                reached_noise = noise.is_some_and(|n| n <= f64::from(target));
                if let Some(mask) = &state.active {
                    let before = mask.clone();
                    active_pixels = Some(state.update_active(f64::from(target)));
                    if state.active.as_ref() != Some(&before) {
                        on_device!(session.upload_mask(state.active.as_deref().unwrap_or(&[])));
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
            on_device!(session.download(&mut state));
            on_host = state.samples_done;
            observer.snapshot(&state)?;
            last_snapshot = Instant::now();
        }
        if settings.batch.is_none() {
            let time_left = settings.time.map(|t| t.saturating_sub(start.elapsed()));
            batch = next_batch(
                count,
                times.band_sample * count,
                settings.max_submission,
                time_left.map(|left| (left, session.band_count())),
            );
        }
    };
    on_device!(session.download(&mut state));
    on_host = state.samples_done;
    if settings.noise.is_some() || noise.is_some() {
        noise = state.noise();
    }
    let rays = on_device!(session.rays());
    let stats = RenderStats {
        width: state.width,
        height: state.height,
        spp: state.samples_done,
        wall: start.elapsed(),
        first_sample: first_sample.unwrap_or_default(),
        rays,
        samples,
        dispatches,
        batches,
        noise,
        stop,
    };
    Ok((state, stats))
}

/// Samples per pixel in the next batch, from the last one: `count` samples, which the slowest
/// band takes `slowest` to run whole (by its latest measurement). It aims at half of
/// `max_submission` and grows at most twofold per step, so a batch that turns out up to twice
/// as slow per sample as the last one measured still stays under the bound. With `time_left`
/// (and the number of bands, each taking at most the slowest band's time per sample), it
/// keeps within what is left of a time budget.
fn next_batch(
    count: u32,
    slowest: Duration,
    max_submission: Duration,
    time_left: Option<(Duration, usize)>,
) -> u32 {
    let per_sample = slowest.as_secs_f64() / f64::from(count.max(1));
    let target = max_submission.as_secs_f64() / 2.0;
    let mut fit = target / per_sample.max(1e-9);
    if let Some((left, bands)) = time_left {
        let passes_left = left.as_secs_f64() / (per_sample * bands as f64).max(1e-9);
        fit = fit.min(passes_left.max(1.0));
    }
    (fit.floor() as u32).clamp(1, count.saturating_mul(2))
}

/// The error that ends a render: a lost device carries the film as last read back (its
/// sample count set back to match), so the caller can save it and the render can resume.
fn lost(error: RenderError, mut state: FilmState, on_host: u32) -> RenderError {
    match error {
        RenderError::Gpu(error @ GpuError::DeviceLost { .. }) => {
            let samples_rendered = state.samples_done;
            state.samples_done = on_host;
            RenderError::DeviceLost(Box::new(DeviceLost {
                error,
                last_good: state,
                samples_rendered,
            }))
        }
        other => other,
    }
}

/// Renders `settings.spp` samples per pixel of a `width`×`height` image from scratch.
pub fn render(
    context: &Context,
    scene: &GpuScene,
    camera: &Camera,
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

#[cfg(test)]
mod tests {
    use super::next_batch;
    use std::time::Duration;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn batches_aim_at_half_the_submission_bound_and_at_most_double() {
        // 2 ms per sample under a 100 ms bound: 25 samples, reached by doubling.
        let mut count = 1;
        let mut counts = Vec::new();
        for _ in 0..8 {
            count = next_batch(count, MS * 2 * count, MS * 100, None);
            counts.push(count);
        }
        assert_eq!(counts, [2, 4, 8, 16, 25, 25, 25, 25]);
        // Whatever the device's speed, the next batch at the speed just measured takes at
        // most half the bound, so even at half that speed it stays under it.
        for per_sample_us in [1u64, 37, 900, 20_000, 49_000] {
            let per_sample = Duration::from_micros(per_sample_us);
            for count in [1u32, 3, 64, 1000] {
                let next = next_batch(count, per_sample * count, MS * 100, None);
                assert!(per_sample * next <= MS * 50, "{per_sample:?} x {next}");
                assert!(next <= count * 2);
            }
        }
        // A tighter bound gives smaller batches.
        assert_eq!(next_batch(16, MS * 32, MS * 10, None), 2);
    }

    #[test]
    fn a_sample_slower_than_the_bound_still_makes_progress() {
        assert_eq!(next_batch(4, MS * 1000, MS * 100, None), 1);
    }

    #[test]
    fn near_a_time_budget_the_batch_fits_what_is_left() {
        // 1 ms per sample per band, 2 bands, 10 ms left: 5 passes.
        assert_eq!(next_batch(40, MS * 40, MS * 1000, Some((MS * 10, 2))), 5);
        assert_eq!(
            next_batch(40, MS * 40, MS * 1000, Some((Duration::ZERO, 2))),
            1
        );
    }
}
