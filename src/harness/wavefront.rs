//! The wavefront shape of the path tracer, kept to measure it against the trace kernel (the
//! megakernel): the same paths (shaders/lib/path.wgsl), run as generate / extend / shade /
//! shadow stages with the path state and ray queues in device buffers (see
//! shaders/lib/wavefront.wgsl). Each stage is specialised to the scene's features as the
//! trace kernel is, so a Lambertian scene's shade stage holds only its lobes.
//!
//! It renders one film band (the whole image) with the render's settings, but without AOVs or
//! adaptive sampling, and is not a back end of `render`: `examples/wavefront_probe.rs` times
//! it against the megakernel, and the suite checks that it renders the same image.

use std::time::Duration;

use crate::film::FilmState;
use crate::gpu::{BindGroup, Buffer, BufferBinding, Context, GpuError, Pipeline};
use crate::kernel_features::FeatureSet;
use crate::kernel_variants::{self, Specialisable};
use crate::kernels::{self, Kernel};
use crate::render::{kernel_features, Camera, GpuScene, RenderError, RenderSettings};

const STAGES: [Specialisable; 4] = [
    Specialisable {
        full: &kernels::WAVEFRONT_GENERATE,
        source: include_str!(concat!(
            env!("OUT_DIR"),
            "/wavefront_generate.assembled.wgsl"
        )),
    },
    Specialisable {
        full: &kernels::WAVEFRONT_EXTEND,
        source: include_str!(concat!(env!("OUT_DIR"), "/wavefront_extend.assembled.wgsl")),
    },
    Specialisable {
        full: &kernels::WAVEFRONT_SHADE,
        source: include_str!(concat!(env!("OUT_DIR"), "/wavefront_shade.assembled.wgsl")),
    },
    Specialisable {
        full: &kernels::WAVEFRONT_SHADOW,
        source: include_str!(concat!(env!("OUT_DIR"), "/wavefront_shadow.assembled.wgsl")),
    },
];

/// The immediates of every stage (`WavefrontDispatch` in shaders/lib/wavefront.wgsl).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct StageDispatch {
    sample_index: u32,
    row_start: u32,
    row_count: u32,
    bounce: u32,
}

/// One stage's pipeline and its two binding groups.
struct Stage {
    pipeline: Pipeline,
    scene_group: BindGroup,
    band_group: BindGroup,
}

pub struct Wavefront<'a> {
    context: &'a Context,
    stages: Vec<Stage>,
    width: u32,
    height: u32,
    max_bounces: u32,
    /// Workgroups of every dispatch; each stage steps through its queue with this grid.
    groups: u32,
    film: Buffer,
    moments: Buffer,
    counter: Buffer,
    // Bound, and read only through the bindings above.
    _buffers: Vec<Buffer>,
}

/// The workgroups a stage is dispatched with when the caller does not say: on a CPU device a
/// few per core's thread (more only cost empty workgroups in the rounds whose queues are
/// short), on a GPU one invocation per pixel.
fn default_groups(context: &Context, pixels: u32, group_size: u32) -> u32 {
    let per_pixel = pixels.div_ceil(group_size);
    let limit = context.info().max_workgroup_count[0];
    if context.info().kind == ash::vk::PhysicalDeviceType::CPU {
        let threads = std::thread::available_parallelism().map_or(4, |n| n.get() as u32);
        per_pixel.min(16 * threads).min(limit)
    } else {
        per_pixel.min(limit)
    }
}

impl<'a> Wavefront<'a> {
    /// Sets up the stages for a `width` x `height` render of `scene` with `settings` (its AOVs
    /// and noise target are ignored), every stage dispatched with `groups` workgroups
    /// (default: see `default_groups`).
    pub fn new(
        context: &'a Context,
        scene: &GpuScene,
        camera: &Camera,
        settings: &RenderSettings,
        (width, height): (u32, u32),
        groups: Option<u32>,
    ) -> Result<Wavefront<'a>, RenderError> {
        let state = FilmState::new(width, height, false, false);
        let features: FeatureSet = kernel_features(scene, settings, &state);
        let kernels: Vec<&'static Kernel> = STAGES
            .iter()
            .map(|stage| kernel_variants::specialised(*stage, features))
            .collect::<Result<_, _>>()
            .map_err(GpuError::Kernel)?;
        let frame = crate::render::frame_params(scene, camera, settings, &state)?;
        let pixels = width * height;
        let path_size = struct_size(kernels[0], "StoredPath")?;
        let shadow_size = struct_size(kernels[3], "StoredShadow")?;
        let pixel_count = u64::from(pixels);
        let frame_buffer = context.upload("frame parameters", bytemuck::bytes_of(&frame))?;
        let film = context.zeroed("film", pixel_count * 16)?;
        let moments = context.zeroed("film moments", pixel_count * 16)?;
        let counter = context.zeroed("ray count", 8)?;
        let placeholder = context.zeroed("unused binding", 16)?;
        let paths = context.zeroed("wavefront paths", pixel_count * path_size)?;
        let hits = context.zeroed("wavefront hits", pixel_count * 16)?;
        let shadows = context.zeroed("wavefront shadow tests", pixel_count * shadow_size)?;
        let queues = context.zeroed("wavefront queues", 3 * pixel_count * 4)?;
        let queue_lengths = context.zeroed("wavefront queue lengths", 12)?;
        let scene_bindings =
            crate::render::scene_group_bindings(scene, &frame_buffer, &placeholder, &counter);
        let band_bindings = [
            BufferBinding::whole("film", &film),
            BufferBinding::whole("moments", &moments),
            BufferBinding::whole("aov_albedo_depth", &placeholder),
            BufferBinding::whole("aov_normal", &placeholder),
            BufferBinding::whole("paths", &paths),
            BufferBinding::whole("hits", &hits),
            BufferBinding::whole("shadows", &shadows),
            BufferBinding::whole("queues", &queues),
            BufferBinding::whole("queue_lengths", &queue_lengths),
        ];
        let stages = kernels
            .iter()
            .map(|kernel| {
                let pipeline = Pipeline::new(context, kernel)?;
                let scene_group =
                    pipeline.bind_group_with_tables(0, &scene_bindings, &scene.table_bindings())?;
                let band_group = pipeline.bind_group(1, &band_bindings)?;
                Ok(Stage {
                    pipeline,
                    scene_group,
                    band_group,
                })
            })
            .collect::<Result<Vec<_>, GpuError>>()?;
        let group_size = kernels[0].workgroup_size[0];
        Ok(Wavefront {
            context,
            stages,
            width,
            height,
            max_bounces: settings.max_bounces,
            groups: groups.unwrap_or_else(|| default_groups(context, pixels, group_size)),
            film,
            moments,
            counter,
            _buffers: vec![
                frame_buffer,
                placeholder,
                paths,
                hits,
                shadows,
                queues,
                queue_lengths,
            ],
        })
    }

    /// The workgroups every dispatch runs.
    pub fn groups(&self) -> u32 {
        self.groups
    }

    /// Adds samples [sample_start, sample_start + count) to every pixel in one submission:
    /// per sample, generate and then max_bounces + 1 rounds of extend, shade and shadow.
    /// Returns the submission's wall time.
    pub fn pass(&self, sample_start: u32, count: u32) -> Result<Duration, RenderError> {
        let mut steps: Vec<(&Stage, StageDispatch)> = Vec::new();
        for sample_index in sample_start..sample_start + count {
            let at = |bounce| StageDispatch {
                sample_index,
                row_start: 0,
                row_count: self.height,
                bounce,
            };
            steps.push((&self.stages[0], at(0)));
            for bounce in 0..=self.max_bounces {
                for stage in &self.stages[1..] {
                    steps.push((stage, at(bounce)));
                }
            }
        }
        let grid = [self.groups, 1, 1];
        let took = self
            .context
            .submit("running the wavefront kernels", |device, cb| {
                for (stage, dispatch) in &steps {
                    let sets = [&stage.scene_group, &stage.band_group];
                    // SAFETY: `cb` is recording on the stages' device; both groups of the
                    // stage's kernel are bound, and they and their buffers outlive the
                    // waited-for submission.
                    unsafe {
                        stage.pipeline.record_dispatch(
                            device,
                            cb,
                            &sets,
                            bytemuck::bytes_of(dispatch),
                            grid,
                        )
                    }
                }
            })?;
        Ok(took)
    }

    /// The film so far, as `samples_done` samples of every pixel.
    pub fn film(&self, samples_done: u32) -> Result<FilmState, RenderError> {
        let mut state = FilmState::new(self.width, self.height, false, false);
        let pixels = state.film.len() * 16;
        state.film = bytemuck::pod_collect_to_vec(&self.context.download(&self.film)?[..pixels]);
        state.moments =
            bytemuck::pod_collect_to_vec(&self.context.download(&self.moments)?[..pixels]);
        state.samples_done = samples_done;
        Ok(state)
    }

    /// Rays traced so far.
    pub fn rays(&self) -> Result<u64, RenderError> {
        let counts: Vec<u32> =
            bytemuck::pod_collect_to_vec(&self.context.download(&self.counter)?[..8]);
        Ok(u64::from(counts[0]) | (u64::from(counts[1]) << 32))
    }
}

fn struct_size(kernel: &Kernel, name: &str) -> Result<u64, GpuError> {
    kernel
        .struct_layout(name)
        .map(|s| u64::from(s.size))
        .ok_or_else(|| GpuError::Kernel(format!("{}: no struct {name}", kernel.name)))
}
