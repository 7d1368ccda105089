//! KHR_materials_anisotropy's GGX (shaders/lib/anisotropic_ggx.wgsl) through the BSDF test
//! kernel. Its cases join the chi-square and the sample consistency tests (chi_square.rs);
//! here: the lobe is the extension's closed form (evaluated in f64), rotating the direction
//! rotates the lobe, the specification's model stays reciprocal, a vanishing strength tends to
//! the isotropic lobe and strength 0 is it exactly, and the white furnace of an anisotropic
//! metal: single scattering never gains energy, and compensation at the effective roughness
//! (gltf_bsdf.wgsl `pbr_compensation_roughness`) keeps the albedo within `COMPENSATED` of 1
//! (the isotropic lobe's compensation is exact to 2%; this is an approximation).

use bounce::gpu_types::PbrParams;

use super::consistency::half_vector_conditioning;
use super::quadrature::integrate_hemisphere;
use super::{material, Case, Grid, Kernel, Lobe};

/// `m` made anisotropic: `strength` along the direction at `degrees` from local +x.
pub fn anisotropic(mut m: PbrParams, strength: f32, degrees: f32) -> PbrParams {
    let (sin, cos) = degrees.to_radians().sin_cos();
    m.anisotropy = strength;
    m.anisotropy_direction = [cos, sin, 0.0];
    m
}

/// The hemisphere chi-square cases: the conductor at strengths 0.5 and 1 along several
/// directions and roughnesses, and the full opaque material (dielectric and half metal), seen
/// at cos theta_o 0.2 and 0.9.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for cos_o in [0.2, 0.9] {
        for (strength, roughness, degrees) in [
            (0.5, 0.1, 0.0),
            (1.0, 0.3, 60.0),
            (0.5, 0.6, 135.0),
            (1.0, 0.1, 90.0),
        ] {
            let m = anisotropic(material(0.9, 1.0, roughness, 1.5), strength, degrees);
            cases.push(Case::new(Lobe::Conductor, m, cos_o));
        }
        for (metallic, strength, roughness, degrees) in
            [(0.0, 1.0, 0.4, 30.0), (0.5, 0.5, 0.2, 100.0)]
        {
            let mut m = anisotropic(material(0.0, metallic, roughness, 1.5), strength, degrees);
            m.base_color = [0.8, 0.5, 0.2];
            cases.push(Case::new(Lobe::Pbr, m, cos_o));
        }
    }
    cases
}

/// The whole-sphere chi-square cases: the anisotropic glass interface into a volume.
pub fn sphere_cases() -> Vec<Case> {
    [0.2, 0.9]
        .map(|cos_o| {
            let mut m = anisotropic(material(1.0, 0.0, 0.3, 1.5), 0.8, 45.0);
            m.transmission = 1.0;
            m.thin_walled = 0;
            Case::new(Lobe::DielectricBsdf, m, cos_o)
        })
        .to_vec()
}

/// A deterministic direction in the upper hemisphere (a low-discrepancy spiral).
fn direction(k: u32, n: u32, twist: f64) -> [f32; 3] {
    let z = (f64::from(k) + 0.5) / f64::from(n);
    let phi = f64::from(k) * 2.399_963_229_728_653 + twist;
    let r = (1.0 - z * z).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The extension's conductor lobe F D V (f90 = 1) and the visible-normal reflection pdf
/// G1(wo) D / (4 wo.z), in f64 from its formulas.
fn conductor_reference(m: &PbrParams, wo: [f32; 3], wi: [f32; 3]) -> (f64, f64) {
    let o = wo.map(f64::from);
    let i = wi.map(f64::from);
    let r = f64::from(m.roughness);
    let alpha = (r * r).max(1e-3);
    let s = f64::from(m.anisotropy);
    let (at, ab) = (alpha + (1.0 - alpha) * s * s, alpha);
    let t = [
        f64::from(m.anisotropy_direction[0]),
        f64::from(m.anisotropy_direction[1]),
        0.0,
    ];
    let b = [-t[1], t[0], 0.0];
    let sum = [o[0] + i[0], o[1] + i[1], o[2] + i[2]];
    let len = dot(sum, sum).sqrt();
    let h = sum.map(|c| c / len);
    let q = (dot(h, t) / at).powi(2) + (dot(h, b) / ab).powi(2) + h[2] * h[2];
    let d = 1.0 / (std::f64::consts::PI * at * ab * q * q);
    let root =
        |w: [f64; 3]| (w[2] * w[2] + (at * dot(w, t)).powi(2) + (ab * dot(w, b)).powi(2)).sqrt();
    let v = 0.5 / (o[2] * root(i) + i[2] * root(o));
    let f0 = f64::from(m.base_color[0]);
    let fresnel = f0 + (1.0 - f0) * (1.0 - dot(o, h)).powi(5);
    (fresnel * d * v, 0.5 * d / (o[2] + root(o)))
}

#[test]
fn the_lobe_is_the_extensions_closed_form() {
    let mut cases = Vec::new();
    for (strength, roughness, degrees) in [(0.3, 0.5, 20.0), (1.0, 0.2, -70.0), (0.7, 0.9, 160.0)] {
        let m = anisotropic(material(0.7, 1.0, roughness, 1.5), strength, degrees);
        cases.push(Case::new(Lobe::Conductor, m, 0.5));
    }
    let kernel = Kernel::new();
    let n = 256;
    let mut queries = Vec::new();
    for c in 0..cases.len() {
        for k in 0..n {
            queries.push((c, direction(k, n, 0.3), direction(n - 1 - k, n, 1.1)));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    let mut worst = 0.0f64;
    for (q, e) in queries.iter().zip(&evals) {
        let case = &cases[q.0];
        let (f, pdf) = conductor_reference(&case.material, q.1, q.2);
        let tolerance = 1e-4 + half_vector_conditioning(case, q.1, q.2);
        let error_f = (f64::from(e.f[0]) - f).abs() / f.max(1e-30);
        let error_pdf = (f64::from(e.pdf) - pdf).abs() / pdf.max(1e-30);
        worst = worst.max(error_f).max(error_pdf);
        assert!(
            error_f < tolerance && error_pdf < tolerance,
            "{} at {:?} -> {:?}: f {} pdf {}, expected {f} and {pdf}",
            case.describe(),
            q.1,
            q.2,
            e.f[0],
            e.pdf
        );
    }
    println!("closed form: largest relative difference {worst:.2e}");
}

/// Rotates v by `degrees` about +z.
fn rotated(v: [f32; 3], degrees: f32) -> [f32; 3] {
    let (sin, cos) = f64::from(degrees).to_radians().sin_cos();
    let (x, y) = (f64::from(v[0]), f64::from(v[1]));
    [(cos * x - sin * y) as f32, (sin * x + cos * y) as f32, v[2]]
}

#[test]
fn rotating_the_direction_rotates_the_lobe_and_the_model_stays_reciprocal() {
    // The specification's model (no compensation): metal, dielectric and half metal.
    let mut cases = Vec::new();
    for (metallic, strength, roughness) in [(1.0, 1.0, 0.3), (0.0, 0.6, 0.5), (0.5, 0.8, 0.2)] {
        for degrees in [25.0, 25.0 + 110.0] {
            let mut m = anisotropic(material(0.0, metallic, roughness, 1.5), strength, degrees);
            m.base_color = [0.8, 0.5, 0.2];
            m.energy_compensation = 0;
            cases.push(Case::new(Lobe::Pbr, m, 1.0));
        }
    }
    let kernel = Kernel::new();
    let n = 256;
    // Per pair of cases: (wo, wi), (wi, wo), and both rotated by the cases' 110 degrees.
    let mut queries = Vec::new();
    for c in (0..cases.len()).step_by(2) {
        for k in 0..n {
            let (a, b) = (direction(k, n, 0.0), direction(n - 1 - k, n, 2.0));
            queries.push((c, a, b));
            queries.push((c, b, a));
            queries.push((c + 1, rotated(a, 110.0), rotated(b, 110.0)));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    let (mut worst_swap, mut worst_rotation) = (0.0f64, 0.0f64);
    for (e, q) in evals.chunks_exact(3).zip(queries.chunks_exact(3)) {
        let case = &cases[q[0].0];
        let scale = e[0].f.iter().fold(0.0f32, |m, f| m.max(*f)).max(1e-30);
        let tolerance = 1e-4 + half_vector_conditioning(case, q[0].1, q[0].2);
        for c in 0..3 {
            let swap = f64::from((e[0].f[c] - e[1].f[c]).abs() / scale);
            let rotation = f64::from((e[0].f[c] - e[2].f[c]).abs() / scale);
            worst_swap = worst_swap.max(swap);
            worst_rotation = worst_rotation.max(rotation);
            assert!(
                swap < tolerance && rotation < tolerance,
                "{}: f({:?}, {:?}) = {:?}, swapped {:?}, rotated with the direction {:?}",
                case.describe(),
                q[0].1,
                q[0].2,
                e[0].f,
                e[1].f,
                e[2].f
            );
        }
    }
    println!("reciprocity {worst_swap:.2e}, rotation {worst_rotation:.2e}");
}

#[test]
fn a_vanishing_strength_tends_to_the_isotropic_lobe_and_zero_is_it() {
    let mut cases = Vec::new();
    for (metallic, roughness) in [(1.0, 0.3), (0.0, 0.6)] {
        let mut m = material(0.0, metallic, roughness, 1.5);
        m.base_color = [0.8, 0.5, 0.2];
        cases.push(Case::new(Lobe::Pbr, m, 0.6));
        // Strength 0 with a direction set: ignored.
        cases.push(Case::new(Lobe::Pbr, anisotropic(m, 0.0, 40.0), 0.6));
        // alpha_t = alpha (1 + 1e-6 (1 - alpha) / alpha): the anisotropic code at ~isotropy.
        cases.push(Case::new(Lobe::Pbr, anisotropic(m, 1e-3, 40.0), 0.6));
    }
    let kernel = Kernel::new();
    let n = 256;
    let mut queries = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        for k in 0..n {
            queries.push((c, case.wo, direction(k, n, 0.7)));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    let per_case = n as usize;
    let mut worst = 0.0f64;
    for group in (0..cases.len()).step_by(3) {
        for k in 0..per_case {
            let iso = &evals[group * per_case + k];
            let zero = &evals[(group + 1) * per_case + k];
            let small = &evals[(group + 2) * per_case + k];
            assert_eq!(
                (iso.f, iso.pdf),
                (zero.f, zero.pdf),
                "strength 0 is not isotropic"
            );
            let scale = iso.f.iter().fold(0.0f32, |m, f| m.max(*f)).max(1e-30);
            for c in 0..3 {
                let error = f64::from((iso.f[c] - small.f[c]).abs() / scale);
                worst = worst.max(error);
                assert!(
                    error < 1e-4,
                    "{}: {:?} vs {:?}",
                    cases[group + 2].describe(),
                    small.f,
                    iso.f
                );
            }
            let error = f64::from((iso.pdf - small.pdf).abs() / iso.pdf.max(1e-30));
            assert!(error < 1e-4, "pdf {} vs {}", small.pdf, iso.pdf);
        }
        // Sampled alone, each as case 0, so that both draw the same random numbers.
        let iso = kernel.sample(&cases[group..group + 1], 256, 9);
        let zero = kernel.sample(&cases[group + 1..group + 2], 256, 9);
        for (a, b) in iso[0].iter().zip(&zero[0]) {
            assert_eq!((a.wi, a.pdf, a.weight), (b.wi, b.pdf, b.weight));
        }
    }
    println!("strength 1e-3 vs isotropic: largest relative difference of f {worst:.2e}");
}

/// How far a compensated white anisotropic metal's albedo may be from 1: the isotropic table
/// at an effective roughness stands in for the anisotropic lobe's multiple scattering
/// (gltf_bsdf.wgsl `pbr_compensation_roughness`). Measured: 0.964 (strength 1, roughness
/// 0.2, cos theta_o 0.9) to 1.027 (strength 1, roughness 0.8, cos theta_o 0.2).
const COMPENSATED: f64 = 0.04;
/// Standard errors allowed between the Monte Carlo and the quadrature estimates.
const SIGMAS: f64 = 4.0;
/// What the quadrature's tolerance (1e-4 relative per rectangle) can add up to.
const QUADRATURE_ERROR: f64 = 2e-4;

#[test]
fn white_anisotropic_metal_furnace() {
    let mut cases = Vec::new();
    for compensation in [1, 0] {
        for (strength, roughness) in [(0.5, 0.2), (1.0, 0.2), (1.0, 0.8)] {
            for cos_o in [0.2, 0.9] {
                let mut m = anisotropic(material(1.0, 1.0, roughness, 1.5), strength, 30.0);
                m.energy_compensation = compensation;
                cases.push(Case::new(Lobe::Pbr, m, cos_o));
            }
        }
    }
    let kernel = Kernel::new();
    let started = std::time::Instant::now();
    let stats = kernel.stats(&cases, 1 << 18, Grid { z: 1, phi: 1 }, 29);
    let sampled = started.elapsed();
    let quadrature = integrate_hemisphere(&kernel, &cases);
    println!(
        "sampling {:.2} s, quadrature {:.2} s",
        sampled.as_secs_f64(),
        (started.elapsed() - sampled).as_secs_f64()
    );
    let mut failures = Vec::new();
    for ((case, s), q) in cases.iter().zip(&stats).zip(&quadrature) {
        let (mean, error) = s.mean_and_error();
        let (mc, sigma, quad) = (mean[0], error[0], q[0]);
        let what = case.describe();
        println!("{what}: Monte Carlo {mc:.5} +- {sigma:.5}, quadrature {quad:.5}");
        if (mc - quad).abs() > SIGMAS * sigma + QUADRATURE_ERROR {
            failures.push(format!(
                "{what}: Monte Carlo {mc:.5} +- {sigma:.5}, quadrature {quad:.5}"
            ));
        }
        let compensated = case.material.energy_compensation != 0;
        if compensated && (quad - 1.0).abs() > COMPENSATED {
            failures.push(format!(
                "{what}: albedo {quad:.5} not within {COMPENSATED} of 1"
            ));
        }
        // Single scattering loses energy; at roughness 0.8 visibly so.
        if !compensated
            && (quad > 1.0 + QUADRATURE_ERROR || (case.material.roughness > 0.5 && quad > 0.95))
        {
            failures.push(format!("{what}: single-scattering albedo {quad:.5}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
