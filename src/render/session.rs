//! The device side of one render: the trace pipeline, the film buffers (radiance, moments,
//! AOVs, adaptive mask), one bind group for the scene and one per film band. It runs sample passes and moves the
//! accumulation state between host and device.

use std::cell::Cell;
use std::time::Duration;

use crate::gpu::GpuError;
use crate::gpu::{BindGroup, Buffer, BufferBinding, Context, Pipeline};
use crate::gpu_types::{
    Dispatch, Environment, FrameParams, FLAG_ADAPTIVE, FLAG_AOVS, FLAG_ENV_HIDDEN,
    FLAG_NO_ENERGY_COMPENSATION, FLAG_NO_TEXTURE_LOD, FLAG_SOBOL,
};
use crate::kernel_features::{self as f, FeatureSet};
use crate::kernel_variants;
use crate::kernels;

use super::bands::{plan_bands, Band, PIXEL_BYTES};
use super::camera::Camera;
use super::gpu_scene::GpuScene;
use super::settings::{RenderSettings, SamplerKind, SettingsError};
use super::RenderError;
use crate::film::{AovSums, FilmState};

pub struct Session<'a> {
    context: &'a Context,
    pipeline: Pipeline,
    kernel: &'static kernels::Kernel,
    width: u32,
    bands: Vec<Band>,
    /// Binding group 0: what every band reads.
    scene_group: BindGroup,
    /// Binding group 1, one per band.
    band_groups: Vec<BindGroup>,
    film: Buffer,
    moments: Buffer,
    aovs: Option<(Buffer, Buffer)>,
    active: Option<Buffer>,
    counter: Buffer,
    /// Whether the device runs long loops to their end, so that an invocation may take any
    /// number of paths (see `loop_probe`).
    long_loops: bool,
    /// Per band: what its submissions measured, and its queue's next counter.
    clocks: Vec<BandClock>,
    // Per band: the kernel's pixel queue (see shaders/trace.wgsl `main`).
    _work_queues: Vec<Buffer>,
    // Bound but never used (binding must be valid) when AOVs or the mask are off.
    _placeholder: Buffer,
    _frame: Buffer,
}

/// The items of a band's first part: small enough for any device to finish one sample of
/// them well within a watchdog's time (64 workgroups), large enough to time.
const FIRST_PART_ITEMS: u32 = 1 << 12;

/// The items of a band's next part: `FIRST_PART_ITEMS` before anything is measured, else as
/// many as fit `target` seconds at `seconds_per_item`, but at least one and at most twice the
/// `last` part.
fn next_part(seconds_per_item: Option<f64>, last: u32, target: f64) -> u32 {
    match seconds_per_item {
        None => FIRST_PART_ITEMS,
        Some(rate) => {
            let fit = (target / rate.max(1e-12)).floor().min(f64::from(u32::MAX));
            (fit as u32).clamp(1, last.max(1).saturating_mul(2))
        }
    }
}

/// What one `Session::pass` did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// The time one sample of the slowest band takes whole, by the latest measurement.
    pub band_sample: Duration,
    pub submissions: u32,
    pub dispatches: u32,
}

/// Per band: its speed as last measured, and which of its queue's two counters its next
/// dispatch counts in (shaders/trace.wgsl `next_item`).
#[derive(Default)]
struct BandClock {
    seconds_per_item: Cell<Option<f64>>,
    /// The items of the band's last part (or the whole band), which bounds the next part's
    /// growth; carried from one sample to the next.
    last_part: Cell<u32>,
    dispatches: Cell<u32>,
}

impl BandClock {
    fn measured(&self, took: Duration, items: u64) {
        self.seconds_per_item
            .set(Some(took.as_secs_f64() / items.max(1) as f64));
    }

    /// Runs one sample of a band of `items` in parts sized by `next_part` for `target`
    /// seconds, each through `submit` (which returns its time); returns the number of parts.
    fn in_parts<E>(
        &self,
        items: u32,
        target: f64,
        mut submit: impl FnMut(std::ops::Range<u32>) -> Result<Duration, E>,
    ) -> Result<u32, E> {
        let (mut start, mut parts) = (0, 0);
        while start < items {
            let part = next_part(self.seconds_per_item.get(), self.last_part.get(), target);
            let end = start.saturating_add(part).min(items);
            let took = submit(start..end)?;
            // A sample's last part may be a small remainder, whose time is mostly the
            // submission's fixed cost: it would make the device look slower than it is.
            if self.seconds_per_item.get().is_none() || 2 * (end - start) >= part {
                self.measured(took, u64::from(end - start));
            }
            // The size planned, not the remainder a sample's last part may be: the next
            // sample starts where this one's parts had grown to.
            self.last_part.set(part);
            parts += 1;
            start = end;
        }
        Ok(parts)
    }

    fn next_slot(&self) -> u32 {
        let n = self.dispatches.get();
        self.dispatches.set(n.wrapping_add(1));
        n & 1
    }
}

/// The kernel's view of the environment map: the uploaded one, which must be the one the
/// settings ask for, turned by the settings' rotation.
fn environment_params(
    scene: &GpuScene,
    settings: &RenderSettings,
) -> Result<Environment, RenderError> {
    let uploaded = scene.environment.as_ref();
    let wanted = settings.environment.as_ref();
    let same = |a: &super::EnvironmentSettings, b: &super::EnvironmentSettings| {
        a.path == b.path && a.intensity == b.intensity
    };
    match (uploaded, wanted) {
        (None, None) => Ok(Environment::default()),
        (Some(u), Some(w)) if same(&u.settings, w) => {
            let radians = w.rotation_degrees.to_radians();
            Ok(Environment {
                width: u.width,
                height: u.height,
                rotation_cos: radians.cos(),
                rotation_sin: radians.sin(),
                pmf: u.pmf,
                ..Environment::default()
            })
        }
        _ => Err(SettingsError::EnvironmentNotLoaded {
            wanted: wanted.map(|w| w.path.clone()),
            prepared: uploaded.map(|u| u.settings.path.clone()),
        }
        .into()),
    }
}

/// The trace kernel features a render needs: the scene's and those of its settings, or every
/// feature where the settings ask for the full kernel. On a CPU device every branch costs,
/// taken or not, so code the render cannot reach is compiled out.
pub fn kernel_features(
    scene: &GpuScene,
    settings: &RenderSettings,
    state: &FilmState,
) -> FeatureSet {
    if settings.full_kernel {
        return FeatureSet::all();
    }
    scene
        .features()
        .with(f::AOVS, state.aovs.is_some())
        .with(f::ADAPTIVE, state.active.is_some())
        .with(f::SOBOL, settings.sampler == SamplerKind::Sobol)
        .with(f::INDEPENDENT, settings.sampler == SamplerKind::Independent)
}

/// The frame parameters of a render of `state`'s image with `settings`, seen by `camera`.
pub(crate) fn frame_params(
    scene: &GpuScene,
    camera: &Camera,
    settings: &RenderSettings,
    state: &FilmState,
) -> Result<FrameParams, RenderError> {
    let (width, height) = (state.width, state.height);
    let [origin, right, up, forward] = camera.gpu_vectors(width as f32 / height as f32);
    let [b0, b1, b2] = settings.background;
    let env = environment_params(scene, settings)?;
    let mut flags = 0;
    if state.aovs.is_some() {
        flags |= FLAG_AOVS;
    }
    if state.active.is_some() {
        flags |= FLAG_ADAPTIVE;
    }
    if settings.sampler == SamplerKind::Sobol {
        flags |= FLAG_SOBOL;
    }
    if settings.environment.as_ref().is_some_and(|e| !e.visible) {
        flags |= FLAG_ENV_HIDDEN;
    }
    if !settings.energy_compensation {
        flags |= FLAG_NO_ENERGY_COMPENSATION;
    }
    if !settings.texture_lod {
        flags |= FLAG_NO_TEXTURE_LOD;
    }
    Ok(FrameParams {
        camera_origin: origin,
        camera_right: right,
        camera_up: up,
        camera_forward: forward,
        background: [b0, b1, b2, 0.0],
        width,
        height,
        max_bounces: settings.max_bounces,
        seed: settings.seed,
        flags,
        light_count: scene.light_count,
        sampling: settings.sampling.gpu_value(),
        clamp: settings.clamp.unwrap_or(0.0),
        env,
    })
}

/// What binding group 0 of the kernels that run paths (shaders/lib/path.wgsl) holds, less the
/// scene's tables: the scene, the frame parameters, the adaptive mask and the ray counter.
pub(crate) fn scene_group_bindings<'b>(
    scene: &'b GpuScene,
    frame: &'b Buffer,
    active_mask: &'b Buffer,
    ray_count: &'b Buffer,
) -> Vec<BufferBinding<'b>> {
    let mut bindings = scene.bindings().to_vec();
    bindings.extend(scene.surface_bindings());
    bindings.extend(scene.light_bindings());
    bindings.push(BufferBinding::whole("frame", frame));
    bindings.push(BufferBinding::whole("active_mask", active_mask));
    bindings.push(BufferBinding::whole("ray_count", ray_count));
    bindings
}

/// `buffer`'s rows of `band`, bound to `name`.
fn banded<'b>(
    name: &'static str,
    buffer: &'b Buffer,
    band: &Band,
    width: u32,
) -> BufferBinding<'b> {
    BufferBinding {
        name,
        buffer,
        offset: band.byte_offset(width),
        range: band.byte_len(width),
    }
}

impl<'a> Session<'a> {
    /// Sets up the device for `state`'s image, starting from its sums.
    pub fn new(
        context: &'a Context,
        scene: &GpuScene,
        camera: &Camera,
        settings: &RenderSettings,
        state: &FilmState,
    ) -> Result<Session<'a>, RenderError> {
        let (width, height) = (state.width, state.height);
        let features = kernel_features(scene, settings, state);
        let kernel = kernel_variants::trace_kernel(features).map_err(GpuError::Kernel)?;
        let pipeline = Pipeline::new(context, kernel)?;
        let frame = frame_params(scene, camera, settings, state)?;
        let frame_buffer = context.upload("frame parameters", bytemuck::bytes_of(&frame))?;
        // A fresh render starts from zeros: clear on the device instead of copying them over.
        let fresh = state.samples_done == 0;
        let upload = |name: &str, data: &[[f32; 4]]| {
            if fresh {
                context.zeroed(name, std::mem::size_of_val(data) as u64)
            } else {
                context.upload(name, bytemuck::cast_slice(data))
            }
        };
        let film = upload("film", &state.film)?;
        let moments = upload("film moments", &state.moments)?;
        let aovs = match &state.aovs {
            Some(sums) => Some((
                upload("albedo and depth AOVs", &sums.albedo_depth)?,
                upload("normal AOV", &sums.normal)?,
            )),
            None => None,
        };
        let active = match &state.active {
            Some(mask) => Some(context.upload("adaptive mask", bytemuck::cast_slice(mask))?),
            None => None,
        };
        let counter = context.zeroed("ray count", 8)?;
        let placeholder = context.zeroed("unused binding", 16)?;
        let bands = plan_bands(width, height, context.info());
        let work_queues = bands
            .iter()
            .map(|_| context.zeroed("work queue", 8))
            .collect::<Result<Vec<_>, _>>()?;
        // Group 0, bound once: the scene, the frame parameters, the adaptive mask and the
        // ray counter. Group 1, one per band: its slice of the film and its work queue.
        let scene_bindings = scene_group_bindings(
            scene,
            &frame_buffer,
            active.as_ref().unwrap_or(&placeholder),
            &counter,
        );
        let scene_group =
            pipeline.bind_group_with_tables(0, &scene_bindings, &scene.table_bindings())?;
        let band_groups = bands
            .iter()
            .zip(&work_queues)
            .map(|(band, work_queue)| {
                let banded = |name, buffer| banded(name, buffer, band, width);
                let mut bindings = vec![banded("film", &film), banded("moments", &moments)];
                match &aovs {
                    Some((albedo_depth, normal)) => {
                        bindings.push(banded("aov_albedo_depth", albedo_depth));
                        bindings.push(banded("aov_normal", normal));
                    }
                    None => {
                        bindings.push(BufferBinding::whole("aov_albedo_depth", &placeholder));
                        bindings.push(BufferBinding::whole("aov_normal", &placeholder));
                    }
                }
                bindings.push(BufferBinding::whole("work_queue", work_queue));
                pipeline.bind_group(1, &bindings)
            })
            .collect::<Result<_, _>>()?;
        let clocks = bands.iter().map(|_| BandClock::default()).collect();
        Ok(Session {
            context,
            pipeline,
            kernel,
            width,
            bands,
            scene_group,
            band_groups,
            film,
            moments,
            aovs,
            active,
            counter,
            long_loops: context.runs_long_loops(|| super::loop_probe::runs_long_loops(context))?,
            clocks,
            _work_queues: work_queues,
            _placeholder: placeholder,
            _frame: frame_buffer,
        })
    }

    pub fn band_count(&self) -> usize {
        self.bands.len()
    }

    /// Adds samples [sample_start, sample_start + count) to every (active) pixel.
    ///
    /// Per band, where one sample of the whole band is known to fit half of `bound`: one
    /// submission of `count` one-sample dispatches. Else (and always for a band's first
    /// sample, whose time nothing has measured yet) one sample at a time, each cut into
    /// parts that are submitted one by one: the first part small, each later one sized from
    /// the time the one before took to fit half of `bound`, and at most twice as large, so that
    /// a part up to twice as slow per pixel as the last still fits. With `bound` `None` (a
    /// fixed batch), every band is submitted whole.
    pub fn pass(
        &self,
        sample_start: u32,
        count: u32,
        bound: Option<Duration>,
    ) -> Result<PassTimes, RenderError> {
        let mut times = PassTimes::default();
        for ((band, band_group), clock) in
            self.bands.iter().zip(&self.band_groups).zip(&self.clocks)
        {
            let items = band.row_count * self.width;
            // The time a part may take, where the band's whole sample is not known to fit it.
            let part_target = bound.map(|b| b.as_secs_f64() / 2.0).filter(|&target| {
                clock
                    .seconds_per_item
                    .get()
                    .is_none_or(|rate| rate * f64::from(items) > target)
            });
            let sets = [&self.scene_group, band_group];
            match part_target {
                None => {
                    let took = self.submit(band, clock, &sets, sample_start, count, 0..items)?;
                    clock.measured(took, u64::from(items) * u64::from(count));
                    clock.last_part.set(items);
                    times.submissions += 1;
                    times.dispatches += count;
                }
                Some(target) => {
                    for sample_index in sample_start..sample_start + count {
                        let parts = clock.in_parts(items, target, |range| {
                            self.submit(band, clock, &sets, sample_index, 1, range)
                        })?;
                        times.submissions += parts;
                        times.dispatches += parts;
                    }
                }
            }
            let rate = clock.seconds_per_item.get().unwrap_or(0.0);
            times.band_sample = times
                .band_sample
                .max(Duration::from_secs_f64(rate * f64::from(items)));
        }
        Ok(times)
    }

    /// One submission of `count` dispatches over the band's items in `range`, for samples
    /// [sample_start, sample_start + count); returns its wall time.
    fn submit(
        &self,
        band: &Band,
        clock: &BandClock,
        sets: &[&BindGroup],
        sample_start: u32,
        count: u32,
        range: std::ops::Range<u32>,
    ) -> Result<Duration, RenderError> {
        let [group_size, _, _] = self.kernel.workgroup_size;
        let max_groups = self.context.info().max_workgroup_count[0];
        // The invocations take the range's items from a queue, so any number of them covers
        // it: one per item at most, as many as the device can start at once. Where each may
        // take only a few paths, enough of them to take every item.
        let items = range.end - range.start;
        let groups = items.div_ceil(group_size).min(max_groups);
        let paths_per_invocation = if self.long_loops {
            u32::MAX
        } else {
            items.div_ceil(groups * group_size)
        };
        let dispatches: Vec<Dispatch> = (sample_start..sample_start + count)
            .map(|sample_index| Dispatch {
                sample_index,
                row_start: band.row_start,
                paths_per_invocation,
                item_start: range.start,
                item_end: range.end,
                slot: clock.next_slot(),
            })
            .collect();
        let immediates: Vec<&[u8]> = dispatches.iter().map(bytemuck::bytes_of).collect();
        Ok(self
            .pipeline
            .dispatch_batch(self.context, sets, &immediates, [groups, 1, 1])?)
    }

    fn read(&self, buffer: &Buffer, pixels: usize) -> Result<Vec<[f32; 4]>, RenderError> {
        let bytes = self.context.download(buffer)?;
        Ok(bytemuck::pod_collect_to_vec(
            &bytes[..pixels * PIXEL_BYTES as usize],
        ))
    }

    /// Copies the radiance sums and second moments into `state`: all a noise estimate needs.
    /// Both are read before either is replaced, so a failed readback leaves `state` whole.
    pub fn download_sums(&self, state: &mut FilmState) -> Result<(), RenderError> {
        let film = self.read(&self.film, state.film.len())?;
        let moments = self.read(&self.moments, state.moments.len())?;
        state.film = film;
        state.moments = moments;
        Ok(())
    }

    /// Copies every device sum, AOVs included, into `state` (its sample count is the
    /// caller's to set). Everything is read before anything is replaced, as above.
    pub fn download(&self, state: &mut FilmState) -> Result<(), RenderError> {
        let aovs = match (&self.aovs, &state.aovs) {
            (Some((albedo_depth, normal)), Some(sums)) => Some((
                self.read(albedo_depth, sums.albedo_depth.len())?,
                self.read(normal, sums.normal.len())?,
            )),
            _ => None,
        };
        self.download_sums(state)?;
        if let (Some((albedo_depth, normal)), Some(sums)) = (aovs, &mut state.aovs) {
            *sums = AovSums {
                albedo_depth,
                normal,
            };
        }
        Ok(())
    }

    /// Replaces the adaptive mask on the device.
    pub fn upload_mask(&self, mask: &[u32]) -> Result<(), RenderError> {
        if let Some(active) = &self.active {
            // The bind groups refer to the existing buffer, so the new mask is copied into it.
            let staged = self
                .context
                .upload("adaptive mask update", bytemuck::cast_slice(mask))?;
            self.context.copy(&staged, active)?;
        }
        Ok(())
    }

    /// Rays traced so far.
    pub fn rays(&self) -> Result<u64, RenderError> {
        ray_count(self.context, &self.counter)
    }
}

/// The 64-bit ray count that the kernels which run paths add to (`count_rays` in
/// shaders/lib/path.wgsl): low word first.
pub(crate) fn ray_count(context: &Context, counter: &Buffer) -> Result<u64, RenderError> {
    let counts: Vec<u32> = bytemuck::pod_collect_to_vec(&context.download(counter)?[..8]);
    Ok(u64::from(counts[0]) | (u64::from(counts[1]) << 32))
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::{next_part, BandClock, FIRST_PART_ITEMS};

    /// Parts of two samples of a band of `items` on a device taking `per_item` seconds per
    /// item, under a `target` in seconds: their sizes, sample by sample.
    fn parts_of_two_samples(items: u32, per_item: f64, target: f64) -> Vec<Vec<u32>> {
        let clock = BandClock::default();
        (0..2)
            .map(|_| {
                let mut sizes = Vec::new();
                let parts = clock
                    .in_parts(items, target, |range| {
                        sizes.push(range.end - range.start);
                        Ok::<_, ()>(Duration::from_secs_f64(
                            per_item * f64::from(range.end - range.start),
                        ))
                    })
                    .unwrap();
                assert_eq!(parts as usize, sizes.len());
                assert_eq!(sizes.iter().sum::<u32>(), items, "every item once");
                sizes
            })
            .collect()
    }

    #[test]
    fn parts_grow_twofold_to_the_target_and_the_next_sample_starts_there() {
        // 1 µs per item and a 50 ms target: 50,000 items fit one part.
        let samples = parts_of_two_samples(200_000, 1e-6, 0.05);
        assert_eq!(samples[0][..4], [4096, 8192, 16384, 32768]);
        assert!(samples[0][4..].iter().all(|&p| p <= 50_000));
        // The second sample does not start small again.
        assert_eq!(samples[1], [50_000; 4]);
    }

    #[test]
    fn a_band_smaller_than_the_first_part_is_one_part() {
        assert_eq!(
            parts_of_two_samples(3000, 1e-6, 0.05),
            [vec![3000], vec![3000]]
        );
    }

    #[test]
    fn the_first_part_is_small_and_later_ones_fit_the_target() {
        assert_eq!(next_part(None, 0, 0.05), FIRST_PART_ITEMS);
        // 1 µs per item: 50 ms holds 50,000 items, but a part grows at most twofold.
        assert_eq!(next_part(Some(1e-6), 4096, 0.05), 8192);
        assert_eq!(next_part(Some(1e-6), 40_000, 0.05), 50_000);
        // A slower measurement shrinks the next part.
        assert_eq!(next_part(Some(1e-4), 8192, 0.05), 500);
        // Never empty, even when one item takes longer than the target.
        assert_eq!(next_part(Some(1.0), 500, 0.05), 1);
        // A measurement of zero time does not overflow.
        assert_eq!(next_part(Some(0.0), u32::MAX, 0.05), u32::MAX);
    }
}
