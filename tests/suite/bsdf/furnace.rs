//! White furnace: the directional albedo of white materials, estimated twice on the device, as
//! the mean sample weight (Monte Carlo, with its standard error) and by adaptive quadrature of
//! pbr_eval * cos (no pdf involved). The two must agree; with energy compensation a white
//! metal and a white dielectric keep their energy at every roughness (within 2%, and exactly
//! as much as the table's interpolation predicts); without it the metal loses what the albedo
//! table's generator says single-scattering GGX loses.

use rayon::prelude::*;

use super::albedo_table::{self, Table};
use super::quadrature::integrate_hemisphere;
use super::{material, Case, Grid, Kernel, Lobe};

const SAMPLES: u32 = 1 << 18;
const ROUGHNESS: [f32; 6] = [0.05, 0.1, 0.3, 0.5, 0.7, 1.0];
const COS_O: [f32; 3] = [0.1, 0.5, 1.0];
/// Standard errors allowed between estimates (two-sided 6e-5 per comparison).
const SIGMAS: f64 = 4.0;
/// What the quadrature's tolerance (1e-4 relative per rectangle) can add up to.
const QUADRATURE_ERROR: f64 = 2e-4;
/// The energy a compensated white material may gain or lose.
const COMPENSATED: f64 = 0.02;

/// KHR_materials_ior's default: f0 = 0.04.
const IOR_F0: f64 = 0.04;

/// The albedo of the compensated dielectric layer (f90 = 1) from table values e = (E, E_s), as
/// gltf_bsdf.wgsl's pbr_layer_albedo.
fn layer(f0: f64, e: [f64; 2]) -> f64 {
    (f0 * e[0] + (1.0 - f0) * e[1]) * (1.0 + f0 * (1.0 - e[0]) / e[0])
}

/// What the shader's compensated white material reflects at cos theta_o = mu: the bare lobe's
/// albedo `truth` (E, E_s, in f64) scaled by the compensation the shader computes from the
/// committed table, plus for the dielectric the diffuse base under the layer, whose integral
/// over wi the shader normalises by the tabulated average (evaluated here from the table as
/// the shader interpolates it).
fn compensated(table: &Table, metal: bool, roughness: f64, mu: f64, truth: [f64; 2]) -> f64 {
    let at_wo = albedo_table::lookup(table, mu, roughness);
    if metal {
        return truth[0] / at_wo[0];
    }
    let f0 = IOR_F0;
    let specular =
        (f0 * truth[0] + (1.0 - f0) * truth[1]) * (1.0 + f0 * (1.0 - at_wo[0]) / at_wo[0]);
    let a = albedo_table::lookup_average(table, roughness);
    let average = (1.0 - f0) * (f0 * a[0] + (1.0 - f0) * a[1]) + f0 * f0 + f0 * (1.0 - f0) * a[2];
    // int (1 - layer(mu')) 2 mu' dmu' = int (1 - layer(x^2)) 4 x^3 dx, midpoint rule.
    let n = 4096;
    let transmitted: f64 = (0..n)
        .map(|k| {
            let x = (k as f64 + 0.5) / n as f64;
            (1.0 - layer(f0, albedo_table::lookup(table, x * x, roughness))) * 4.0 * x * x * x
        })
        .sum::<f64>()
        / n as f64;
    specular + (1.0 - layer(f0, at_wo)) * transmitted / (1.0 - average)
}

#[test]
fn white_furnace() {
    let mut cases = Vec::new();
    for compensation in [1, 0] {
        // A mix by metallic is linear in f, so its albedo is the mix of these two.
        for metallic in [1.0, 0.0] {
            for roughness in ROUGHNESS {
                for cos_o in COS_O {
                    let mut m = material(1.0, metallic, roughness, 1.5);
                    m.energy_compensation = compensation;
                    cases.push(Case::new(Lobe::Pbr, m, cos_o));
                }
            }
        }
    }
    let kernel = Kernel::new();
    let t = std::time::Instant::now();
    let stats = kernel.stats(&cases, SAMPLES, Grid { z: 1, phi: 1 }, 23);
    let sampled = t.elapsed();
    let t = std::time::Instant::now();
    let quadrature = integrate_hemisphere(&kernel, &cases);
    println!(
        "{} cases x {SAMPLES} samples: sampling {:.2} s, quadrature {:.2} s",
        cases.len(),
        sampled.as_secs_f64(),
        t.elapsed().as_secs_f64()
    );
    // The bare lobe's albedo at each (roughness, cos theta_o), in f64 on the CPU.
    let pairs: Vec<(f32, f32)> = ROUGHNESS
        .iter()
        .flat_map(|r| COS_O.map(|c| (*r, c)))
        .collect();
    let truths: Vec<[f64; 2]> = pairs
        .par_iter()
        .map(|(r, c)| albedo_table::albedo(f64::from(*c), albedo_table::alpha(f64::from(*r)), 1e-6))
        .collect();
    let table = albedo_table::committed();
    let mut failures = Vec::new();
    for ((case, s), q) in cases.iter().zip(&stats).zip(&quadrature) {
        let m = &case.material;
        let (mean, error) = s.mean_and_error();
        let (mc, sigma, quad) = (mean[0], error[0], q[0]);
        let what = format!(
            "{} comp {} roughness {} cos_o {}",
            if m.metallic == 1.0 {
                "white metal"
            } else {
                "white dielectric"
            },
            m.energy_compensation,
            m.roughness,
            case.wo[2]
        );
        let (roughness, mu) = (f64::from(m.roughness), f64::from(case.wo[2]));
        let truth = truths[pairs
            .iter()
            .position(|p| *p == (m.roughness, case.wo[2]))
            .unwrap()];
        let metal = m.metallic == 1.0;
        // What the albedo must be: with compensation, as the table predicts; without, for the
        // metal, the bare GGX lobe's (the generator's f64 integral, independent of the WGSL);
        // the specification's dielectric is only cross-checked (it gains energy at grazing angles).
        let expected = if m.energy_compensation != 0 {
            Some(compensated(&table, metal, roughness, mu, truth))
        } else if metal {
            Some(truth[0])
        } else {
            None
        };
        let predicted = expected.map_or(String::new(), |e| format!(", expected {e:.5}"));
        println!("{what:<48} Monte Carlo {mc:.5} +- {sigma:.5}, quadrature {quad:.5}{predicted}");
        if (mc - quad).abs() > SIGMAS * sigma + QUADRATURE_ERROR {
            failures.push(format!(
                "{what}: Monte Carlo {mc:.5} +- {sigma:.5}, quadrature {quad:.5}"
            ));
        }
        if let Some(e) = expected {
            if (quad - e).abs() > QUADRATURE_ERROR || (mc - e).abs() > SIGMAS * sigma + 1e-5 {
                failures.push(format!(
                    "{what}: albedo {quad:.5} (Monte Carlo {mc:.5} +- {sigma:.5}), expected {e:.5}"
                ));
            }
        }
        if m.energy_compensation != 0
            && ((quad - 1.0).abs() > COMPENSATED || (mc - 1.0).abs() > COMPENSATED + SIGMAS * sigma)
        {
            failures.push(format!(
                "{what}: albedo {quad:.5} (Monte Carlo {mc:.5} +- {sigma:.5}), not within \
                 {COMPENSATED} of 1"
            ));
        }
        if m.energy_compensation == 0 && metal && m.roughness == 1.0 && mc + SIGMAS * sigma >= 0.95
        {
            failures.push(format!("{what}: albedo {mc:.5} shows no loss"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
