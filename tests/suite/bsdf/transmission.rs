//! KHR_materials_transmission: the rough dielectric interface (dielectric_bsdf.wgsl) alone and
//! inside the full material. Its cases join the chi-square test over the whole sphere
//! (chi_square.rs); here: samples carry the pdf and weight of their direction, the radiance
//! BTDF obeys the generalised reciprocity f(wo, wi; eta) eta^2 = f(-wi, -wo; 1 / eta), and
//! the white furnace: clear glass keeps all the energy when smooth and never gains any when
//! rough.
//!
//! The furnace measures the importance-transport albedo: a transmitted weight times eta^2,
//! which undoes the radiance BTDF's 1 / eta^2 (the energy that crosses the interface is the
//! flux, which radiance concentration does not change). Thin walls do not bend light and
//! carry no such factor.

use super::consistency::check_samples_against_eval;
use super::quadrature::{integrate_cells, Converge};
use super::{material, Case, Grid, Kernel, Lobe};
use bounce::gpu_types::PbrParams;

/// Clear glass (base colour 1) of `roughness`, across an interface of relative index `eta`,
/// or a thin wall of ior 1.5 when `eta` is None.
fn glass(roughness: f32, eta: Option<f32>, transmission: f32) -> PbrParams {
    let mut m = material(1.0, 0.0, roughness, 1.5);
    m.transmission = transmission;
    match eta {
        Some(eta) => {
            m.eta = eta;
            m.thin_walled = 0;
        }
        None => m.thin_walled = 1,
    }
    m
}

/// The transmissive cases of the chi-square and consistency tests: the bare interface at two
/// roughnesses, into and out of glass (the latter with its total internal reflection), near
/// grazing and near the normal; a thin wall; the full tinted material with transmission and
/// metallic.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for roughness in [0.3, 0.7] {
        for eta in [1.5, 1.0 / 1.5] {
            for cos_o in [0.2, 0.9] {
                let m = glass(roughness, Some(eta), 1.0);
                cases.push(Case::new(Lobe::DielectricBsdf, m, cos_o));
            }
        }
    }
    for cos_o in [0.2, 0.9] {
        cases.push(Case::new(
            Lobe::DielectricBsdf,
            glass(0.3, None, 1.0),
            cos_o,
        ));
    }
    for transmission in [0.5, 1.0] {
        for metallic in [0.0, 0.3] {
            let mut m = glass(0.3, Some(1.5), transmission);
            m.base_color = [0.8, 0.5, 0.2];
            m.metallic = metallic;
            cases.push(Case::new(Lobe::Pbr, m, 0.5));
        }
    }
    let mut inside = glass(0.5, Some(1.0 / 1.5), 0.7);
    inside.base_color = [0.9, 0.6, 0.3];
    cases.push(Case::new(Lobe::Pbr, inside, 0.4));
    let mut wall = glass(0.4, None, 0.8);
    wall.base_color = [0.3, 0.7, 0.9];
    wall.specular = 0.7;
    cases.push(Case::new(Lobe::Pbr, wall, 0.3));
    // Layers over glass: the coat and the sheen reflect, the transmitted part passes under
    // them (through material_*).
    use super::layers::{layered, TILTED};
    let coated = layered(
        glass(0.3, Some(1.5), 1.0),
        ([0.0; 3], 0.0),
        (1.0, 0.2, TILTED),
    );
    cases.push(Case::new(Lobe::Material, coated, 0.6));
    let sheened = layered(
        glass(0.5, None, 0.6),
        ([0.8, 0.6, 0.4], 0.5),
        (0.0, 0.0, [0.0, 0.0, 1.0]),
    );
    cases.push(Case::new(Lobe::Material, sheened, 0.3));
    cases
}

/// A unit direction from (cos theta, phi).
fn direction(z: f64, phi: f64) -> [f32; 3] {
    let r = (1.0 - z * z).max(0.0).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

/// How far f32 evaluations at the same (wo, wi) may differ by rounding (consistency.rs
/// explains the form for D): the half vector comes from wo + k wi (k = eta for refraction, 1
/// otherwise, wi mirrored on a thin wall), whose components carry errors of a few 2^-24 (1 +
/// k), relative to its length; and the Fresnel and Jacobian factors, proportional to wo.h and
/// wi.h near a facet seen edge-on, carry the same absolute error relative to those cosines.
pub(super) fn refraction_conditioning(case: &Case, wi: [f32; 3]) -> f64 {
    let m = &case.material;
    let r = f64::from(m.roughness).clamp(0.0, 1.0);
    let alpha = (r * r).max(1e-3);
    let refracted = wi[2] < 0.0 && m.thin_walled == 0;
    let k = if refracted { f64::from(m.eta) } else { 1.0 };
    let wi_z = if wi[2] < 0.0 && m.thin_walled != 0 {
        -wi[2]
    } else {
        wi[2]
    };
    let wi = [wi[0], wi[1], wi_z];
    let h = [0, 1, 2].map(|c| f64::from(case.wo[c]) + k * f64::from(wi[c]));
    let sum = h.iter().map(|v| v * v).sum::<f64>().sqrt();
    let cosine = |w: [f32; 3]| (0..3).map(|c| f64::from(w[c]) * h[c]).sum::<f64>().abs() / sum;
    let facet = 1.0 / cosine(case.wo).max(1e-9) + 1.0 / cosine(wi).max(1e-9);
    2.0 * 4.0 * 2f64.powi(-24) * ((1.0 + k) / (alpha * sum) + facet)
}

#[test]
fn transmitted_samples_carry_the_pdf_and_weight_of_their_direction() {
    let cases = cases();
    let kernel = Kernel::new();
    let below = check_samples_against_eval(&kernel, &cases, 31, true, |case, wi| {
        1e-4 + refraction_conditioning(case, wi)
    });
    // Every case transmits (from inside near grazing, most light is totally reflected): a
    // sampler that never went below would pass the checks above.
    for (case, n) in cases.iter().zip(&below) {
        assert!(*n > 0, "{}: no sample transmitted", case.describe());
    }
}

#[test]
fn the_radiance_btdf_obeys_generalised_reciprocity() {
    let mut cases = Vec::new();
    for roughness in [0.1, 0.3, 0.7, 1.0] {
        for eta in [1.5f32, 1.33, 2.4] {
            // From wi's side the same interface has eta' = 1 / eta.
            cases.push(Case::new(
                Lobe::DielectricBsdf,
                glass(roughness, Some(eta), 1.0),
                1.0,
            ));
            cases.push(Case::new(
                Lobe::DielectricBsdf,
                glass(roughness, Some(1.0 / eta), 1.0),
                1.0,
            ));
        }
    }
    let golden = 0.618_033_988_749_895f64;
    let mut queries = Vec::new();
    for pair in 0..cases.len() / 2 {
        for k in 0..256 {
            let t = f64::from(k) + 0.5;
            let wo = direction(((t * golden).fract()).max(0.02), t * 2.4);
            let wi = direction(-((t * golden * golden).fract()).max(0.02), t * 3.7 + 1.0);
            let flip = |v: [f32; 3]| v.map(|x| -x);
            queries.push((2 * pair, wo, wi));
            queries.push((2 * pair + 1, flip(wi), flip(wo)));
        }
    }
    let evals = Kernel::new().eval(&cases, &queries);
    let (mut worst, mut nonzero) = (0.0f64, 0);
    for (q, e) in queries.chunks_exact(2).zip(evals.chunks_exact(2)) {
        let eta = f64::from(cases[q[0].0].material.eta);
        let forward = f64::from(e[0].f[0]) * eta * eta;
        let backward = f64::from(e[1].f[0]);
        let scale = forward.abs().max(backward.abs());
        nonzero += usize::from(scale > 0.0);
        let error = (forward - backward).abs() / scale.max(1e-30);
        worst = worst.max(error);
        // Each side rounds its own half vector.
        let backward_case = Case {
            wo: q[1].1,
            ..cases[q[1].0]
        };
        let tolerance = 1e-4
            + refraction_conditioning(&cases[q[0].0], q[0].2)
            + refraction_conditioning(&backward_case, q[1].2);
        assert!(
            error < tolerance,
            "{}: f({:?}, {:?}) eta^2 = {forward} but f from the other side = {backward}",
            cases[q[0].0].describe(),
            q[0].1,
            q[0].2
        );
    }
    // Random pairs are refraction geometries (wo.h > 0 > wi.h) about a quarter of the time.
    let pairs = queries.len() / 2;
    assert!(
        nonzero > pairs / 8,
        "only {nonzero} of {pairs} pairs transmit at all"
    );
    println!(
        "reciprocity of {} transmitting pairs: largest relative difference {worst:.2e}",
        nonzero
    );
}

/// Mean and standard error of the importance-transport albedo of each case's samples.
fn importance_albedo(case: &Case, samples: &[super::Sample]) -> (f64, f64) {
    let m = &case.material;
    let eta2 = if m.thin_walled == 0 {
        f64::from(m.eta).powi(2)
    } else {
        1.0
    };
    let values: Vec<f64> = samples
        .iter()
        .map(|s| {
            let w = f64::from(s.weight[0]);
            if s.pdf > 0.0 && s.wi[2] < 0.0 {
                w * eta2
            } else {
                w
            }
        })
        .collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (variance / n).sqrt())
}

const FURNACE_SAMPLES: u32 = 1 << 15;
/// Standard errors allowed between estimates.
const SIGMAS: f64 = 4.0;
/// What rounding leaves of a smooth glass's energy: its weights are G2 / G1 (1 - Lambda(wi)
/// ~ 1 - alpha^2 tan^2 / 4, below 1e-5 at alpha 1e-3 and cos 0.2) in f32.
const SMOOTH_SLACK: f64 = 1e-4;
/// What the quadrature's tolerance (1e-4 relative per rectangle) can add up to.
const QUADRATURE_ERROR: f64 = 5e-4;

#[test]
fn glass_keeps_its_energy_when_smooth_and_never_gains_any() {
    let etas = [Some(1.5), Some(1.0 / 1.5), None];
    let mut smooth = Vec::new();
    for eta in etas {
        for cos_o in [0.2f32, 0.5, 0.9, 1.0] {
            smooth.push(Case::new(Lobe::Pbr, glass(0.0, eta, 1.0), cos_o));
        }
    }
    let mut rough = Vec::new();
    for eta in etas {
        for roughness in [0.3f32, 0.7, 1.0] {
            for cos_o in [0.2f32, 0.9] {
                rough.push(Case::new(Lobe::Pbr, glass(roughness, eta, 1.0), cos_o));
            }
        }
    }
    let kernel = Kernel::new();
    let mut failures = Vec::new();
    let label = |c: &Case| {
        let m = &c.material;
        let side = if m.thin_walled != 0 {
            "thin wall".to_string()
        } else {
            format!("eta {:.4}", m.eta)
        };
        format!("glass roughness {} {side} cos_o {}", m.roughness, c.wo[2])
    };
    for (case, samples) in smooth
        .iter()
        .zip(kernel.sample(&smooth, FURNACE_SAMPLES, 41))
    {
        let (mean, error) = importance_albedo(case, &samples);
        println!("smooth {:<40} albedo {mean:.6} +- {error:.1e}", label(case));
        if (mean - 1.0).abs() > SIGMAS * error + SMOOTH_SLACK {
            failures.push(format!(
                "smooth {}: albedo {mean:.6} +- {error:.1e}",
                label(case)
            ));
        }
    }
    // Rough: Monte Carlo against quadrature of f |cos| (no pdf involved), lower hemisphere
    // times eta^2; neither may exceed 1.
    let grid = Grid { z: 16, phi: 8 };
    let cells = grid.sphere_bounds();
    let integrals = integrate_cells(&kernel, &rough, &cells, Converge::Both);
    let samples = kernel.sample(&rough, FURNACE_SAMPLES, 43);
    for ((case, samples), per_cell) in rough.iter().zip(&samples).zip(&integrals) {
        let (mean, error) = importance_albedo(case, samples);
        let eta2 = if case.material.thin_walled == 0 {
            f64::from(case.material.eta).powi(2)
        } else {
            1.0
        };
        let quadrature: f64 = cells
            .iter()
            .zip(per_cell)
            .map(|(b, v)| if b[1] <= 0.0 { v[0] * eta2 } else { v[0] })
            .sum();
        println!(
            "rough  {:<40} albedo {mean:.5} +- {error:.5}, quadrature {quadrature:.5}",
            label(case)
        );
        if (mean - quadrature).abs() > SIGMAS * error + QUADRATURE_ERROR {
            failures.push(format!(
                "rough {}: Monte Carlo {mean:.5} +- {error:.5}, quadrature {quadrature:.5}",
                label(case)
            ));
        }
        if quadrature > 1.0 + QUADRATURE_ERROR || mean > 1.0 + SIGMAS * error {
            failures.push(format!(
                "rough {}: gains energy: {mean:.5} +- {error:.5}, quadrature {quadrature:.5}",
                label(case)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn degenerate_transmissive_materials_stay_finite() {
    // Index-matched (eta 1), extreme, and ior 0 interfaces; mirror-smooth and fully rough;
    // black and tinted; thin and volumetric; seen from the normal down to grazing.
    let mut materials = Vec::new();
    for (roughness, eta, thin) in [
        (0.0, 1.0, false),
        (0.5, 1.0, false),
        (0.0, 1e-6, false),
        (0.3, 100.0, false),
        (1.0, 1.0 / 1.5, false),
        (0.0, 1.5, true),
        (1.0, 1.5, true),
    ] {
        let mut m = glass(roughness, if thin { None } else { Some(eta) }, 1.0);
        if thin {
            m.ior = eta;
        }
        materials.push(m);
    }
    let mut no_ior = glass(0.2, None, 1.0);
    no_ior.ior = 0.0;
    materials.push(no_ior);
    let mut black = glass(0.4, Some(1.5), 0.6);
    black.base_color = [0.0; 3];
    black.specular = 0.0;
    materials.push(black);
    let mut cases = Vec::new();
    for m in &materials {
        for cos_o in [1e-6f32, 1e-3, 0.3, 1.0] {
            cases.push(Case::new(Lobe::Pbr, *m, cos_o));
            cases.push(Case::new(Lobe::DielectricBsdf, *m, cos_o));
        }
    }
    let kernel = Kernel::new();
    let mut queries = Vec::new();
    for (case, samples) in cases.iter().zip(kernel.sample(&cases, 256, 47)) {
        let what = case.describe();
        for s in samples {
            let finite = s.wi.iter().chain(&s.weight).all(|v| v.is_finite()) && s.pdf.is_finite();
            assert!(finite && s.pdf >= 0.0, "{what}: {s:?}");
            assert!(s.weight.iter().all(|w| *w >= 0.0), "{what}: {s:?}");
        }
    }
    // Straight through, the mirror direction, grazing on both sides, the normals.
    for (c, case) in cases.iter().enumerate() {
        let wo = case.wo;
        for wi in [
            [-wo[0], -wo[1], -wo[2]],
            [-wo[0], -wo[1], wo[2]],
            [1.0, 0.0, 1e-6],
            [1.0, 0.0, -1e-6],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ] {
            queries.push((c, wo, wi));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    for (q, e) in queries.iter().zip(&evals) {
        let what = cases[q.0].describe();
        let finite = e.f.iter().chain(&e.weight).all(|v| v.is_finite()) && e.pdf.is_finite();
        assert!(finite, "{what}: {q:?} {e:?}");
        assert!(
            e.pdf >= 0.0 && e.f.iter().all(|f| *f >= 0.0),
            "{what}: {q:?} {e:?}"
        );
    }
    println!("{} transmissive cases: all finite", cases.len());
}
