//! The AgX tone mapper (Troy Sobotka's AgX, the "AgX" view transform of Blender 4), in closed form.
//!
//! AgX compresses scene-linear Rec.709 light into a display image in four steps:
//! 1. **Inset**: a matrix that pulls the primaries slightly towards the achromatic
//!    axis, so that very bright saturated colours bleach towards white instead of
//!    clipping to a pure primary.
//! 2. **Log encoding**: each channel becomes `log2(x)` clamped to
//!    [`MIN_EV`, `MAX_EV`] and normalised to [0, 1]. The range spans 16.5 stops,
//!    with scene mid gray 0.18 (= 2^-2.47393) exactly 10 stops above the bottom.
//! 3. **Sigmoid**: the "AgX Base" contrast curve on the normalised log value. Its
//!    output is encoded for a display with a pure 2.2 power EOTF.
//! 4. **Outset**: the inverse of the inset matrix, restoring the primaries.
//!
//! Sources of the constants:
//! - `MIN_EV`, `MAX_EV` and the matrices: T. Sobotka, AgX (github.com/sobotka/AgX,
//!   and the SB2383 configuration generator it is built with), in the Rec.709 form
//!   published by B. Wrensch, "Minimal AgX Implementation", iolite engine blog,
//!   2023 (iolite-engine.com/blog_posts/minimal_agx_implementation). The outset is
//!   the inverse of the inset to the printed precision (checked in the tests).
//! - The sigmoid: Wrensch's 6th-order polynomial least-squares fit (same article) to
//!   the AgX Base contrast LUT of Sobotka's configuration; its reported mean squared
//!   error is 3.7e-6 on [0, 1].
//!
//! Blender 4 ships the same design as a colour-management configuration (Rec.2020
//! working matrices and a LUT for the curve); this closed form in Rec.709 matches it
//! closely but not bit for bit.
//!
//! Step 5 here, not part of the AgX curve itself: the sigmoid output is display
//! *encoded* (2.2 power), and the PNG writer applies the sRGB transfer function
//! afterwards, so the result is decoded with `x^2.2` to display-linear light. The
//! sRGB curve and a 2.2 power differ only in the deepest shadows.

/// Lower end of the log2 range, in stops relative to scene-linear 1.0.
const MIN_EV: f32 = -12.473_93;
/// Upper end of the log2 range (about 4 stops above 1.0, 6.5 stops above mid gray).
const MAX_EV: f32 = 4.026_069;
/// Floor for the log so that black and negative inset values map to `MIN_EV`.
const LOG_FLOOR: f32 = 1e-10;
/// Exponent of the display EOTF the AgX Base curve is encoded for.
const DISPLAY_GAMMA: f32 = 2.2;

/// Inset matrix as published (15 significant digits; printed there column-major, as a
/// GLSL `mat3`, written here row by row), rows = output channels (R, G, B) in linear Rec.709. Each row sums to 1 within 1.4e-4, so grays stay (almost exactly) neutral.
const INSET_F64: [[f64; 3]; 3] = [
    [0.842479062253094, 0.0784335999999992, 0.0792237451477643],
    [0.0423282422610123, 0.878468636469772, 0.0791661274605434],
    [0.0423756549057051, 0.0784336, 0.879142973793104],
];

/// Outset matrix as published: the inverse of [`INSET_F64`] to ~3e-15.
const OUTSET_F64: [[f64; 3]; 3] = [
    [1.19687900512017, -0.0980208811401368, -0.0990297440797205],
    [-0.0528968517574562, 1.15190312990417, -0.0989611768448433],
    [-0.0529716355144438, -0.0980434501171241, 1.15107367264116],
];

const INSET: [[f32; 3]; 3] = to_f32(INSET_F64);
const OUTSET: [[f32; 3]; 3] = to_f32(OUTSET_F64);

/// Rounds a published matrix to the `f32` the per-pixel code uses.
const fn to_f32(m: [[f64; 3]; 3]) -> [[f32; 3]; 3] {
    let mut out = [[0.0_f32; 3]; 3];
    let mut i = 0;
    while i < 3 {
        let mut j = 0;
        while j < 3 {
            out[i][j] = m[i][j] as f32;
            j += 1;
        }
        i += 1;
    }
    out
}

/// Coefficients of the sigmoid polynomial, constant term first:
/// `-0.00232 + 0.1191 t + 0.4298 t² - 6.868 t³ + 31.96 t⁴ - 40.14 t⁵ + 15.5 t⁶`.
const SIGMOID: [f32; 7] = [-0.002_32, 0.1191, 0.4298, -6.868, 31.96, -40.14, 15.5];

/// AgX of a non-negative, finite scene-linear Rec.709 colour; returns display-linear RGB in [0, 1].
pub(super) fn agx(rgb: [f32; 3]) -> [f32; 3] {
    let inset = mat_vec(&INSET, rgb);
    let curved = inset.map(|c| sigmoid(log_encode(c)));
    mat_vec(&OUTSET, curved).map(|c| c.clamp(0.0, 1.0).powf(DISPLAY_GAMMA))
}

/// Step 2: `log2` clamped to [`MIN_EV`, `MAX_EV`], mapped linearly onto [0, 1].
fn log_encode(x: f32) -> f32 {
    let ev = x.max(LOG_FLOOR).log2().clamp(MIN_EV, MAX_EV);
    (ev - MIN_EV) / (MAX_EV - MIN_EV)
}

/// Step 3: the polynomial sigmoid, evaluated by Horner's rule.
fn sigmoid(t: f32) -> f32 {
    SIGMOID.iter().rev().fold(0.0, |acc, &c| acc * t + c)
}

fn mat_vec(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    m.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent f64 evaluation of the same pipeline: matrices applied column by
    /// column, the polynomial summed term by term with `powi`, the log range written
    /// out. It shares only the printed constants with the code under test.
    fn agx_reference(rgb: [f64; 3]) -> [f64; 3] {
        let (min_ev, max_ev) = (-12.47393_f64, 4.026069_f64);
        let poly = [-0.00232, 0.1191, 0.4298, -6.868, 31.96, -40.14, 15.5];
        let apply = |m: &[[f64; 3]; 3], v: [f64; 3]| {
            let mut out = [0.0_f64; 3];
            for (col, &value) in v.iter().enumerate() {
                for (row, slot) in out.iter_mut().enumerate() {
                    *slot += m[row][col] * value;
                }
            }
            out
        };
        let inset = apply(&INSET_F64, rgb);
        let curved = inset.map(|c| {
            let ev = c.max(1e-10).log2().clamp(min_ev, max_ev);
            let t = (ev - min_ev) / (max_ev - min_ev);
            poly.iter()
                .enumerate()
                .map(|(k, a)| a * t.powi(k as i32))
                .sum::<f64>()
        });
        apply(&OUTSET_F64, curved).map(|c| c.clamp(0.0, 1.0).powf(2.2))
    }

    #[test]
    fn outset_is_the_inverse_of_inset() {
        for i in 0..3 {
            for j in 0..3 {
                let identity = if i == j { 1.0 } else { 0.0 };
                // As published (15 digits) the product is the identity to ~1e-14.
                let exact: f64 = (0..3).map(|k| OUTSET_F64[i][k] * INSET_F64[k][j]).sum();
                assert!((exact - identity).abs() < 1e-13, "({i},{j}) = {exact}");
                // Rounded to f32 (relative error 6e-8 per entry, entries up to 1.2) still
                // within 1e-6, so the round trip through both matrices keeps grays neutral.
                let rounded: f64 = (0..3)
                    .map(|k| f64::from(OUTSET[i][k]) * f64::from(INSET[k][j]))
                    .sum();
                assert!((rounded - identity).abs() < 1e-6, "({i},{j}) = {rounded}");
            }
        }
    }

    #[test]
    fn mid_gray_lands_where_the_constants_put_it() {
        // 0.18 = 2^-2.47393 is 10 stops above MIN_EV of a 16.5-stop range: t = 10/16.5.
        let t = log_encode(0.18);
        assert!((f64::from(t) - 10.0 / 16.5).abs() < 1e-5, "{t}");
        // Polynomial at 10/16.5 evaluated in f64 term by term: 0.496731 (6 digits);
        // the f32 Horner evaluation is within 1e-6 of it (terms up to 3.3 at ulp 2.4e-7).
        let s = sigmoid(10.0 / 16.5);
        assert!((s - 0.496_731).abs() < 2e-6, "{s}");
        // So display-linear mid gray is about 0.4967^2.2 = 0.2146 (the inset and outset
        // rows sum to 1 within 1.4e-4): a bit brighter than the scene's 0.18, about sRGB
        // code 128.
        let out = agx([0.18; 3]);
        for c in out {
            assert!((0.205..0.225).contains(&c), "{out:?}");
        }
        let reference = agx_reference([0.18; 3]);
        for (c, r) in out.iter().zip(reference) {
            assert!((f64::from(*c) - r).abs() < 1e-5, "{out:?} vs {reference:?}");
        }
    }

    #[test]
    fn matches_the_f64_reference_on_colours() {
        // f32 cancellation in the polynomial (terms up to ~40 summing to ~0.5) costs
        // ~1e-6 absolute; the 2.2 power multiplies relative error by 2.2: 1e-5 covers it.
        let samples = [
            [0.0, 0.0, 0.0],
            [1e-4, 2e-3, 5e-2],
            [0.18, 0.18, 0.18],
            [0.8, 0.3, 0.05],
            [1.0, 1.0, 1.0],
            [3.0, 0.5, 0.1],
            [0.02, 4.0, 12.0],
            [50.0, 50.0, 50.0],
            [1e6, 0.0, 1.0],
        ];
        for rgb in samples {
            let out = agx(rgb);
            let reference = agx_reference(rgb.map(f64::from));
            for (c, r) in out.iter().zip(reference) {
                assert!(
                    (f64::from(*c) - r).abs() < 1e-5,
                    "{rgb:?}: {out:?} vs {reference:?}"
                );
            }
        }
    }

    #[test]
    fn gray_ramp_is_monotone_from_near_black_to_near_white() {
        let black = agx([0.0; 3]);
        // The polynomial is -0.00232 at t = 0, clamped to 0 after the outset.
        assert!(black.iter().all(|&c| c < 1e-6), "{black:?}");
        let mut previous = black[1];
        for i in 1..=20_000 {
            // Log-spaced gray ramp from 2^-14 to 2^6, past both ends of the log range.
            let x = (2.0_f32).powf(-14.0 + 20.0 * i as f32 / 20_000.0);
            let y = agx([x; 3])[1];
            assert!(y >= previous, "not monotone at {x}: {y} < {previous}");
            previous = y;
        }
        // At t = 1 the polynomial is 0.99858; after the outset and 2.2 power ~0.996.
        let white = agx([1e3; 3]);
        assert!(white.iter().all(|&c| c > 0.99 && c <= 1.0), "{white:?}");
    }
}
