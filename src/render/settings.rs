//! What a render is asked to do, independent of how it is driven (CLI, tests, bench).

/// Settings of one render. `width`/`height` of `None` follow the camera's aspect ratio
/// (1280 wide when both are absent).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: u32,
    pub max_bounces: u32,
    pub seed: u32,
    /// Constant environment radiance, seen by camera rays and escaping paths.
    pub background: [f32; 3],
    /// Camera name or index; `None` picks the first camera, or frames the scene.
    pub camera: Option<String>,
    /// Samples per pixel in each dispatch; `None` adapts the batch to the device's speed.
    /// Either way the image is the same: only the number of dispatches changes.
    pub batch: Option<u32>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: None,
            height: None,
            spp: 64,
            max_bounces: 16,
            seed: 0,
            background: [0.0; 3],
            camera: None,
            batch: None,
        }
    }
}

/// Widest side accepted: beyond this the film would not fit any device's memory budget.
pub const MAX_DIMENSION: u32 = 32768;
pub const DEFAULT_WIDTH: u32 = 1280;
/// Aspect ratio used when neither the camera nor the user gives one.
pub const DEFAULT_ASPECT: f32 = 16.0 / 9.0;

/// The image size for the settings and the camera's aspect ratio (width / height).
pub fn resolve_size(
    width: Option<u32>,
    height: Option<u32>,
    aspect: Option<f32>,
) -> Result<(u32, u32), crate::render::RenderError> {
    let aspect = aspect
        .filter(|a| a.is_finite() && *a > 0.0)
        .unwrap_or(DEFAULT_ASPECT);
    let (w, h) = match (width, height) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, ((w as f32 / aspect).round() as u32).max(1)),
        (None, Some(h)) => (((h as f32 * aspect).round() as u32).max(1), h),
        (None, None) => (
            DEFAULT_WIDTH,
            ((DEFAULT_WIDTH as f32 / aspect).round() as u32).max(1),
        ),
    };
    if w == 0 || h == 0 {
        return Err(crate::render::RenderError::Settings(format!(
            "the image size {w}x{h} is empty: width and height must be at least 1"
        )));
    }
    if w > MAX_DIMENSION || h > MAX_DIMENSION {
        return Err(crate::render::RenderError::Settings(format!(
            "the image size {w}x{h} exceeds the largest supported side of {MAX_DIMENSION}"
        )));
    }
    Ok((w, h))
}
