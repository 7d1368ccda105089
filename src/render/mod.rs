//! Rendering on the device: the settings and camera of a render, the lowered scene uploaded
//! (`GpuScene`), the film cut into bands, and the accumulation loop. `PreparedScene::load`
//! does the CPU work (load, BVH, lowering), `render_prepared` the GPU work.

mod bands;
mod camera;
mod camera_overrides;
mod gpu_scene;
mod loop_probe;
mod renderer;
mod session;
mod settings;

pub use bands::{plan_bands, Band};
pub use camera::Camera;
pub use camera_overrides::{parse_vec3, CameraError, CameraOverrides, LookAt};
pub use gpu_scene::GpuScene;
pub use loop_probe::runs_long_loops;
pub use renderer::{render, render_state, Observer, Progress, Quiet, RenderStats, StopReason};
pub use session::kernel_features;
#[cfg(feature = "test-harness")]
pub(crate) use session::{frame_params, ray_count, scene_group_bindings};
pub use settings::{
    parse_duration, parse_rgb, resolve_size, RenderSettings, SamplerKind, Sampling, SettingsError,
    DEFAULT_ASPECT, DEFAULT_LIGHTING, DEFAULT_MAX_SUBMISSION,
};

use std::path::Path;
use std::time::{Duration, Instant};

use crate::bvh::Bvh;
use crate::film::FilmState;
use crate::gpu::{Context, GpuError};
use crate::lower::{textures, EnvironmentArrays, SceneArrays};
use crate::output::{Image, OutputError};
use crate::scene::{EnvironmentError, EnvironmentMap, EnvironmentSettings, Scene, SceneError};

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Textures(#[from] textures::PackError),
    #[error(transparent)]
    Environment(#[from] EnvironmentError),
    /// The device was lost mid-render; the film last read back survives on the host.
    #[error("{}", .0.error)]
    DeviceLost(Box<DeviceLost>),
}

/// A render whose device was lost: the error, and the film as it was last read back.
#[derive(Debug)]
pub struct DeviceLost {
    pub error: GpuError,
    /// The state at the last readback (all its sums agree with its sample count).
    pub last_good: FilmState,
    /// Samples per pixel the device had finished before it was lost (those after the last
    /// readback are lost with it).
    pub samples_rendered: u32,
}

/// A scene ready to upload: loaded, its BVH built, lowered (with its environment map, if one
/// was asked for) into the arrays the kernels read.
pub struct PreparedScene {
    pub scene: Scene,
    pub bvh: Bvh,
    pub arrays: SceneArrays,
    /// What loading the environment map changed (clamped texels, downscaling), for the user.
    pub environment_warnings: Vec<String>,
    pub load_time: Duration,
    pub bvh_time: Duration,
}

impl PreparedScene {
    /// Loads and lowers the scene at `path`, without an environment map.
    pub fn load(path: &Path) -> Result<PreparedScene, RenderError> {
        PreparedScene::load_with_environment(path, None)
    }

    /// Loads the scene at `path` and the environment map `environment` names (scaled by its
    /// intensity), and lowers them together: the map is one of the scene's lights.
    pub fn load_with_environment(
        path: &Path,
        environment: Option<&EnvironmentSettings>,
    ) -> Result<PreparedScene, RenderError> {
        let started = Instant::now();
        let scene = crate::scene::load(path)?;
        PreparedScene::from_scene_with_environment(scene, started, environment)
    }

    /// Loads the environment map `environment` names (scaled by its intensity) and lowers
    /// it with a scene already loaded. `load_started` is when loading the scene began: the
    /// load time covers both. (A caller that loads the scene itself can report the scene's
    /// warnings before the map's errors.)
    pub fn from_scene_with_environment(
        scene: Scene,
        load_started: Instant,
        environment: Option<&EnvironmentSettings>,
    ) -> Result<PreparedScene, RenderError> {
        let environment = match environment {
            Some(settings) => {
                let map = EnvironmentMap::load(&settings.path)?.scaled(settings.intensity)?;
                Some((settings.clone(), map))
            }
            None => None,
        };
        Ok(PreparedScene::lower(
            scene,
            load_started.elapsed(),
            environment,
        ))
    }

    /// Lowers a scene already loaded, without an environment map.
    pub fn from_scene(scene: Scene, load_time: Duration) -> PreparedScene {
        PreparedScene::lower(scene, load_time, None)
    }

    fn lower(
        scene: Scene,
        load_time: Duration,
        environment: Option<(EnvironmentSettings, EnvironmentMap)>,
    ) -> PreparedScene {
        let start = Instant::now();
        let bvh = crate::lower::scene_bvh(&scene);
        let bvh_time = start.elapsed();
        let (environment, environment_warnings) = match environment {
            Some((settings, map)) => (Some((settings, EnvironmentArrays::new(&map))), map.warnings),
            None => (None, Vec::new()),
        };
        let arrays = SceneArrays::new(&scene, &bvh, environment);
        PreparedScene {
            scene,
            bvh,
            arrays,
            environment_warnings,
            load_time,
            bvh_time,
        }
    }

    /// True when the scene has a light of its own that gives light: an emissive triangle or a
    /// KHR_lights_punctual light (an environment map given on the command line is not the
    /// scene's).
    pub fn has_lights(&self) -> bool {
        self.arrays
            .lights
            .lights
            .iter()
            .any(|l| l.kind != crate::gpu_types::LIGHT_ENVIRONMENT)
    }

    /// Packs the textures for `context`'s device and uploads the scene.
    pub fn upload(&self, context: &Context) -> Result<GpuScene, RenderError> {
        let page_bytes = textures::page_bytes(context.info().max_storage_buffer_range);
        self.upload_with_page_limit(context, page_bytes)
    }

    /// [`PreparedScene::upload`] with texel pages of at most `page_bytes` (at most the
    /// device's storage range): lets tests spread few textures over several pages.
    pub fn upload_with_page_limit(
        &self,
        context: &Context,
        page_bytes: u64,
    ) -> Result<GpuScene, RenderError> {
        let textures = self.arrays.pack_textures(page_bytes)?;
        GpuScene::upload(context, &self.arrays, &textures)
    }

    /// The camera `selector` names (see `Scene::select_camera`), or one framing the scene,
    /// with the image size it implies, and the command line's overrides applied.
    pub fn camera(&self, settings: &RenderSettings) -> Result<(Camera, (u32, u32)), RenderError> {
        let overrides = &settings.camera_overrides;
        // A camera placed on the command line replaces the scene's, aspect ratio included.
        let chosen = match overrides.look {
            Some(_) => None,
            None => self.scene.select_camera(settings.camera.as_deref())?,
        };
        let aspect = chosen.and_then(|c| c.aspect_ratio);
        let size = resolve_size(settings.width, settings.height, aspect)?;
        let camera = match chosen {
            Some(c) => Camera::from_gltf(c),
            None => Camera::framing(
                &self.scene.bounds,
                size.0 as f32 / size.1 as f32,
                overrides.yfov.unwrap_or(camera::AUTO_YFOV),
            ),
        };
        let camera = overrides.apply(camera).map_err(SettingsError::from)?;
        Ok((camera, size))
    }
}

/// Uploads a prepared scene and renders it with its camera.
pub fn render_prepared(
    context: &Context,
    prepared: &PreparedScene,
    settings: &RenderSettings,
    observer: &mut dyn Observer,
) -> Result<(Image, RenderStats), RenderError> {
    let (camera, size) = prepared.camera(settings)?;
    check_device_memory(context, &prepared.arrays, settings, size)?;
    let gpu_scene = prepared.upload(context)?;
    render(context, &gpu_scene, &camera, settings, size, observer)
}

/// Refuses a render whose scene and film would not fit the device's memory budget, with
/// both figures, before uploading anything. (Every allocation is checked again as it
/// happens; this gives the whole figure up front.)
pub fn check_device_memory(
    context: &Context,
    arrays: &SceneArrays,
    settings: &RenderSettings,
    (width, height): (u32, u32),
) -> Result<(), RenderError> {
    let film = bands::device_bytes(
        width,
        height,
        !settings.aovs.is_empty(),
        settings.noise.is_some(),
    );
    let what = format!("the scene and a {width}x{height} film");
    context.check_memory(&what, arrays.device_bytes() + film)?;
    Ok(())
}
