//! What a render is asked to do, independent of how it is driven (CLI, tests, bench).

use std::time::Duration;

use crate::film::Aov;
use crate::scene::EnvironmentSettings;

/// Settings of one render. `width`/`height` of `None` follow the camera's aspect ratio
/// (1280 wide when both are absent).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Samples per pixel: this render takes samples [sample_start, sample_start + spp).
    pub spp: u32,
    /// First sample index, so parts of one render can run on different machines.
    pub sample_start: u32,
    /// Stop after the pass that crosses this much wall time.
    pub time: Option<Duration>,
    /// Stop once the estimated relative error (`FilmState::noise`) is at most this; also
    /// retires pixels whose own error is below it (adaptive sampling).
    pub noise: Option<f32>,
    /// First-hit AOVs to accumulate.
    pub aovs: Vec<Aov>,
    pub max_bounces: u32,
    /// How paths find light (MIS of next-event estimation and BSDF sampling by default).
    pub sampling: Sampling,
    /// Caps the largest channel of each sample at this value (firefly control; biased).
    pub clamp: Option<f32>,
    /// Where the random numbers come from.
    pub sampler: SamplerKind,
    pub seed: u32,
    /// Constant environment radiance, seen by camera rays and escaping paths (when there is
    /// no environment map).
    pub background: [f32; 3],
    /// An environment map around the scene; the prepared scene must have loaded the same
    /// (`PreparedScene::load_with_environment`).
    pub environment: Option<EnvironmentSettings>,
    /// Compensate the energy single-scattering GGX loses (the default); off renders the plain
    /// glTF specification model, which reference comparisons with other renderers use.
    pub energy_compensation: bool,
    /// Filter textures by the rays' footprints (ray cones and mip maps; the default). Off,
    /// every texture reads its full-resolution image: distant textures then alias into noise
    /// that only more samples remove, for checking the filtering.
    pub texture_lod: bool,
    /// Camera name or index; `None` picks the first camera, or frames the scene.
    pub camera: Option<String>,
    /// What the command line changes about that camera: placement, field of view, lens.
    pub camera_overrides: super::CameraOverrides,
    /// The `KHR_materials_variants` variant rendered, by name or index; `None` renders the
    /// primitives' own materials. (The scene is loaded with it: see `scene::load_variant`.)
    pub variant: Option<String>,
    /// The animation pose loaded, if any (see `scene::LoadOptions::animation`).
    pub animation: Option<crate::scene::AnimationChoice>,
    /// Samples per submission of each film band, submitted whole: fixed, without the bound of
    /// `max_submission` (for tests and measurements). `None` sizes submissions from measured
    /// times, cutting a band's samples into parts where they would not fit. Either way the
    /// image is the same: only the number of dispatches changes.
    pub batch: Option<u32>,
    /// Run the trace kernel with every feature compiled in, instead of one specialised to
    /// the scene and these settings. The image is the same (tests compare the two); this is
    /// for checking that, not for speed.
    pub full_kernel: bool,
    /// The longest one submission of kernel work should run. Desktop GPUs reset a device
    /// whose submission runs past the OS watchdog (about 2 s on Windows, less under some
    /// compositors), so batches are sized from measured dispatch times to stay under this.
    pub max_submission: Duration,
}

/// `RenderSettings::max_submission` unless the user sets one.
pub const DEFAULT_MAX_SUBMISSION: Duration = Duration::from_millis(100);

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: None,
            height: None,
            spp: 64,
            sample_start: 0,
            time: None,
            noise: None,
            aovs: Vec::new(),
            max_bounces: 16,
            sampling: Sampling::Mis,
            clamp: None,
            sampler: SamplerKind::Sobol,
            seed: 0,
            background: [0.0; 3],
            environment: None,
            energy_compensation: true,
            texture_lod: true,
            camera: None,
            camera_overrides: super::CameraOverrides::default(),
            variant: None,
            animation: None,
            batch: None,
            full_kernel: false,
            max_submission: DEFAULT_MAX_SUBMISSION,
        }
    }
}

/// How paths find light.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampling {
    /// Next-event estimation and BSDF sampling, combined by the power heuristic.
    #[default]
    Mis,
    /// BSDF sampling only: paths find lights by chance (a reference for the others).
    Bsdf,
    /// Next-event estimation only for the lights it samples.
    Light,
}

impl Sampling {
    pub fn gpu_value(self) -> u32 {
        match self {
            Sampling::Mis => crate::gpu_types::SAMPLING_MIS,
            Sampling::Bsdf => crate::gpu_types::SAMPLING_BSDF,
            Sampling::Light => crate::gpu_types::SAMPLING_LIGHT,
        }
    }
}

impl std::str::FromStr for Sampling {
    type Err = String;
    fn from_str(s: &str) -> Result<Sampling, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mis" => Ok(Sampling::Mis),
            "bsdf" => Ok(Sampling::Bsdf),
            "light" => Ok(Sampling::Light),
            other => Err(format!(
                "unknown light sampling {other:?}; use mis, bsdf or light"
            )),
        }
    }
}

impl std::fmt::Display for Sampling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Sampling::Mis => "mis",
            Sampling::Bsdf => "bsdf",
            Sampling::Light => "light",
        })
    }
}

/// The source of a path sample's random numbers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamplerKind {
    /// Owen-scrambled Sobol points (Burley 2020), decorrelated per pixel.
    #[default]
    Sobol,
    /// An independent PCG stream per sample.
    Independent,
}

impl std::str::FromStr for SamplerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<SamplerKind, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sobol" => Ok(SamplerKind::Sobol),
            "independent" => Ok(SamplerKind::Independent),
            other => Err(format!(
                "unknown sampler {other:?}; use sobol or independent"
            )),
        }
    }
}

impl std::fmt::Display for SamplerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SamplerKind::Sobol => "sobol",
            SamplerKind::Independent => "independent",
        })
    }
}

/// The background a scene without lights of its own is rendered under when the user names
/// none: a uniform white environment of radiance 1. Most glTF files carry no light (viewers
/// light them with an environment), and uniform white is the neutral choice: no colour cast,
/// no direction a model's orientation would have to match, and a white Lambertian surface in
/// the open reads exactly 1, so exposure needs no tuning.
pub const DEFAULT_LIGHTING: [f32; 3] = [1.0; 3];

/// Widest side accepted: beyond this the film would not fit any device's memory budget.
pub const MAX_DIMENSION: u32 = 32768;
pub const DEFAULT_WIDTH: u32 = 1280;
/// Aspect ratio used when neither the camera nor the user gives one.
pub const DEFAULT_ASPECT: f32 = 16.0 / 9.0;

/// Settings that cannot be rendered, or that do not fit the scene they are used with.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    #[error("the image size {0}x{1} is empty: width and height must be at least 1")]
    EmptyImage(u32, u32),
    #[error("the image size {0}x{1} exceeds the largest supported side of {MAX_DIMENSION}")]
    ImageTooLarge(u32, u32),
    #[error("a render must take at least 1 sample per pixel (spp is 0)")]
    NoSamples,
    #[error(
        "the settings ask for environment {wanted:?} but the scene was prepared with \
         {prepared:?} (use PreparedScene::load_with_environment)"
    )]
    EnvironmentNotLoaded {
        wanted: Option<std::path::PathBuf>,
        prepared: Option<std::path::PathBuf>,
    },
    #[error(transparent)]
    Camera(#[from] super::CameraError),
}

/// The image size for the settings and the camera's aspect ratio (width / height).
pub fn resolve_size(
    width: Option<u32>,
    height: Option<u32>,
    aspect: Option<f32>,
) -> Result<(u32, u32), SettingsError> {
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
        return Err(SettingsError::EmptyImage(w, h));
    }
    if w > MAX_DIMENSION || h > MAX_DIMENSION {
        return Err(SettingsError::ImageTooLarge(w, h));
    }
    Ok((w, h))
}

/// Parses a duration: "90s", "10m", "1h", "250ms", "1.5h" or plain seconds.
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let s = s.trim();
    let split = s.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(s.len());
    let (number, unit) = s.split_at(split);
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a duration (e.g. 90s, 10m, 1h)"))?;
    let scale = match unit.trim() {
        "" | "s" => 1.0,
        "ms" => 1e-3,
        "m" | "min" => 60.0,
        "h" => 3600.0,
        other => {
            return Err(format!(
                "unknown time unit {other:?} in {s:?} (use ms, s, m or h)"
            ))
        }
    };
    let seconds = value * scale;
    if !seconds.is_finite() || seconds <= 0.0 || seconds > 1e9 {
        return Err(format!("{s:?} is not a positive duration"));
    }
    Ok(Duration::from_secs_f64(seconds))
}

/// Parses "R,G,B" (or a single value for gray) into finite, non-negative radiance: the
/// form of `--background` and of its checkpoint value.
pub fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let values: Vec<f32> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f32>()
                .map_err(|_| format!("{p:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let rgb = match values.as_slice() {
        [v] => [*v; 3],
        [r, g, b] => [*r, *g, *b],
        _ => return Err(format!("expected R,G,B (three numbers), got {s:?}")),
    };
    if rgb.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return Err(format!(
            "radiance must be finite and non-negative, got {s:?}"
        ));
    }
    Ok(rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration("90s"), Ok(Duration::from_secs(90)));
        assert_eq!(parse_duration("10m"), Ok(Duration::from_secs(600)));
        assert_eq!(parse_duration("1.5h"), Ok(Duration::from_secs(5400)));
        assert_eq!(parse_duration("250ms"), Ok(Duration::from_millis(250)));
        assert_eq!(parse_duration("5"), Ok(Duration::from_secs(5)));
        assert!(parse_duration("0s").is_err());
        assert!(parse_duration("5 parsecs").is_err());
        assert!(parse_duration("-3s").is_err());
    }

    #[test]
    fn rgb() {
        assert_eq!(parse_rgb("0.5"), Ok([0.5; 3]));
        assert_eq!(parse_rgb("1, 0,2"), Ok([1.0, 0.0, 2.0]));
        for bad in ["", "1,2", "1,2,3,4", "-1", "inf", "x"] {
            assert!(parse_rgb(bad).is_err(), "{bad:?}");
        }
    }
}
