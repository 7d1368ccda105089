//! The sRGB transfer function and 8-bit quantisation for display-referred output.

/// Encodes a display-linear value with the sRGB transfer function of
/// IEC 61966-2-1:1999 (section 5.2): `12.92 x` up to 0.0031308, above it
/// `1.055 x^(1/2.4) - 0.055`.
///
/// NaN encodes as 0; negative values stay on the linear segment (so stay negative)
/// and are clipped when the PNG writer quantises to 8 bits.
pub fn linear_to_srgb(x: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// An encoded value in [0, 1] to 8 bits: scale by 255, round half up, clamp.
/// NaN becomes 0.
pub(super) fn quantize_u8(encoded: f32) -> u8 {
    let scaled = (encoded * 255.0 + 0.5).floor();
    // `as` saturates and maps NaN to 0, which is exactly the clamp wanted here.
    scaled.clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_function_at_reference_points() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        // At the breakpoint both segments give 0.0404500 (IEC 61966-2-1 chooses the
        // constants so the curve is continuous there); f32 rounding stays below 1e-6.
        let linear_segment = 12.92 * 0.003_130_8_f64;
        let power_segment = 1.055 * 0.003_130_8_f64.powf(1.0 / 2.4) - 0.055;
        assert!((linear_segment - power_segment).abs() < 1e-6);
        assert!((f64::from(linear_to_srgb(0.003_130_8)) - linear_segment).abs() < 1e-6);
        // 1.055 * 0.5^(1/2.4) - 0.055 = 0.735356...
        let half = 1.055 * 0.5_f64.powf(1.0 / 2.4) - 0.055;
        assert!((half - 0.735_356).abs() < 1e-6);
        assert!((f64::from(linear_to_srgb(0.5)) - half).abs() < 1e-6);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn transfer_function_is_monotone_and_nan_safe() {
        let mut previous = linear_to_srgb(0.0);
        for i in 1..=10_000 {
            let value = linear_to_srgb(i as f32 / 10_000.0);
            assert!(value >= previous, "not monotone at {i}");
            previous = value;
        }
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        assert!(linear_to_srgb(-1.0) < 0.0);
    }

    #[test]
    fn quantisation_rounds_half_up_and_clamps() {
        assert_eq!(quantize_u8(0.0), 0);
        assert_eq!(quantize_u8(1.0), 255);
        // 0.5 * 255 = 127.5 rounds up to 128; just below it rounds down.
        assert_eq!(quantize_u8(0.5), 128);
        assert_eq!(quantize_u8(127.49 / 255.0), 127);
        assert_eq!(quantize_u8(-0.3), 0);
        assert_eq!(quantize_u8(7.0), 255);
        assert_eq!(quantize_u8(f32::NAN), 0);
        assert_eq!(quantize_u8(f32::INFINITY), 255);
    }
}
