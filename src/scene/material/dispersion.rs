//! KHR_materials_dispersion: the index of refraction per colour channel.
//!
//! The extension gives the index at wavelength λ by the first two terms of Cauchy's equation,
//! n(λ) = A + B / λ², fitted so that n at the Fraunhofer d line (587.56 nm) is the material's
//! ior (KHR_materials_ior) and n_F − n_C = (n_d − 1) / V_d between the F (486.13 nm) and
//! C (656.27 nm) lines, with V_d = 20 / dispersion; indices below 1 are raised to 1.
//!
//! bounce renders in RGB, so each channel takes one wavelength: red the C line, green the d
//! line (the material's own ior), blue the F line, the wavelengths the Abbe number is defined
//! by. A path that meets a dispersive volume follows one channel from there on
//! (shaders/lib/path.wgsl).

/// The wavelengths (nm) of the red, green and blue channels: Fraunhofer's C, d and F lines.
pub const CHANNEL_WAVELENGTHS: [f64; 3] = [656.27, 587.56, 486.13];

/// The index of refraction of the red, green and blue channels of a material of index `ior`
/// at the d line and KHR_materials_dispersion `dispersion`; `None` where the material does not
/// disperse (a dispersion of 0, or an index of at most 1, where the extension's formula gives
/// every wavelength the index 1 or the material's own).
pub fn channel_iors(ior: f32, dispersion: f32) -> Option<[f32; 3]> {
    if !(dispersion > 0.0 && ior > 1.0 && dispersion.is_finite() && ior.is_finite()) {
        return None;
    }
    let [c, d, f] = CHANNEL_WAVELENGTHS;
    let n_d = f64::from(ior);
    let abbe = 20.0 / f64::from(dispersion);
    // B from n_F − n_C = B (1/λ_F² − 1/λ_C²); A puts n(λ_d) at n_d.
    let b = (n_d - 1.0) / (abbe * (f.powi(-2) - c.powi(-2)));
    let index = |lambda: f64| (n_d + b * (lambda.powi(-2) - d.powi(-2))).max(1.0) as f32;
    Some(CHANNEL_WAVELENGTHS.map(index))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn green_keeps_the_ior_and_red_and_blue_span_the_abbe_number() {
        for (ior, dispersion) in [(1.5, 0.33), (1.33, 1.0), (2.42, 5.0), (1.76, 0.02)] {
            let [r, g, b] = channel_iors(ior, dispersion).unwrap();
            assert_eq!(g, ior, "the d line is the material's index");
            assert!(r < g && g < b, "normal dispersion: {r} {g} {b}");
            // n_F − n_C = (n_d − 1) / V_d with V_d = 20 / dispersion, to the indices' rounding.
            let spread = f64::from(b) - f64::from(r);
            let expected = (f64::from(ior) - 1.0) * f64::from(dispersion) / 20.0;
            assert!(
                (spread - expected).abs() < 2.0 * f64::from(f32::EPSILON) * f64::from(b),
                "ior {ior} dispersion {dispersion}: n_F - n_C {spread}, expected {expected}"
            );
        }
    }

    #[test]
    fn matches_the_extensions_closed_form() {
        // n(λ) = max(n_d + (n_d − 1) / V_d (523655 / λ² − 1.5168), 1): the extension's
        // constants, rounded from the same wavelengths.
        let (ior, dispersion) = (1.5f64, 2.0f64);
        let iors = channel_iors(ior as f32, dispersion as f32).unwrap();
        for (n, lambda) in iors.iter().zip(CHANNEL_WAVELENGTHS) {
            let spec =
                ior + (ior - 1.0) * dispersion / 20.0 * (523655.0 / (lambda * lambda) - 1.5168);
            assert!(
                (f64::from(*n) - spec).abs() < 1e-5,
                "{lambda} nm: {n} against {spec}"
            );
        }
    }

    #[test]
    fn indices_do_not_fall_below_one() {
        let [r, g, b] = channel_iors(1.01, 200.0).unwrap();
        assert_eq!(r, 1.0, "raised to 1");
        assert!(g == 1.01 && b > g);
    }

    #[test]
    fn no_dispersion_without_a_factor_or_above_an_index_of_one() {
        assert_eq!(channel_iors(1.5, 0.0), None);
        assert_eq!(channel_iors(1.0, 5.0), None, "DispersionTest's ior 1 row");
        assert_eq!(channel_iors(0.0, 1.0), None, "ior 0: a mirror-like f0 of 1");
        assert_eq!(channel_iors(1.5, f32::NAN), None);
        assert_eq!(channel_iors(1.5, f32::INFINITY), None);
    }
}
