//! The device side of one render: the trace pipeline, the film buffers (radiance, moments,
//! AOVs, adaptive mask), one bind group for the scene and one per film band. It runs sample passes and moves the
//! accumulation state between host and device.

use std::time::Duration;

use crate::gpu::GpuError;
use crate::gpu::{BindGroup, Buffer, BufferBinding, Context, Pipeline};
use crate::gpu_types::{
    Dispatch, Environment, FrameParams, FLAG_ADAPTIVE, FLAG_AOVS, FLAG_ENV_HIDDEN,
    FLAG_NO_ENERGY_COMPENSATION, FLAG_SOBOL,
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
    // Per band: the kernel's pixel queue (see shaders/trace.wgsl `main`).
    _work_queues: Vec<Buffer>,
    // Bound but never used (binding must be valid) when AOVs or the mask are off.
    _placeholder: Buffer,
    _frame: Buffer,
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
            _work_queues: work_queues,
            _placeholder: placeholder,
            _frame: frame_buffer,
        })
    }

    pub fn band_count(&self) -> usize {
        self.bands.len()
    }

    /// Adds samples [sample_start, sample_start + count) to every (active) pixel: per band,
    /// one submission of `count` one-sample dispatches; returns the slowest submission's time.
    pub fn pass(&self, sample_start: u32, count: u32) -> Result<Duration, RenderError> {
        let [group_size, _, _] = self.kernel.workgroup_size;
        let max_groups = self.context.info().max_workgroup_count[0];
        let mut slowest = Duration::ZERO;
        for (band, band_group) in self.bands.iter().zip(&self.band_groups) {
            // The invocations take the band's pixels from a queue, so any number of them
            // covers it: one per pixel at most, as many as the device can start at once. Where
            // each may take only a few paths, enough of them to take every pixel.
            let pixels = band.row_count * self.width;
            let groups = pixels.div_ceil(group_size).min(max_groups);
            let paths_per_invocation = if self.long_loops {
                u32::MAX
            } else {
                pixels.div_ceil(groups * group_size)
            };
            let dispatches: Vec<Dispatch> = (sample_start..sample_start + count)
                .map(|sample_index| Dispatch {
                    sample_index,
                    row_start: band.row_start,
                    row_count: band.row_count,
                    paths_per_invocation,
                })
                .collect();
            let immediates: Vec<&[u8]> = dispatches.iter().map(bytemuck::bytes_of).collect();
            let grid = [groups, 1, 1];
            let took = self.pipeline.dispatch_batch(
                self.context,
                &[&self.scene_group, band_group],
                &immediates,
                grid,
            )?;
            slowest = slowest.max(took);
        }
        Ok(slowest)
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
        let counts: Vec<u32> =
            bytemuck::pod_collect_to_vec(&self.context.download(&self.counter)?[..8]);
        Ok(u64::from(counts[0]) | (u64::from(counts[1]) << 32))
    }
}
