//! Environment maps as inputs: an equirectangular HDR image (.exr or .hdr) read, checked
//! (non-finite texels refused, negative ones clamped) and fitted to the device's limit, with
//! the settings that place it around the scene. The tables the kernels sample it with are
//! built from it when the scene is lowered (`lower::EnvironmentArrays`).

use std::path::{Path, PathBuf};

use crate::output::read_exr;

/// Most texels kept on the device: 4096 x 2048 RGBA32F (128 MiB) fits the texel table on
/// every Vulkan device (4096 x 4096 image texels) and its sampling tables (32 MiB) the storage-
/// buffer range. Larger maps are box-filtered down, with a warning.
pub const MAX_ENV_TEXELS: usize = 4096 * 2048;

/// What the user asked for: the map and how to place it.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentSettings {
    pub path: PathBuf,
    /// Turn about +Y, counter-clockwise seen from above, in degrees.
    pub rotation_degrees: f32,
    /// Scale on the map's radiance.
    pub intensity: f32,
    /// Whether camera rays that escape see the map (it lights the scene either way).
    pub visible: bool,
}

impl EnvironmentSettings {
    pub fn new(path: impl Into<PathBuf>) -> EnvironmentSettings {
        EnvironmentSettings {
            path: path.into(),
            rotation_degrees: 0.0,
            intensity: 1.0,
            visible: true,
        }
    }

    /// The settings that decide the image, as one identity value (the file itself is
    /// covered by the scene fingerprint).
    pub fn identity(&self) -> String {
        format!(
            "rotate:{},intensity:{},visible:{}",
            self.rotation_degrees, self.intensity, self.visible
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum EnvironmentError {
    #[error("{}: cannot read the environment map: {cause}", path.display())]
    Read { path: PathBuf, cause: String },
    #[error(
        "{}: environment maps must be .exr or .hdr (equirectangular, linear radiance)",
        path.display()
    )]
    Format { path: PathBuf },
    #[error("{}: texel ({x}, {y}) of the environment map is {value} (not finite)", path.display())]
    NotFinite {
        path: PathBuf,
        x: u32,
        y: u32,
        value: f32,
    },
    #[error("environment intensity {0} must be finite and non-negative")]
    Intensity(f32),
}

/// An error and its sources, "outer: inner: ...", so the root cause (e.g. "No such file or
/// directory") reaches the user.
/// The causes below `error`, which itself only says that `path` cannot be read (the map's
/// own error says that, with the path, once).
fn causes_below(error: &dyn std::error::Error) -> String {
    error.source().map_or_else(|| error.to_string(), causes)
}

fn causes(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    text
}

/// A linear-radiance lat-long image, rows from the zenith down.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMap {
    pub width: u32,
    pub height: u32,
    /// Texel (x, y) at x + y * width; rgb radiance, w unused.
    pub texels: Vec<[f32; 4]>,
    /// What was changed on loading (negative texels clamped, downscaling).
    pub warnings: Vec<String>,
}

impl EnvironmentMap {
    pub fn load(path: &Path) -> Result<EnvironmentMap, EnvironmentError> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let read_error = |cause: String| EnvironmentError::Read {
            path: path.to_path_buf(),
            cause,
        };
        let (width, height, texels) = match extension.as_deref() {
            Some("exr") => {
                let (image, _) = read_exr(path).map_err(|e| read_error(causes_below(&e)))?;
                (image.width, image.height, image.pixels)
            }
            Some("hdr") => {
                let image = image::open(path)
                    .map_err(|e| read_error(causes(&e)))?
                    .into_rgb32f();
                let (w, h) = image.dimensions();
                let texels = image.pixels().map(|p| [p[0], p[1], p[2], 0.0]).collect();
                (w, h, texels)
            }
            _ => {
                return Err(EnvironmentError::Format {
                    path: path.to_path_buf(),
                })
            }
        };
        EnvironmentMap::from_texels(path, width, height, texels)
    }

    /// Checks and conditions texels read from `path`: non-finite values are refused,
    /// negative ones clamped to zero, and a map above [`MAX_ENV_TEXELS`] is halved until it fits.
    pub fn from_texels(
        path: &Path,
        width: u32,
        height: u32,
        mut texels: Vec<[f32; 4]>,
    ) -> Result<EnvironmentMap, EnvironmentError> {
        if width == 0 || height == 0 || texels.len() != width as usize * height as usize {
            return Err(EnvironmentError::Read {
                path: path.to_path_buf(),
                cause: format!("{width}x{height} image with {} texels", texels.len()),
            });
        }
        let mut warnings = Vec::new();
        let mut negative = 0usize;
        for (i, t) in texels.iter_mut().enumerate() {
            for c in &mut t[..3] {
                if !c.is_finite() {
                    return Err(EnvironmentError::NotFinite {
                        path: path.to_path_buf(),
                        x: (i % width as usize) as u32,
                        y: (i / width as usize) as u32,
                        value: *c,
                    });
                }
                if *c < 0.0 {
                    negative += 1;
                    *c = 0.0;
                }
            }
            t[3] = 0.0;
        }
        if negative > 0 {
            warnings.push(format!(
                "{negative} negative texel channel(s) of the environment map set to 0"
            ));
        }
        let map = EnvironmentMap {
            width,
            height,
            texels,
            warnings,
        };
        Ok(map.fit_within(MAX_ENV_TEXELS))
    }

    /// Halves the map until it has at most `max_texels` texels, with a warning if it had to.
    pub fn fit_within(mut self, max_texels: usize) -> EnvironmentMap {
        let original = (self.width, self.height);
        while self.texels.len() > max_texels.max(1) {
            self = self.halved();
        }
        if (self.width, self.height) != original {
            self.warnings.push(format!(
                "the {}x{} environment map is above the {max_texels}-texel device limit; \
                 using it box-filtered to {}x{}",
                original.0, original.1, self.width, self.height
            ));
        }
        self
    }

    /// Every texel times `intensity`.
    pub fn scaled(mut self, intensity: f32) -> Result<EnvironmentMap, EnvironmentError> {
        if !intensity.is_finite() || intensity < 0.0 {
            return Err(EnvironmentError::Intensity(intensity));
        }
        for t in &mut self.texels {
            for c in &mut t[..3] {
                *c *= intensity;
            }
        }
        Ok(self)
    }

    /// Half the size (rounded up), each texel the mean of the up to 2x2 it covers.
    fn halved(&self) -> EnvironmentMap {
        let (w, h) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let mut texels = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f64; 3];
                let mut n = 0.0;
                for (sx, sy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (px, py) = (2 * x + sx, 2 * y + sy);
                    if px < self.width && py < self.height {
                        let t = self.texels[(px + py * self.width) as usize];
                        for c in 0..3 {
                            sum[c] += f64::from(t[c]);
                        }
                        n += 1.0;
                    }
                }
                texels.push([
                    (sum[0] / n) as f32,
                    (sum[1] / n) as f32,
                    (sum[2] / n) as f32,
                    0.0,
                ]);
            }
        }
        EnvironmentMap {
            width: w,
            height: h,
            texels,
            warnings: self.warnings.clone(),
        }
    }

    /// A test map whose texel (x, y) is the gray `f(x, y)`.
    #[cfg(test)]
    pub(crate) fn gray(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> EnvironmentMap {
        let texels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let v = f(x, y);
                [v, v, v, 0.0]
            })
            .collect();
        EnvironmentMap::from_texels(Path::new("test.exr"), width, height, texels).unwrap()
    }

    pub fn luminance(&self, x: u32, y: u32) -> f64 {
        let t = self.texels[(x + y * self.width) as usize];
        0.2126 * f64::from(t[0]) + 0.7152 * f64::from(t[1]) + 0.0722 * f64::from(t[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> EnvironmentMap {
        EnvironmentMap::gray(width, height, f)
    }

    #[test]
    fn bad_texels_are_refused_or_clamped() {
        let path = Path::new("sky.exr");
        let nan =
            EnvironmentMap::from_texels(path, 2, 1, vec![[0.0; 4], [f32::NAN, 0.0, 0.0, 0.0]]);
        let message = nan.unwrap_err().to_string();
        assert!(
            message.contains("sky.exr") && message.contains("(1, 0)"),
            "{message}"
        );
        let negative =
            EnvironmentMap::from_texels(path, 2, 1, vec![[-1.0, 0.5, 0.0, 1.0], [1.0; 4]]).unwrap();
        assert_eq!(negative.texels[0], [0.0, 0.5, 0.0, 0.0]);
        assert_eq!(negative.warnings.len(), 1);
        assert!(map(2, 1, |_, _| 1.0).scaled(f32::INFINITY).is_err());
    }

    #[test]
    fn oversized_maps_are_halved_to_fit() {
        let m = map(10, 5, |x, y| (x + 10 * y) as f32).fit_within(12);
        assert_eq!((m.width, m.height), (3, 2));
        // Texel (0, 0) of the first halving averaged texels 0, 1, 10, 11 (mean 5.5); the
        // second averages four of those; the bottom row of the 5x3 step had one source row.
        assert_eq!(m.texels[0][0], 5.5 + 1.0 + 10.0);
        assert!(
            m.warnings.iter().any(|w| w.contains("3x2")),
            "{:?}",
            m.warnings
        );
        assert!(map(4, 2, |_, _| 1.0).fit_within(8).warnings.is_empty());
    }

    #[test]
    fn unknown_formats_and_missing_files_are_clear_errors() {
        let png = EnvironmentMap::load(Path::new("sky.png")).unwrap_err();
        assert!(png.to_string().contains(".exr or .hdr"), "{png}");
        for path in ["/nonexistent/sky.hdr", "/nonexistent/sky.exr"] {
            let missing = EnvironmentMap::load(Path::new(path))
                .unwrap_err()
                .to_string();
            // The path and the verb once each, then the cause.
            assert!(missing.starts_with(path), "{missing}");
            assert_eq!(missing.matches(path).count(), 1, "{missing}");
            assert_eq!(missing.matches("cannot read").count(), 1, "{missing}");
            assert!(missing.contains("No such file or directory"), "{missing}");
        }
    }
}
