//! The wavefront shape of the path tracer, kept to measure it against the trace kernel (the
//! megakernel): the same paths (shaders/lib/path.wgsl), run as generate / extend / shade /
//! shadow stages with the path state and ray queues in device buffers (see
//! shaders/lib/wavefront.wgsl). Each stage is specialised to the scene's features as the
//! trace kernel is, and shading is split by material class: the materials that need the same
//! lobes share a shade kernel specialised to them, so a Lambertian surface in a scene with
//! glass is shaded by a kernel without the glass.
//!
//! It renders one film band (the whole image) with the render's settings, but without AOVs or
//! adaptive sampling, and is not a back end of `render`: `examples/wavefront_probe.rs` times
//! it against the megakernel, and the suite checks that it renders the same image.

use std::time::Duration;

use crate::film::FilmState;
use crate::gpu::{BindGroup, Buffer, BufferBinding, Context, GpuError, Pipeline};
use crate::kernel_features::{self as f, Feature, FeatureSet};
use crate::kernel_variants::{self, Specialisable};
use crate::kernels::{self, Kernel};
use crate::lower::{material_features, used_materials, SceneArrays};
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
    class: u32,
    classes: u32,
}

/// One stage's pipeline and its two binding groups.
struct Stage {
    pipeline: Pipeline,
    scene_group: BindGroup,
    band_group: BindGroup,
}

/// How the stages run.
#[derive(Clone, Copy, Debug)]
pub struct WavefrontOptions {
    /// Workgroups of every dispatch (default: see `default_groups`).
    pub groups: Option<u32>,
    /// One shade kernel per material class (else one for the whole scene, as the trace
    /// kernel has).
    pub split_by_material: bool,
}

impl Default for WavefrontOptions {
    fn default() -> Self {
        WavefrontOptions {
            groups: None,
            split_by_material: true,
        }
    }
}

pub struct Wavefront<'a> {
    context: &'a Context,
    generate: Stage,
    extend: Stage,
    /// One per material class.
    shade: Vec<Stage>,
    shadow: Stage,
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
    /// Sets up the stages for a `width` x `height` render of `scene` (uploaded from `arrays`)
    /// with `settings` (its AOVs and noise target are ignored).
    pub fn new(
        context: &'a Context,
        arrays: &SceneArrays,
        scene: &GpuScene,
        camera: &Camera,
        settings: &RenderSettings,
        (width, height): (u32, u32),
        options: WavefrontOptions,
    ) -> Result<Wavefront<'a>, RenderError> {
        let state = FilmState::new(width, height, false, false);
        let features: FeatureSet = kernel_features(scene, settings, &state);
        let (classes, class_of_material) = if options.split_by_material {
            material_classes(arrays, features)
        } else {
            (vec![features], vec![0; arrays.materials.len()])
        };
        let specialised = |stage: Specialisable, features| {
            kernel_variants::specialised(stage, features).map_err(GpuError::Kernel)
        };
        let [generate, extend, shade, shadow] = STAGES;
        let mut kernels = vec![
            specialised(generate, features)?,
            specialised(extend, features)?,
            specialised(shadow, features)?,
        ];
        for class in &classes {
            kernels.push(specialised(shade, *class)?);
        }
        let frame = crate::render::frame_params(scene, camera, settings, &state)?;
        let pixels = width * height;
        let path_size = struct_size(kernels[0], "StoredPath")?;
        let shadow_size = struct_size(kernels[2], "StoredShadow")?;
        let pixel_count = u64::from(pixels);
        let frame_buffer = context.upload("frame parameters", bytemuck::bytes_of(&frame))?;
        let film = context.zeroed("film", pixel_count * 16)?;
        let moments = context.zeroed("film moments", pixel_count * 16)?;
        let counter = context.zeroed("ray count", 8)?;
        let placeholder = context.zeroed("unused binding", 16)?;
        let paths = context.zeroed("wavefront paths", pixel_count * path_size)?;
        // shaders/lib/bvh.wgsl `Hit`: five words.
        let hits = context.zeroed("wavefront hits", pixel_count * 20)?;
        let shadows = context.zeroed("wavefront shadow tests", pixel_count * shadow_size)?;
        let queue_count = 3 + classes.len() as u64;
        let queues = context.zeroed("wavefront queues", queue_count * pixel_count * 4)?;
        let queue_lengths = context.zeroed("wavefront queue lengths", queue_count * 4)?;
        let material_class =
            context.upload("material classes", bytemuck::cast_slice(&class_of_material))?;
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
            BufferBinding::whole("material_class", &material_class),
        ];
        let mut stages = kernels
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
        let shade = stages.split_off(3);
        let [generate, extend, shadow]: [Stage; 3] = stages
            .try_into()
            .unwrap_or_else(|_| unreachable!("three stages before the shade stages"));
        Ok(Wavefront {
            context,
            generate,
            extend,
            shade,
            shadow,
            width,
            height,
            max_bounces: settings.max_bounces,
            groups: options
                .groups
                .unwrap_or_else(|| default_groups(context, pixels, group_size)),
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
                material_class,
            ],
        })
    }

    /// The workgroups every dispatch runs.
    pub fn groups(&self) -> u32 {
        self.groups
    }

    /// The material classes, each shaded by its own kernel.
    pub fn classes(&self) -> usize {
        self.shade.len()
    }

    /// Adds samples [sample_start, sample_start + count) to every pixel in one submission:
    /// per sample, generate and then max_bounces + 1 rounds of extend, shade (per material
    /// class) and shadow.
    /// Returns the submission's wall time.
    pub fn pass(&self, sample_start: u32, count: u32) -> Result<Duration, RenderError> {
        let mut steps: Vec<(&Stage, StageDispatch)> = Vec::new();
        for sample_index in sample_start..sample_start + count {
            let at = |bounce, class| StageDispatch {
                sample_index,
                row_start: 0,
                row_count: self.height,
                bounce,
                class,
                classes: self.shade.len() as u32,
            };
            steps.push((&self.generate, at(0, 0)));
            for bounce in 0..=self.max_bounces {
                steps.push((&self.extend, at(bounce, 0)));
                for (class, stage) in self.shade.iter().enumerate() {
                    steps.push((stage, at(bounce, class as u32)));
                }
                steps.push((&self.shadow, at(bounce, 0)));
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
        crate::render::ray_count(self.context, &self.counter)
    }
}

/// The features a material class decides: the lobes and the unlit path. Every other feature
/// is the scene's in every shade kernel: textures and area lights are read by light sampling
/// at every vertex, and the volume a path is inside outlasts the material that let it in.
const CLASS_FEATURES: [Feature; 7] = [
    f::GLOSSY,
    f::CLEARCOAT,
    f::SHEEN,
    f::ANISOTROPY,
    f::DIFFUSE_TRANSMISSION,
    f::IRIDESCENCE,
    f::UNLIT,
];

/// The shade kernels' feature sets (in a fixed order) and each material's class among them:
/// the scene's `features`, less the class features its used materials do not need. Unused
/// materials are in class 0, and so are misses.
fn material_classes(arrays: &SceneArrays, features: FeatureSet) -> (Vec<FeatureSet>, Vec<u32>) {
    let class_features = CLASS_FEATURES
        .iter()
        .fold(FeatureSet::EMPTY, |set, f| set.with(*f, true));
    let shared = features.without(class_features);
    let used = used_materials(arrays);
    let needs: Vec<Option<FeatureSet>> = arrays
        .materials
        .iter()
        .zip(&used)
        .map(|(m, &used)| used.then(|| shared.union(features.intersection(material_features(m)))))
        .collect();
    let mut classes: Vec<FeatureSet> = needs.iter().flatten().copied().collect();
    classes.sort();
    classes.dedup();
    if classes.is_empty() {
        classes.push(features);
    }
    let class_of = needs
        .iter()
        .map(|need| {
            need.and_then(|n| classes.iter().position(|c| *c == n))
                .unwrap_or(0) as u32
        })
        .collect();
    (classes, class_of)
}

fn struct_size(kernel: &Kernel, name: &str) -> Result<u64, GpuError> {
    kernel
        .struct_layout(name)
        .map(|s| u64::from(s.size))
        .ok_or_else(|| GpuError::Kernel(format!("{}: no struct {name}", kernel.name)))
}
