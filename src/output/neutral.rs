//! The Khronos PBR Neutral tone mapper.
//!
//! Implements the operator of the Khronos 3D Commerce "PBR Neutral Tone Mapping"
//! specification (Khronos Group, 2024, github.com/KhronosGroup/ToneMapping,
//! `PBR_Neutral/README.md`). Below the compression start it is the identity up to
//! a small black offset, so base colours reproduce exactly under unit lighting;
//! above it the peak channel is compressed towards 1 and the colour is desaturated
//! towards white in proportion to how much the peak was compressed.

/// Linear value where compression starts: 0.8 minus the 0.04 black offset (spec, "startCompression").
const START_COMPRESSION: f32 = 0.8 - 0.04;
/// Strength of the desaturation towards white for compressed highlights (spec, "desaturation").
const DESATURATION: f32 = 0.15;
/// Below this minimum channel value the offset is the quadratic `x - 6.25 x²` (spec, "toe").
const TOE_END: f32 = 0.08;
/// The constant black offset above the toe; `0.08 - 6.25 * 0.08² = 0.04`, so the toe joins it continuously.
const OFFSET: f32 = 0.04;

/// PBR Neutral of a non-negative, finite linear RGB colour; returns display-linear RGB.
///
/// Steps of the spec:
/// 1. `x = min(r, g, b)`; offset = `x - 6.25 x²` if `x < 0.08`, else 0.04; subtract it from every channel.
/// 2. `peak = max(r, g, b)`; if `peak < startCompression` the colour is final.
/// 3. With `d = 1 - startCompression`, `newPeak = 1 - d² / (peak + d - startCompression)`;
///    scale the colour by `newPeak / peak`.
/// 4. `g = 1 - 1 / (desaturation (peak - newPeak) + 1)`; mix the colour towards
///    `(newPeak, newPeak, newPeak)` by `g`.
pub(super) fn pbr_neutral(rgb: [f32; 3]) -> [f32; 3] {
    let x = rgb[0].min(rgb[1]).min(rgb[2]);
    let color = if x < TOE_END {
        // `c - (x - 6.25 x²)` rearranged as `(c - x) + 6.25 x²`: the same value, but
        // without subtracting two nearly equal numbers, which in f32 turns the
        // deepest shadows (x below ~1e-4) into rounding noise and breaks monotonicity.
        let toe = 6.25 * x * x;
        rgb.map(|c| (c - x) + toe)
    } else {
        rgb.map(|c| c - OFFSET)
    };

    let peak = color[0].max(color[1]).max(color[2]);
    if peak < START_COMPRESSION {
        return color;
    }

    let d = 1.0 - START_COMPRESSION;
    let new_peak = 1.0 - d * d / (peak + d - START_COMPRESSION);
    let scale = new_peak / peak;
    let g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    color.map(|c| {
        let compressed = c * scale;
        compressed + (new_peak - compressed) * g
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gray(x: f32) -> f32 {
        let out = pbr_neutral([x, x, x]);
        assert!(
            out[0] == out[1] && out[1] == out[2],
            "gray stays gray: {out:?}"
        );
        out[0]
    }

    #[test]
    fn identity_minus_offset_below_compression() {
        // x = 0.5 is above the toe: 0.5 - 0.04 = 0.46, below 0.76 so uncompressed.
        assert!((gray(0.5) - 0.46).abs() <= 1e-7);
        // x = 0.01 is in the toe: offset = 0.01 - 6.25e-4, result 6.25 x² = 6.25e-4
        // (two f32 roundings: relative error below 2.4e-7).
        assert!(
            (gray(0.01) - 6.25e-4).abs() <= 6.25e-4 * 2.4e-7,
            "{}",
            gray(0.01)
        );
        // Deep in the toe the result is still 6.25 x², not rounding noise.
        assert!(
            (gray(1e-8) / 6.25e-16 - 1.0).abs() < 2.4e-7,
            "{}",
            gray(1e-8)
        );
        // A coloured input above the toe: every channel loses exactly 0.04.
        let out = pbr_neutral([0.3, 0.2, 0.1]);
        for (o, e) in out.iter().zip([0.26, 0.16, 0.06]) {
            assert!((o - e).abs() <= 1e-7, "{out:?}");
        }
        // Coloured input in the toe: the offset comes from the minimum channel 0.02.
        let out = pbr_neutral([0.4, 0.1, 0.02]);
        let offset = 0.02 - 6.25 * 0.02 * 0.02;
        for (o, e) in out.iter().zip([0.4 - offset, 0.1 - offset, 0.02 - offset]) {
            assert!((o - e).abs() <= 1e-7, "{out:?}");
        }
    }

    #[test]
    fn toe_joins_the_linear_part_continuously() {
        let below = gray(TOE_END - 1e-6);
        let at = gray(TOE_END);
        assert!((at - 0.04).abs() < 1e-7);
        assert!((at - below).abs() < 2e-6);
    }

    #[test]
    fn compression_matches_the_formula_by_hand() {
        // Gray 1.0: 0.96 after the offset; d = 0.24;
        // newPeak = 1 - 0.0576 / (0.96 + 0.24 - 0.76) = 1 - 0.0576 / 0.44 = 0.8690909...
        // For gray the desaturation mix leaves the value at newPeak.
        assert!(
            (gray(1.0) - (1.0 - 0.0576 / 0.44)).abs() < 1e-6,
            "{}",
            gray(1.0)
        );
    }

    #[test]
    fn monotone_bounded_and_saturating_on_gray() {
        let mut previous = gray(0.0);
        assert_eq!(previous, 0.0);
        for i in 1..=20_000 {
            // Ramp from 0 to 2^10, denser near black, covering toe, linear and compressed parts.
            let x = (i as f32 / 20_000.0).powi(4) * 1024.0;
            let y = gray(x);
            assert!(y >= previous, "not monotone at x = {x}: {y} < {previous}");
            assert!((0.0..=1.0).contains(&y), "{x} -> {y}");
            previous = y;
        }
        // 1 - 0.0576 / (x + 0.24 - 0.76 - 0.04) -> 1 as x grows.
        assert!(gray(1e4) > 0.9999);
        assert!(gray(1e4) <= 1.0);
    }

    #[test]
    fn saturated_highlights_desaturate_towards_white() {
        let out = pbr_neutral([1e4, 0.0, 0.0]);
        // g = 1 - 1 / (0.15 (peak - newPeak) + 1) ~ 1 - 6.7e-4, so every channel is near newPeak ~ 1.
        for c in out {
            assert!(c > 0.99 && c <= 1.0, "{out:?}");
        }
    }
}
