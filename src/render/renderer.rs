//! The progressive accumulation loop: dispatch the trace kernel over every band, k samples per
//! pixel at a time, until the target spp; read the film back once at the end. The batch size
//! adapts to the measured dispatch time, which never changes the image: each pixel adds its
//! samples one by one onto its stored sum, in sample order.

use std::time::{Duration, Instant};

use crate::gpu::{BufferBinding, Context, Pipeline};
use crate::gpu_types::{Dispatch, FrameParams};
use crate::kernels;
use crate::output::Image;

use super::camera::PinholeCamera;
use super::film::{plan_bands, resolve, PIXEL_BYTES};
use super::gpu_scene::GpuScene;
use super::settings::RenderSettings;
use super::RenderError;

/// A dispatch should take about this long: short for a GPU watchdog, long enough that
/// submission overhead stays small.
const TARGET_DISPATCH: Duration = Duration::from_millis(40);

/// What a render measured.
#[derive(Clone, Debug)]
pub struct RenderStats {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Pipeline creation to readback.
    pub wall: Duration,
    /// Pipeline creation (shader compile) to the end of the first dispatch.
    pub first_sample: Duration,
    pub rays: u64,
    pub dispatches: u32,
}

impl RenderStats {
    pub fn samples_per_second(&self) -> f64 {
        let samples = f64::from(self.width) * f64::from(self.height) * f64::from(self.spp);
        samples / self.wall.as_secs_f64().max(1e-9)
    }

    pub fn rays_per_second(&self) -> f64 {
        self.rays as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

/// Renders `settings.spp` samples per pixel of a `width`×`height` image.
pub fn render(
    context: &Context,
    scene: &GpuScene,
    camera: &PinholeCamera,
    settings: &RenderSettings,
    (width, height): (u32, u32),
    progress: &mut dyn FnMut(u32, u32),
) -> Result<(Image, RenderStats), RenderError> {
    let start = Instant::now();
    let kernel = &kernels::TRACE;
    let pipeline = Pipeline::new(context, kernel)?;
    let [b0, b1, b2] = settings.background;
    if settings.spp == 0 {
        return Err(RenderError::Settings("--spp must be at least 1".into()));
    }
    let [origin, right, up, forward] = camera.gpu_vectors(width as f32 / height as f32);
    let frame = FrameParams {
        camera_origin: origin,
        camera_right: right,
        camera_up: up,
        camera_forward: forward,
        background: [b0, b1, b2, 0.0],
        width,
        height,
        max_bounces: settings.max_bounces,
        seed: settings.seed,
    };
    let frame_buffer = context.upload("frame parameters", bytemuck::bytes_of(&frame))?;
    let film_size = u64::from(width) * u64::from(height) * PIXEL_BYTES;
    let film = context.zeroed("film", film_size)?;
    let counter = context.zeroed("ray count", 8)?;
    let [group_w, group_h, _] = kernel.workgroup_size;
    let bands = plan_bands(width, height, context.info(), group_h);
    let groups: Vec<_> = bands
        .iter()
        .map(|band| {
            let mut bindings = scene.bindings().to_vec();
            bindings.push(BufferBinding::whole("frame", &frame_buffer));
            bindings.push(BufferBinding {
                name: "film",
                buffer: &film,
                offset: band.byte_offset(width),
                range: band.byte_len(width),
            });
            bindings.push(BufferBinding::whole("ray_count", &counter));
            pipeline.bind(&bindings)
        })
        .collect::<Result<_, _>>()?;

    let mut done = 0u32;
    let mut batch = settings.batch.unwrap_or(1).max(1);
    let mut first_sample = None;
    let mut dispatches = 0u32;
    while done < settings.spp {
        let count = batch.min(settings.spp - done);
        let mut slowest = Duration::ZERO;
        for (band, group) in bands.iter().zip(&groups) {
            let dispatch = Dispatch {
                sample_start: done,
                sample_count: count,
                row_start: band.row_start,
                row_count: band.row_count,
            };
            let grid = [width.div_ceil(group_w), band.row_count.div_ceil(group_h), 1];
            let took = pipeline.dispatch(context, group, bytemuck::bytes_of(&dispatch), grid)?;
            slowest = slowest.max(took);
            dispatches += 1;
        }
        first_sample.get_or_insert_with(|| start.elapsed());
        done += count;
        progress(done, settings.spp);
        if settings.batch.is_none() {
            // Aim the next batch at the target time, growing at most twofold per step so
            // one fast measurement cannot overshoot a real GPU's watchdog.
            let per_sample = slowest.as_secs_f64() / f64::from(count);
            let fit = (TARGET_DISPATCH.as_secs_f64() / per_sample.max(1e-9)).floor() as u32;
            batch = fit.clamp(1, count.saturating_mul(2));
        }
    }

    let film_bytes = context.download(&film)?;
    let film_pixels: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&film_bytes[..film_size as usize]);
    let counts: Vec<u32> = bytemuck::pod_collect_to_vec(&context.download(&counter)?[..8]);
    let image = Image {
        width,
        height,
        pixels: resolve(&film_pixels),
    };
    let stats = RenderStats {
        width,
        height,
        spp: settings.spp,
        wall: start.elapsed(),
        first_sample: first_sample.unwrap_or_default(),
        rays: u64::from(counts[0]) | (u64::from(counts[1]) << 32),
        dispatches,
    };
    Ok((image, stats))
}
