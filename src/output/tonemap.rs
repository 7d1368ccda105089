//! Tone mapper selection and the exposure → tone map step that turns scene-linear light into display-linear values.

use std::fmt;
use std::str::FromStr;

use super::agx::agx;
use super::neutral::pbr_neutral;

/// The tone mapper applied when writing a display image (PNG).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tonemap {
    /// AgX (Sobotka; Blender 4's default view): smooth highlight roll-off, bright
    /// saturated colours bleach towards white. See the `agx` module.
    Agx,
    /// Khronos PBR Neutral: identity below 0.76 apart from a small black offset,
    /// so base colours reproduce faithfully. See the `neutral` module.
    Neutral,
    /// Clip each channel to [0, 1]; no compression.
    Clamp,
}

impl Tonemap {
    /// Every tone mapper, in the order the help text lists them.
    pub const ALL: [Tonemap; 3] = [Tonemap::Agx, Tonemap::Neutral, Tonemap::Clamp];

    /// The name used on the command line and by `Display`/`FromStr`.
    pub fn name(self) -> &'static str {
        match self {
            Tonemap::Agx => "agx",
            Tonemap::Neutral => "neutral",
            Tonemap::Clamp => "clamp",
        }
    }
}

impl fmt::Display for Tonemap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A tone mapper name that is not one of [`Tonemap::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown tone mapper {name:?}; valid names are agx, neutral, clamp")]
pub struct ParseTonemapError {
    pub name: String,
}

impl FromStr for Tonemap {
    type Err = ParseTonemapError;

    /// Parses `agx`, `neutral` or `clamp`, ignoring ASCII case and surrounding spaces.
    fn from_str(s: &str) -> Result<Tonemap, ParseTonemapError> {
        let wanted = s.trim();
        Tonemap::ALL
            .into_iter()
            .find(|t| t.name().eq_ignore_ascii_case(wanted))
            .ok_or_else(|| ParseTonemapError { name: s.to_owned() })
    }
}

/// How scene-linear pixels become a display image.
#[derive(Clone, Copy, Debug)]
pub struct PngSettings {
    /// Exposure compensation in stops: pixels are scaled by `2^exposure_ev` first.
    pub exposure_ev: f32,
    pub tonemap: Tonemap,
}

impl Default for PngSettings {
    /// No exposure change, AgX.
    fn default() -> PngSettings {
        PngSettings {
            exposure_ev: 0.0,
            tonemap: Tonemap::Agx,
        }
    }
}

/// Inputs are limited to this before tone mapping so that `inf` (and products of
/// huge values inside the mappers) stay finite. Every mapper is saturated far below it.
const MAX_INPUT: f32 = 1e30;

/// Scales `rgb` by `2^exposure_ev`, then applies the tone mapper; the result is
/// display-linear RGB in [0, 1], ready for [`super::linear_to_srgb`].
///
/// NaN channels count as 0, negative channels as 0, `+inf` as a very bright value,
/// so no input yields NaN.
pub fn tonemap_rgb(rgb: [f32; 3], settings: &PngSettings) -> [f32; 3] {
    let scale = settings.exposure_ev.exp2();
    let exposed = rgb.map(|c| sanitize(c * scale));
    let mapped = match settings.tonemap {
        Tonemap::Agx => agx(exposed),
        Tonemap::Neutral => pbr_neutral(exposed),
        Tonemap::Clamp => exposed,
    };
    // The mappers already land in [0, 1]; this guards float rounding at the ends.
    mapped.map(|c| sanitize(c).min(1.0))
}

/// NaN and negatives to 0, the rest capped at [`MAX_INPUT`].
fn sanitize(c: f32) -> f32 {
    if c > 0.0 {
        c.min(MAX_INPUT)
    } else {
        // Also catches NaN, for which every comparison is false.
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(tonemap: Tonemap, exposure_ev: f32) -> PngSettings {
        PngSettings {
            exposure_ev,
            tonemap,
        }
    }

    #[test]
    fn names_round_trip_and_unknown_names_list_the_valid_ones() {
        for t in Tonemap::ALL {
            assert_eq!(t.to_string().parse::<Tonemap>(), Ok(t));
        }
        assert_eq!("AgX".parse::<Tonemap>(), Ok(Tonemap::Agx));
        assert_eq!(" neutral ".parse::<Tonemap>(), Ok(Tonemap::Neutral));
        let error = "aces".parse::<Tonemap>().unwrap_err().to_string();
        assert!(error.contains("\"aces\""), "{error}");
        for t in Tonemap::ALL {
            assert!(error.contains(t.name()), "{error}");
        }
    }

    #[test]
    fn default_is_agx_at_zero_ev() {
        let d = PngSettings::default();
        assert_eq!((d.exposure_ev, d.tonemap), (0.0, Tonemap::Agx));
    }

    #[test]
    fn clamp_is_identity_on_the_unit_interval() {
        let s = settings(Tonemap::Clamp, 0.0);
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            assert_eq!(tonemap_rgb([x, 1.0 - x, x * x], &s), [x, 1.0 - x, x * x]);
        }
        assert_eq!(tonemap_rgb([-0.5, 1.5, 7.0], &s), [0.0, 1.0, 1.0]);
    }

    #[test]
    fn plus_one_ev_equals_doubling_the_input() {
        // 2^1 is exact and doubling an f32 is exact, so the results are identical.
        let colours = [
            [0.01, 0.02, 0.03],
            [0.18, 0.18, 0.18],
            [0.7, 0.2, 0.05],
            [3.0, 5.0, 9.0],
        ];
        for t in Tonemap::ALL {
            for c in colours {
                let exposed = tonemap_rgb(c, &settings(t, 1.0));
                let doubled = tonemap_rgb(c.map(|x| 2.0 * x), &settings(t, 0.0));
                assert_eq!(exposed, doubled, "{t} {c:?}");
            }
            // And -1 EV undoes it.
            let c = [0.4, 0.3, 0.2];
            assert_eq!(
                tonemap_rgb(c.map(|x| 2.0 * x), &settings(t, -1.0)),
                tonemap_rgb(c, &settings(t, 0.0))
            );
        }
    }

    #[test]
    fn nan_negative_and_infinite_inputs_give_finite_unit_output() {
        for t in Tonemap::ALL {
            let s = settings(t, 0.0);
            let odd = [
                [f32::NAN, 0.5, 0.5],
                [-1.0, -0.0, f32::NEG_INFINITY],
                [f32::INFINITY, 0.2, f32::NAN],
                [f32::MAX, f32::MAX, f32::MAX],
            ];
            for c in odd {
                let out = tonemap_rgb(c, &s);
                assert!(
                    out.iter().all(|v| (0.0..=1.0).contains(v)),
                    "{t} {c:?} -> {out:?}"
                );
            }
            // NaN is treated exactly as 0.
            assert_eq!(
                tonemap_rgb([f32::NAN, 0.5, 0.25], &s),
                tonemap_rgb([0.0, 0.5, 0.25], &s)
            );
            // Even an absurd exposure stays finite.
            let out = tonemap_rgb([1.0; 3], &settings(t, 500.0));
            assert!(out.iter().all(|v| (0.0..=1.0).contains(v)), "{t} {out:?}");
        }
    }

    #[test]
    fn every_mapper_is_monotone_on_gray_and_saturates() {
        for t in Tonemap::ALL {
            let s = settings(t, 0.0);
            let mut previous = tonemap_rgb([0.0; 3], &s)[0];
            assert!(previous < 1e-6, "{t}: black -> {previous}");
            for i in 1..=4000 {
                let x = (i as f32 / 4000.0).powi(3) * 100.0;
                let y = tonemap_rgb([x; 3], &s)[0];
                assert!(y >= previous, "{t} not monotone at {x}");
                previous = y;
            }
            assert!(tonemap_rgb([1e5; 3], &s)[0] > 0.99, "{t}");
        }
    }
}
