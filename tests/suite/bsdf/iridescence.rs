//! KHR_materials_iridescence: the thin-film Fresnel of iridescence.wgsl against a direct
//! evaluation of the extension's thin-film formula, and the filmed material in the BSDF. Its
//! cases join the chi-square test (chi_square.rs); here: the Fresnel against the thin-film
//! series integrated over wavenumber by quadrature at several angles, thicknesses and bases,
//! its thick-film limit (the incoherent sum of the film's reflections), samples against eval,
//! the white furnace of filmed materials, and filmed glass reflecting the film's colours.

use super::consistency::{check_samples_against_eval, half_vector_conditioning};
use super::quadrature::integrate_hemisphere;
use super::{material, mean_weight, Case, Kernel, Lobe};
use bounce::gpu_types::PbrParams;
use std::f64::consts::PI;

/// Schlick's approximation from f0 to 1.
fn schlick(f0: f64, c: f64) -> f64 {
    f0 + (1.0 - f0) * (1.0 - c).clamp(0.0, 1.0).powi(5)
}

fn f0_between(a: f64, b: f64) -> f64 {
    ((a - b) / (a + b)).powi(2)
}

/// The film's terms as the extension defines them, for one base channel: (C0, C1, C2, the
/// optical path difference in nanometres, the phase), or None for total internal reflection.
fn film_terms(cos1: f64, film_ior: f64, thickness: f64, base_f0: f64) -> Option<[f64; 5]> {
    // The film fades into the outside below 30 nm, as iridescence.wgsl has it.
    let t = (thickness / 30.0).clamp(0.0, 1.0);
    let fade = t * t * (3.0 - 2.0 * t);
    let film = 1.0 + (film_ior - 1.0) * fade;
    let cos2_squared = 1.0 - (1.0 / film).powi(2) * (1.0 - cos1 * cos1);
    if cos2_squared <= 0.0 {
        return None;
    }
    let cos2 = cos2_squared.sqrt();
    let r12 = schlick(f0_between(film, 1.0), cos1);
    let t121 = 1.0 - r12;
    let phi21 = PI - if film < 1.0 { PI } else { 0.0 };
    let s = base_f0.clamp(0.0, 0.9999).sqrt();
    let base_ior = (1.0 + s) / (1.0 - s);
    let r23 = schlick(f0_between(base_ior, film), cos2);
    let phi23 = if base_ior < film { PI } else { 0.0 };
    let r123_squared = (r12 * r23).clamp(1e-5, 0.9999);
    let r123 = r123_squared.sqrt();
    let rs = t121 * t121 * r23 / (1.0 - r123_squared);
    let c1 = (rs - t121) * r123;
    Some([
        r12 + rs,
        c1,
        c1 * r123,
        2.0 * film * thickness * cos2,
        phi21 + phi23,
    ])
}

/// The colour matching functions' fits as functions of wavenumber nu (1/m): per X, Y, Z, and
/// X's blue lobe, (amplitude, mean, variance) of the extension's Gaussians; in wavenumber
/// each is (amplitude / sqrt 2) exp(-(nu - mean)^2 / (4 variance)), whose Fourier transform is
/// the extension's amplitude sqrt(2 pi variance) exp(-phase^2 variance).
const FITS: [(usize, f64, f64, f64); 4] = [
    (0, 5.4856e-13, 1.6810e6, 4.3278e9),
    (1, 4.4201e-13, 1.7953e6, 9.3046e9),
    (2, 5.2481e-13, 2.2084e6, 6.6121e9),
    (0, 9.7470e-14, 2.2399e6, 4.5282e9),
];
const NORM: f64 = 1.0685e-7;
const XYZ_TO_REC709: [[f64; 3]; 3] = [
    [3.2404542, -1.5371385, -0.4985314],
    [-0.9692660, 1.8760108, 0.0415560],
    [0.0556434, -0.2040259, 1.0572252],
];

/// The RGB response to the spectrum cos(2 pi opd nu + shift_c) (shift per XYZ component, as
/// the extension applies it), integrated over wavenumber by Simpson's rule.
fn sensitivity_by_quadrature(opd_nm: f64, shift: [f64; 3]) -> [f64; 3] {
    let (lo, hi, n) = (0.2e6, 4.5e6, 20_000);
    let step = (hi - lo) / f64::from(n);
    let mut xyz = [0.0; 3];
    for k in 0..=n {
        let nu = lo + step * f64::from(k);
        let weight = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        for &(c, amplitude, mean, variance) in &FITS {
            let s = amplitude / 2f64.sqrt() * (-(nu - mean).powi(2) / (4.0 * variance)).exp();
            let spectrum = (2.0 * PI * opd_nm * 1e-9 * nu + shift[c]).cos();
            xyz[c] += weight * s * spectrum;
        }
    }
    let xyz = xyz.map(|v| v * step / 3.0 / NORM);
    std::array::from_fn(|r| (0..3).map(|c| XYZ_TO_REC709[r][c] * xyz[c]).sum())
}

/// The extension's thin-film Fresnel with its spectral integrals done by quadrature.
fn film_reference(cos1: f64, film_ior: f64, thickness: f64, base_f0: [f64; 3]) -> [f64; 3] {
    let terms: Vec<Option<[f64; 5]>> = base_f0
        .iter()
        .map(|f0| film_terms(cos1, film_ior, thickness, *f0))
        .collect();
    if terms.iter().any(Option::is_none) {
        return [1.0; 3];
    }
    let terms: Vec<[f64; 5]> = terms.into_iter().flatten().collect();
    let mut out: [f64; 3] = std::array::from_fn(|c| terms[c][0]);
    for m in 1..=2 {
        let order = f64::from(m as u32);
        // The optical path difference is the same in every channel; the phase is not.
        let shift = std::array::from_fn(|c| order * terms[c][4]);
        let s = sensitivity_by_quadrature(order * terms[0][3], shift);
        for c in 0..3 {
            out[c] += terms[c][m] * 2.0 * s[c];
        }
    }
    out.map(|v| v.max(0.0))
}

#[test]
fn the_thin_film_fresnel_is_the_extensions_series_integrated_over_wavelength() {
    let mut queries = Vec::new();
    for cos in [1.0f32, 0.8, 0.5, 0.2] {
        for (ior, thickness) in [(1.3f32, 250.0f32), (1.3, 400.0), (1.8, 120.0), (1.2, 700.0)] {
            // A dielectric (f0 0.04), a coloured metal, and a base less dense than the film.
            for f0 in [[0.04f32; 3], [0.95, 0.64, 0.54], [0.01, 0.01, 0.01]] {
                queries.push((cos, ior, thickness, f0));
            }
        }
    }
    let got = Kernel::new().iridescence(&queries);
    let mut worst = 0.0f64;
    for (q, g) in queries.iter().zip(&got) {
        let want = film_reference(
            f64::from(q.0),
            f64::from(q.1),
            f64::from(q.2),
            q.3.map(f64::from),
        );
        for c in 0..3 {
            let error = (f64::from(g[c]) - want[c]).abs();
            worst = worst.max(error);
            assert!(
                error < 2e-4,
                "cos {} film ior {} thickness {} f0 {:?}: {g:?}, by quadrature {want:?}",
                q.0,
                q.1,
                q.2,
                q.3
            );
        }
    }
    // The film colours the reflection: the channels part from each other.
    let spread = got
        .iter()
        .map(|g| g[0].max(g[1]).max(g[2]) - g[0].min(g[1]).min(g[2]))
        .fold(0.0f32, f32::max);
    assert!(spread > 0.1, "no colour: largest channel spread {spread}");
    println!(
        "{} thin-film Fresnel values: largest difference from quadrature {worst:.2e}",
        got.len()
    );
}

#[test]
fn a_thick_film_reflects_the_incoherent_sum_and_the_critical_angle_everything() {
    // Far thicker than light's coherence: the harmonics vanish and what is left is the sum of
    // the film's reflections without interference, R12 + T121^2 R23 / (1 - R12 R23).
    let f0 = [0.04f32, 0.3, 0.9];
    let queries: Vec<_> = [1.0f32, 0.6, 0.3]
        .iter()
        .map(|&c| (c, 1.4f32, 50_000.0f32, f0))
        .collect();
    let got = Kernel::new().iridescence(&queries);
    for (q, g) in queries.iter().zip(&got) {
        for c in 0..3 {
            let cos1 = f64::from(q.0);
            let film = 1.4;
            let cos2 = (1.0 - (1.0 - cos1 * cos1) / (film * film)).sqrt();
            let r12 = schlick(f0_between(film, 1.0), cos1);
            let s = f64::from(f0[c]).sqrt();
            let r23 = schlick(f0_between((1.0 + s) / (1.0 - s), film), cos2);
            let incoherent = r12 + (1.0 - r12).powi(2) * r23 / (1.0 - r12 * r23);
            assert!(
                (f64::from(g[c]) - incoherent).abs() < 1e-5,
                "cos {cos1} f0 {}: {} against {incoherent}",
                f0[c],
                g[c]
            );
        }
    }
    // At grazing incidence the film's top interface reflects almost everything.
    let grazing = Kernel::new().iridescence(&[(1e-4, 1.3, 300.0, [0.04; 3])]);
    assert!(grazing[0].iter().all(|v| *v > 0.99), "{grazing:?}");
}

/// A filmed material: `base` metal or dielectric with a film of index 1.3 at full strength.
fn filmed(base: PbrParams, thickness: f32) -> PbrParams {
    filmed_with(base, 1.3, thickness)
}

fn filmed_with(base: PbrParams, ior: f32, thickness: f32) -> PbrParams {
    PbrParams {
        iridescence: 1.0,
        iridescence_ior: ior,
        iridescence_thickness: thickness,
        ..base
    }
}

/// The chi-square cases: a filmed metal and dielectric at two roughnesses.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for roughness in [0.2, 0.6] {
        for cos_o in [0.3, 0.9] {
            let mut metal = material(0.0, 1.0, roughness, 1.5);
            metal.base_color = [0.9, 0.7, 0.5];
            cases.push(Case::new(Lobe::Pbr, filmed(metal, 350.0), cos_o));
            let mut dielectric = material(0.0, 0.0, roughness, 1.5);
            dielectric.base_color = [0.2, 0.4, 0.6];
            cases.push(Case::new(Lobe::Pbr, filmed(dielectric, 500.0), cos_o));
        }
    }
    cases
}

#[test]
fn filmed_samples_carry_the_pdf_and_weight_of_their_direction() {
    let mut cases = cases();
    let specification: Vec<Case> = cases
        .iter()
        .map(|c| {
            let mut c = *c;
            c.material.energy_compensation = 0;
            c
        })
        .collect();
    cases.extend(specification);
    check_samples_against_eval(&Kernel::new(), &cases, 73, false, |case, wi| {
        1e-4 + half_vector_conditioning(case, case.wo, wi)
    });
}

/// The most a white filmed material may reflect (see below).
const GAIN_BOUND: f64 = 1.06;

#[test]
fn white_filmed_materials_keep_their_energy() {
    // White metal and white dielectric under the film: the metal's F may exceed its bare F
    // (that is the film), never 1; the dielectric's diffuse base gives up what the film
    // reflects more, by the largest channel and per microfacet, an approximation. Albedo by
    // quadrature of f cos, per channel, measured: films of index 1.3 0.889 .. 1.019, dense
    // ones (2.4) 0.641 .. 1.051 (smooth, at grazing and normal views), metals 1.000 +- 0.001.
    // Without the coupling's film factor the dense films gain up to 34%.
    let mut cases = Vec::new();
    for roughness in [0.1f32, 0.5, 1.0] {
        for cos_o in [0.2f32, 0.6, 1.0] {
            for metallic in [0.0, 1.0] {
                // A film less dense than a dielectric base reflects less than the bare layer;
                // a dense one (titanium dioxide, 2.4) much more.
                for (ior, thickness) in [(1.3, 200.0), (1.3, 450.0), (2.4, 150.0), (2.4, 300.0)] {
                    let base = material(1.0, metallic, roughness, 1.5);
                    cases.push(Case::new(
                        Lobe::Pbr,
                        filmed_with(base, ior, thickness),
                        cos_o,
                    ));
                }
            }
        }
    }
    let kernel = Kernel::new();
    let mut worst = (0.0f64, 2.0f64);
    let mut failures = Vec::new();
    for (case, albedo) in cases.iter().zip(integrate_hemisphere(&kernel, &cases)) {
        for (c, a) in albedo[..3].iter().enumerate() {
            worst = (worst.0.max(*a), worst.1.min(*a));
            if *a > GAIN_BOUND {
                failures.push(format!("{}: channel {c} albedo {a:.4}", case.describe()));
            }
        }
    }
    println!(
        "white filmed albedo over {} cases: {:.4} .. {:.4}",
        cases.len(),
        worst.1,
        worst.0
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Glass under a film, seen from outside: a rough thin wall and a rough interface into a
/// volume, tinted; the chi-square test's sphere cases.
pub fn sphere_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (thin, cos_o) in [(true, 0.4), (true, 0.9), (false, 0.3), (false, 0.8)] {
        let mut glass = material(0.0, 0.0, 0.3, 1.5);
        glass.base_color = [0.9, 0.8, 0.6];
        glass.transmission = 1.0;
        glass.thin_walled = u32::from(thin);
        glass.eta = 1.5;
        cases.push(Case::new(Lobe::Pbr, filmed_with(glass, 1.8, 400.0), cos_o));
    }
    cases
}

#[test]
fn filmed_glass_samples_carry_the_pdf_and_weight_of_their_direction() {
    let cases = sphere_cases();
    let below = check_samples_against_eval(&Kernel::new(), &cases, 79, true, |case, wi| {
        1e-4 + super::transmission::refraction_conditioning(case, wi)
    });
    for (case, n) in cases.iter().zip(&below) {
        assert!(*n > 0, "{}: nothing transmitted", case.describe());
    }
}

#[test]
fn smooth_filmed_glass_reflects_the_films_colours_and_transmits_what_they_leave() {
    // A smooth white thin wall under a film at full strength: its reflection is the film's
    // reflectance F' at wo.z, per channel, and its transmission 1 - max(F'), so it never
    // gains energy; Monte Carlo over the BSDF's own samples (their weights G2 / G1 ~ 1).
    let (ior, thickness) = (1.8f32, 400.0f32);
    let mut cases = Vec::new();
    for cos_o in [0.3f32, 0.6, 0.95] {
        let mut glass = material(1.0, 0.0, 0.0, 1.5);
        glass.transmission = 1.0;
        glass.thin_walled = 1;
        cases.push(Case::new(
            Lobe::Pbr,
            filmed_with(glass, ior, thickness),
            cos_o,
        ));
    }
    let kernel = Kernel::new();
    let film: Vec<_> = cases
        .iter()
        .map(|c| (c.wo[2], ior, thickness, [0.04f32; 3]))
        .collect();
    let film = kernel.iridescence(&film);
    for ((case, samples), film) in cases
        .iter()
        .zip(kernel.sample(&cases, 1 << 15, 83))
        .zip(&film)
    {
        let largest = f64::from(film[0].max(film[1]).max(film[2]));
        let side = |c: usize, below: bool| mean_weight(&samples, c, |s| (s.wi[2] < 0.0) == below);
        for (c, reflectance) in film.iter().enumerate() {
            let what = format!("{} channel {c}", case.describe());
            // 4 standard errors, and what the narrowest lobe's spread of facets moves F' by.
            let (up, error) = side(c, false);
            assert!(
                (up - f64::from(*reflectance)).abs() < 4.0 * error + 1e-3,
                "{what}: reflects {up:.5} +- {error:.5}, the film {reflectance}"
            );
            let (down, error) = side(c, true);
            assert!(
                (down - (1.0 - largest)).abs() < 4.0 * error + 1e-3,
                "{what}: transmits {down:.5} +- {error:.5}, expected {:.5}",
                1.0 - largest
            );
        }
    }
}
