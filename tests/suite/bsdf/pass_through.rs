//! Smooth thin walls (gltf_bsdf.wgsl `pass_through`): the path tracer passes their
//! straight-through transmission as an event of its own, so the BSDF leaves it out. Its cases
//! join the chi-square test over the whole sphere (chi_square.rs); here: samples carry the
//! pdf and weight of their direction, nothing is transmitted but by the other lobes, the
//! reflection is the full BSDF's, and the pass carries exactly what the full BSDF's smooth
//! transmitted lobe carries (under the layers too), so moving it out of the BSDF changes no
//! energy.

use super::consistency::{check_samples_against_eval, half_vector_conditioning};
use super::{material, mean_weight, Case, Kernel, Lobe};
use bounce::gpu_types::PbrParams;

/// Smooth thin glass tinted `base`, with the share `transmission` of its dielectric part
/// transmitted, passing light through (or, with `pass_through` false, transmitting it by its
/// BSDF).
fn wall(base: [f32; 3], transmission: f32, pass_through: bool) -> PbrParams {
    let mut m = material(1.0, 0.0, 0.0, 1.5);
    m.base_color = base;
    m.transmission = transmission;
    m.thin_walled = 1;
    m.pass_through = u32::from(pass_through);
    m
}

/// Pass-through walls: clear, tinted with metal beside the glass, with diffuse transmission
/// beside it (the only lobe left below), under a clear coat and under a sheen.
fn materials(pass_through: bool) -> Vec<(Lobe, PbrParams)> {
    use super::layers::{layered, TILTED};
    let clear = wall([1.0; 3], 1.0, pass_through);
    let mut metal = wall([0.9, 0.6, 0.3], 0.8, pass_through);
    metal.metallic = 0.3;
    let mut diffuse = wall([0.7, 0.8, 0.6], 0.5, pass_through);
    diffuse.diffuse_transmission = 0.6;
    diffuse.diffuse_transmission_color = [0.4, 0.9, 0.7];
    let coated = layered(
        wall([0.8, 0.9, 1.0], 1.0, pass_through),
        ([0.0; 3], 0.0),
        (1.0, 0.1, TILTED),
    );
    let sheened = layered(
        wall([1.0; 3], 0.9, pass_through),
        ([0.7, 0.5, 0.3], 0.4),
        (0.0, 0.0, [0.0, 0.0, 1.0]),
    );
    vec![
        (Lobe::Pbr, clear),
        (Lobe::Pbr, metal),
        (Lobe::Pbr, diffuse),
        (Lobe::Material, coated),
        (Lobe::Material, sheened),
    ]
}

const COS_O: [f32; 2] = [0.3, 0.85];

fn cases_of(pass_through: bool) -> Vec<Case> {
    let mut cases = Vec::new();
    for (lobe, m) in materials(pass_through) {
        for cos_o in COS_O {
            cases.push(Case::new(lobe, m, cos_o));
        }
    }
    cases
}

/// The chi-square cases: every pass-through wall at two angles.
pub fn cases() -> Vec<Case> {
    cases_of(true)
}

#[test]
fn samples_carry_the_pdf_and_weight_of_their_direction_and_only_diffuse_light_goes_below() {
    let cases = cases();
    let kernel = Kernel::new();
    let below = check_samples_against_eval(&kernel, &cases, 67, true, |case, wi| {
        let mirrored = [wi[0], wi[1], wi[2].abs()];
        1e-4 + half_vector_conditioning(case, case.wo, mirrored)
    });
    for (case, n) in cases.iter().zip(&below) {
        let diffuse = case.material.diffuse_transmission > 0.0;
        assert!(
            (*n > 0) == diffuse,
            "{}: {n} samples transmitted",
            case.describe()
        );
    }
}

/// A unit direction from (cos theta, phi).
fn direction(z: f64, phi: f64) -> [f32; 3] {
    let r = (1.0 - z * z).max(0.0).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

#[test]
fn the_bsdf_keeps_the_reflection_and_the_other_lobes() {
    // The same f as the full BSDF above the surface, bit for bit, and below it the full
    // BSDF's value less the glass lobe's, which is exactly 0 for a wall without diffuse
    // transmission; straight through included.
    let kernel = Kernel::new();
    let (with, without) = (cases_of(true), cases_of(false));
    let mut queries = Vec::new();
    for (c, case) in with.iter().enumerate() {
        let wo = case.wo;
        queries.push((c, wo, [-wo[0], -wo[1], -wo[2]]));
        queries.push((c, wo, [-wo[0], -wo[1], wo[2]]));
        for k in 0..24 {
            let t = f64::from(k) + 0.5;
            let z = 0.02 + 0.96 * (t * 0.618_034).fract();
            queries.push((c, wo, direction(z, t * 2.4)));
            queries.push((c, wo, direction(-z, t * 1.9)));
        }
    }
    let passing = kernel.eval(&with, &queries);
    let full = kernel.eval(&without, &queries);
    for ((q, a), b) in queries.iter().zip(&passing).zip(&full) {
        let what = with[q.0].describe();
        if q.2[2] > 0.0 {
            assert_eq!(a.f, b.f, "{what}: reflection at {:?}", q.2);
        } else if with[q.0].material.diffuse_transmission > 0.0 {
            assert!(
                (0..3).all(|c| a.f[c] > 0.0 && a.f[c] <= b.f[c]),
                "{what}: {:?} below, the full BSDF {:?}, at {:?}",
                a.f,
                b.f,
                q.2
            );
        } else {
            assert_eq!(a.f, [0.0; 3], "{what}: transmits at {:?}", q.2);
        }
    }
}

#[test]
fn the_pass_carries_what_the_smooth_transmitted_lobe_carried() {
    // The full BSDF's transmitted weight (Monte Carlo, glass lobe only: walls without
    // diffuse transmission) against the pass's weight; the pass probability is a share.
    let kernel = Kernel::new();
    let passing: Vec<Case> = cases_of(true)
        .into_iter()
        .filter(|c| c.material.diffuse_transmission == 0.0)
        .collect();
    let full: Vec<Case> = cases_of(false)
        .into_iter()
        .filter(|c| c.material.diffuse_transmission == 0.0)
        .collect();
    let passes = kernel.pass_through(&passing);
    let samples = kernel.sample(&full, 1 << 16, 71);
    let mut failures = Vec::new();
    for ((case, (weight, chance)), samples) in passing.iter().zip(&passes).zip(&samples) {
        for (c, passed) in weight.iter().enumerate() {
            let (mean, error) = mean_weight(samples, c, |s| s.wi[2] < 0.0);
            // G2 / G1 of the narrowest lobe differs from 1 by below 1e-4.
            if (mean - f64::from(*passed)).abs() > 4.0 * error + 1e-4 {
                failures.push(format!(
                    "{}: channel {c}: pass {passed} but the BSDF transmits {mean:.6} +- {error:.1e}",
                    case.describe()
                ));
            }
        }
        if !(*chance > 0.0 && *chance < 1.0) {
            failures.push(format!("{}: pass probability {chance}", case.describe()));
        }
        println!(
            "{}: pass {weight:?} with probability {chance:.4}",
            case.describe()
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
