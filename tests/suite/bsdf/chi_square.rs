//! Chi-square tests of the samplers against their pdfs: each case's samples are histogrammed on
//! the device over a grid uniform in (cos theta, phi), with lost samples in a cell of their
//! own; the expected counts integrate the kernel's pdf over each cell (quadrature.rs), the lost
//! cell gets the rest. Rejection at alpha = 0.01 with a Sidak correction over all cases.
//! Reflection-only cases are histogrammed over the upper hemisphere, transmissive ones
//! (transmission.rs, diffuse_transmission.rs, pass_through.rs) over the whole sphere.

use super::quadrature::{integrate_cells, Converge};
use super::{
    anisotropy, diffuse_transmission, iridescence, material, pass_through, transmission, Case,
    Grid, Kernel, Lobe,
};
use crate::common::stats::{chi_square, sidak};

const SAMPLES: u32 = 1 << 20;
const GRID: Grid = Grid { z: 16, phi: 32 };
const ALPHA: f64 = 0.01;

const ROUGHNESS: [f32; 4] = [0.05, 0.3, 0.7, 1.0];
const COS_O: [f32; 3] = [0.05, 0.4, 0.9];

/// Every lobe at several roughnesses and angles; the full material also at several metallic,
/// ior and KHR_materials_specular values; the layers; KHR_materials_anisotropy's lobes.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for cos_o in COS_O {
        cases.push(Case::new(
            Lobe::Lambert,
            material(0.8, 0.0, 1.0, 1.5),
            cos_o,
        ));
        for roughness in ROUGHNESS {
            let conductor = material(0.9, 1.0, roughness, 1.5);
            cases.push(Case::new(Lobe::Conductor, conductor, cos_o));
            for metallic in [0.0, 0.5, 1.0] {
                let mut m = material(0.0, metallic, roughness, 1.5);
                m.base_color = [0.8, 0.5, 0.2];
                cases.push(Case::new(Lobe::Pbr, m, cos_o));
            }
        }
    }
    // The dielectric layer alone, and the full material at other ior and with
    // KHR_materials_specular's factor and colour.
    for (roughness, cos_o) in [(0.3, 0.4), (1.0, 0.05)] {
        cases.push(Case::new(
            Lobe::Dielectric,
            material(0.5, 0.0, roughness, 1.5),
            cos_o,
        ));
    }
    for (ior, roughness, metallic, cos_o) in [
        (1.33, 0.3, 0.0, 0.4),
        (2.0, 0.3, 0.0, 0.4),
        (1.33, 0.7, 0.5, 0.05),
        (2.0, 0.05, 0.0, 0.9),
    ] {
        cases.push(Case::new(
            Lobe::Pbr,
            material(0.6, metallic, roughness, ior),
            cos_o,
        ));
    }
    let mut tinted = material(0.7, 0.0, 0.5, 1.5);
    tinted.specular = 0.6;
    tinted.specular_color = [1.5, 0.4, 0.9];
    cases.push(Case::new(Lobe::Pbr, tinted, 0.4));
    cases.extend(layer_cases());
    cases.extend(anisotropy::cases());
    cases.extend(iridescence::cases());
    cases
}

/// The sheen and clearcoat lobes alone (the coat also around a tilted normal) and the layered
/// material with sheen, clearcoat and both over a dielectric and a metal.
fn layer_cases() -> Vec<Case> {
    use super::layers::{layered, TILTED};
    let up = [0.0, 0.0, 1.0];
    let sheen = [0.9, 0.6, 0.3];
    let mut cases = Vec::new();
    for cos_o in [0.2, 0.9] {
        let base = material(0.7, 0.0, 0.5, 1.5);
        for r in [0.3, 0.8] {
            let m = layered(base, (sheen, r), (0.0, 0.0, up));
            cases.push(Case::new(Lobe::Sheen, m, cos_o));
        }
        for r in [0.1, 0.5] {
            for normal in [up, TILTED] {
                let m = layered(base, ([0.0; 3], 0.0), (1.0, r, normal));
                cases.push(Case::new(Lobe::Clearcoat, m, cos_o));
            }
        }
        for metallic in [0.0, 1.0] {
            let mut base = material(0.0, metallic, 0.4, 1.5);
            base.base_color = [0.8, 0.5, 0.2];
            for (s, coat) in [
                ((sheen, 0.5), (0.0, 0.0, up)),
                (([0.0; 3], 0.0), (0.8, 0.2, TILTED)),
                (([1.0; 3], 0.3), (1.0, 0.1, up)),
            ] {
                cases.push(Case::new(Lobe::Material, layered(base, s, coat), cos_o));
            }
        }
    }
    cases
}

#[test]
fn samples_follow_the_pdf() {
    let hemisphere = cases();
    let mut sphere = transmission::cases();
    sphere.extend(anisotropy::sphere_cases());
    sphere.extend(diffuse_transmission::cases());
    sphere.extend(pass_through::cases());
    sphere.extend(iridescence::sphere_cases());
    let kernel = Kernel::new();
    let level = sidak(ALPHA, hemisphere.len() + sphere.len());
    let mut failures = check(&kernel, &hemisphere, false, level);
    failures.extend(check(&kernel, &sphere, true, level));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The chi-square test of every case at the per-test `level`, over the hemisphere or the
/// whole sphere; returns the failures.
fn check(kernel: &Kernel, cases: &[Case], sphere: bool, level: f64) -> Vec<String> {
    let started = std::time::Instant::now();
    let (stats, bounds) = if sphere {
        (
            kernel.sphere_stats(cases, SAMPLES, GRID, 17),
            GRID.sphere_bounds(),
        )
    } else {
        (kernel.stats(cases, SAMPLES, GRID, 17), GRID.bounds())
    };
    let sampled = started.elapsed();
    let integrals = integrate_cells(kernel, cases, &bounds, Converge::Pdf);
    println!(
        "{} cases x {SAMPLES} samples: sampling {:.2} s, pdf quadrature {:.2} s",
        cases.len(),
        sampled.as_secs_f64(),
        (started.elapsed() - sampled).as_secs_f64()
    );
    let n = f64::from(SAMPLES);
    let mut failures = Vec::new();
    let mut p_range = (1.0f64, 0.0f64);
    for ((case, s), cells) in cases.iter().zip(&stats).zip(&integrals) {
        let total: f64 = cells.iter().map(|c| c[3]).sum();
        let mut expected: Vec<f64> = cells.iter().map(|c| n * c[3]).collect();
        expected.push(n * (1.0 - total).max(0.0));
        let histogram: Vec<u64> = s.histogram.iter().map(|&c| u64::from(c)).collect();
        let r = chi_square(&histogram, &expected);
        p_range = (p_range.0.min(r.p_value), p_range.1.max(r.p_value));
        let kept = 1.0 - s.lost as f64 / n;
        println!(
            "{}: chi2 {:.1} dof {} (pooled {}) p {:.4}; pdf integral {total:.6}, kept {kept:.6}",
            case.describe(),
            r.statistic,
            r.dof,
            r.pooled,
            r.p_value
        );
        if r.p_value < level {
            failures.push(format!(
                "{}: p = {:.3e} < {level:.3e}",
                case.describe(),
                r.p_value
            ));
        }
        // The pdf integrates to the fraction of samples kept: at most 1, and 1 for lobes that
        // lose none (Lambert; GGX seen from near the normal loses almost none).
        let binomial = (total.clamp(1e-9, 1.0) * (1.0 - total).max(1e-9) / n).sqrt();
        if total > 1.0 + 1e-5 || (total - kept).abs() > 5.0 * binomial + 1e-5 {
            failures.push(format!(
                "{}: pdf integrates to {total:.6}, {kept:.6} of the samples kept",
                case.describe()
            ));
        }
        if case.lobe == Lobe::Lambert as u32 && (total - 1.0).abs() > 1e-5 {
            failures.push(format!("{}: pdf integrates to {total:.6}", case.describe()));
        }
    }
    println!(
        "p-values over {} cases: {:.4} .. {:.4} (per-test level {level:.2e})",
        cases.len(),
        p_range.0,
        p_range.1
    );
    failures
}
