//! The sRGB electro-optical transfer function (IEC 61966-2-1:1999 §5.2) for 8-bit texels:
//! `c / 12.92` up to 0.04045, above it `((c + 0.055) / 1.055)^2.4`. The kernel evaluates the
//! same formula; the table serves the host's sampling and filtering.

use std::sync::OnceLock;

/// Decodes one sRGB-encoded value in [0, 1] to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The linear value of every 8-bit sRGB code.
pub fn srgb_to_linear_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_the_standard_at_reference_codes() {
        let table = srgb_to_linear_table();
        assert_eq!(table[0], 0.0);
        assert_eq!(table[255], 1.0);
        // Code 10 (0.0392) is on the linear segment: 10 / 255 / 12.92.
        assert!((f64::from(table[10]) - 10.0 / 255.0 / 12.92).abs() < 1e-9);
        // Code 128: ((128/255 + 0.055) / 1.055)^2.4 = 0.2158605...
        let mid = ((128.0_f64 / 255.0 + 0.055) / 1.055).powf(2.4);
        assert!((f64::from(table[128]) - mid).abs() < 1e-6);
        assert!((mid - 0.215_860_5).abs() < 1e-6);
        // Monotone, and the two segments meet at 0.04045 (code 10.3).
        assert!(table.windows(2).all(|w| w[0] < w[1]));
        let below = 0.040_45_f64 / 12.92;
        let above = ((0.040_45_f64 + 0.055) / 1.055).powf(2.4);
        assert!((below - above).abs() < 1e-7);
    }

    #[test]
    fn decoding_inverts_the_encoding() {
        // The inverse function of the standard: 12.92 x up to 0.0031308, else
        // 1.055 x^(1/2.4) - 0.055.
        let encode = |x: f64| {
            if x <= 0.003_130_8 {
                12.92 * x
            } else {
                1.055 * x.powf(1.0 / 2.4) - 0.055
            }
        };
        for (i, linear) in srgb_to_linear_table().iter().enumerate() {
            let encoded = encode(f64::from(*linear));
            assert!((encoded - i as f64 / 255.0).abs() < 1e-6, "code {i}");
        }
    }
}
