//! KHR_materials_diffuse_transmission: the diffuse base's transmitted lobe (gltf_bsdf.wgsl).
//! Its cases join the chi-square test over the whole sphere (chi_square.rs); here: samples
//! carry the pdf and weight of their direction; the lobe is the extension's closed form
//! where nothing couples it to a layer, and reciprocal everywhere; and the white furnace:
//! the factor moves energy from the reflected to the transmitted side without changing the
//! total, in proportion to itself.

use super::consistency::{check_samples_against_eval, half_vector_conditioning};
use super::quadrature::{integrate_cells, Converge};
use super::{material, mean_weight, Case, Grid, Kernel, Lobe};
use bounce::gpu_types::PbrParams;

/// An orange dielectric of `roughness` transmitting the share `share` of its diffuse base in
/// a green-cyan colour.
fn sheet(roughness: f32, share: f32) -> PbrParams {
    let mut m = material(0.0, 0.0, roughness, 1.5);
    m.base_color = [0.8, 0.5, 0.2];
    m.diffuse_transmission = share;
    m.diffuse_transmission_color = [0.3, 0.9, 0.6];
    m
}

/// The direction mirrored through the surface plane: where the transmitted lobe is evaluated.
fn mirrored(wi: [f32; 3]) -> [f32; 3] {
    [wi[0], wi[1], wi[2].abs()]
}

/// The diffusely transmitting cases of the chi-square and consistency tests: the dielectric at
/// two roughnesses, two shares and two angles; without a specular layer; the specification's
/// model; with metal and thin glass beside it (every lobe of pbr_sample at once); under a
/// sheen and a clear coat.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for roughness in [0.3, 0.8] {
        for share in [0.5, 1.0] {
            for cos_o in [0.2, 0.9] {
                cases.push(Case::new(Lobe::Pbr, sheet(roughness, share), cos_o));
            }
        }
    }
    let mut bare = sheet(1.0, 0.6);
    bare.specular = 0.0;
    cases.push(Case::new(Lobe::Pbr, bare, 0.5));
    let mut specification = sheet(0.5, 0.7);
    specification.energy_compensation = 0;
    cases.push(Case::new(Lobe::Pbr, specification, 0.4));
    let mut everything = sheet(0.4, 0.7);
    everything.metallic = 0.3;
    everything.transmission = 0.5;
    everything.thin_walled = 1;
    cases.push(Case::new(Lobe::Pbr, everything, 0.6));
    use super::layers::{layered, TILTED};
    let sheened = layered(
        sheet(0.5, 0.8),
        ([0.8, 0.6, 0.4], 0.5),
        (0.0, 0.0, [0.0, 0.0, 1.0]),
    );
    cases.push(Case::new(Lobe::Material, sheened, 0.3));
    let coated = layered(sheet(0.6, 0.8), ([0.0; 3], 0.0), (1.0, 0.2, TILTED));
    cases.push(Case::new(Lobe::Material, coated, 0.7));
    cases
}

#[test]
fn transmitted_samples_carry_the_pdf_and_weight_of_their_direction() {
    let cases = cases();
    let kernel = Kernel::new();
    let below = check_samples_against_eval(&kernel, &cases, 53, true, |case, wi| {
        1e-4 + half_vector_conditioning(case, case.wo, mirrored(wi))
    });
    // A sampler that never went below would pass the checks above.
    for (case, n) in cases.iter().zip(&below) {
        assert!(
            *n > 100,
            "{}: {n} of 2048 samples transmitted",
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
fn the_transmitted_lobe_is_the_extensions_and_reciprocal() {
    let kernel = Kernel::new();
    // Without a specular layer nothing couples the base to wo or wi: the extension's
    // mix(diffuse_brdf(base), diffuse_btdf(colour), share) exactly, compensated or not.
    let mut bare = Vec::new();
    for compensation in [0, 1] {
        let mut m = sheet(0.5, 0.35);
        m.specular = 0.0;
        m.energy_compensation = compensation;
        bare.push(Case::new(Lobe::Pbr, m, 0.6));
    }
    let mut queries = Vec::new();
    for (c, case) in bare.iter().enumerate() {
        for k in 0..16 {
            let t = f64::from(k) + 0.5;
            let z = 0.05 + 0.9 * (t * 0.618_034).fract();
            queries.push((c, case.wo, direction(z, t * 2.4)));
            queries.push((c, case.wo, direction(-z, t * 1.7)));
        }
    }
    let pi = std::f64::consts::PI;
    for (q, e) in queries.iter().zip(kernel.eval(&bare, &queries)) {
        let m = &bare[q.0].material;
        let expected: [f64; 3] = std::array::from_fn(|c| {
            let (color, share) = if q.2[2] < 0.0 {
                (m.diffuse_transmission_color[c], m.diffuse_transmission)
            } else {
                (m.base_color[c], 1.0 - m.diffuse_transmission)
            };
            f64::from(color) * f64::from(share) / pi
        });
        for c in 0..3 {
            let error = (f64::from(e.f[c]) - expected[c]).abs();
            assert!(
                error <= 1e-6 * expected[c],
                "{}: f({:?}) = {:?}, expected {expected:?}",
                bare[q.0].describe(),
                q.2,
                e.f
            );
        }
    }
    // With the layer: f(wo, wi) = f(-wi, -wo) for every pair across the surface.
    let mut cases = Vec::new();
    for compensation in [0, 1] {
        for roughness in [0.2, 0.6, 1.0] {
            let mut m = sheet(roughness, 0.6);
            m.energy_compensation = compensation;
            cases.push(Case::new(Lobe::Pbr, m, 1.0));
        }
    }
    let mut queries = Vec::new();
    let flip = |v: [f32; 3]| v.map(|x| -x);
    for c in 0..cases.len() {
        for k in 0..128 {
            let t = f64::from(k) + 0.5;
            let wo = direction((t * 0.618_034).fract().max(0.02), t * 2.4);
            let wi = direction(-(t * 0.381_966).fract().max(0.02), t * 3.7 + 1.0);
            queries.push((c, wo, wi));
            queries.push((c, flip(wi), flip(wo)));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    let mut worst = 0.0f64;
    for (q, e) in queries.chunks_exact(2).zip(evals.chunks_exact(2)) {
        let case = &cases[q[0].0];
        let tolerance = 1e-4
            + half_vector_conditioning(case, q[0].1, mirrored(q[0].2))
            + half_vector_conditioning(case, q[1].1, mirrored(q[1].2));
        for c in 0..3 {
            let (forward, backward) = (f64::from(e[0].f[c]), f64::from(e[1].f[c]));
            assert!(forward > 0.0, "{}: nothing transmitted", case.describe());
            let error = (forward - backward).abs() / forward.max(backward);
            worst = worst.max(error);
            assert!(
                error < tolerance,
                "{}: f({:?}, {:?}) = {forward} but f from the other side = {backward}",
                case.describe(),
                q[0].1,
                q[0].2
            );
        }
    }
    println!("reciprocity across the surface: largest relative difference {worst:.2e}");
}

const FURNACE_SAMPLES: u32 = 1 << 16;
/// Standard errors allowed between estimates.
const SIGMAS: f64 = 4.0;
/// What the quadrature's tolerance (1e-4 relative per rectangle) can add up to.
const QUADRATURE_ERROR: f64 = 5e-4;
/// The energy a compensated white material may gain or lose (bsdf/furnace.rs).
const COMPENSATED: f64 = 0.02;

#[test]
fn white_sheets_keep_their_energy_and_split_it_by_the_factor() {
    const SHARES: [f32; 3] = [0.0, 0.5, 1.0];
    let mut cases = Vec::new();
    for compensation in [0, 1] {
        for roughness in [0.3f32, 1.0] {
            for cos_o in [0.2f32, 0.7] {
                for share in SHARES {
                    let mut m = material(1.0, 0.0, roughness, 1.5);
                    m.energy_compensation = compensation;
                    m.diffuse_transmission = share;
                    cases.push(Case::new(Lobe::Pbr, m, cos_o));
                }
            }
        }
    }
    let kernel = Kernel::new();
    let grid = Grid { z: 16, phi: 8 };
    let cells = grid.sphere_bounds();
    let integrals = integrate_cells(&kernel, &cases, &cells, Converge::Both);
    let samples = kernel.sample(&cases, FURNACE_SAMPLES, 59);
    // (reflected, transmitted) flux of each case by quadrature, and its Monte Carlo total.
    let mut failures = Vec::new();
    let mut split = Vec::new();
    for ((case, per_cell), samples) in cases.iter().zip(&integrals).zip(&samples) {
        let (mut up, mut down) = (0.0, 0.0);
        for (b, v) in cells.iter().zip(per_cell) {
            if b[1] <= 0.0 {
                down += v[0];
            } else {
                up += v[0];
            }
        }
        let (mean, error) = mean_weight(samples, 0, |_| true);
        println!(
            "{}: reflected {up:.5}, transmitted {down:.5}, Monte Carlo {mean:.5} +- {error:.5}",
            case.describe()
        );
        if (mean - (up + down)).abs() > SIGMAS * error + QUADRATURE_ERROR {
            failures.push(format!(
                "{}: Monte Carlo {mean:.5} +- {error:.5}, quadrature {:.5}",
                case.describe(),
                up + down
            ));
        }
        split.push((up, down));
    }
    for (group, pairs) in cases
        .chunks_exact(SHARES.len())
        .zip(split.chunks_exact(SHARES.len()))
    {
        let what = group[0].describe();
        let (opaque_up, opaque_down) = pairs[0];
        let full_down = pairs[2].1;
        // Without the factor nothing goes below; with it the total stays what it was.
        if opaque_down != 0.0 {
            failures.push(format!("{what}: share 0 transmits {opaque_down}"));
        }
        for (share, (up, down)) in SHARES.iter().zip(pairs) {
            if (up + down - opaque_up).abs() > QUADRATURE_ERROR {
                failures.push(format!(
                    "{what}: share {share} scatters {:.5}, share 0 {opaque_up:.5}",
                    up + down
                ));
            }
            // The transmitted flux grows with the share, linearly.
            let expected = f64::from(*share) * full_down;
            if (down - expected).abs() > QUADRATURE_ERROR {
                failures.push(format!(
                    "{what}: share {share} transmits {down:.5}, expected {expected:.5}"
                ));
            }
        }
        if group[0].material.energy_compensation != 0 && (opaque_up - 1.0).abs() > COMPENSATED {
            failures.push(format!("{what}: a white sheet scatters {opaque_up:.5}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_bare_white_sheet_is_a_perfect_furnace() {
    // No specular layer: every sample carries exactly the albedo, reflected or transmitted.
    let mut cases = Vec::new();
    for share in [0.25, 0.5, 1.0] {
        let mut m = material(1.0, 0.0, 1.0, 1.5);
        m.specular = 0.0;
        m.diffuse_transmission = share;
        cases.push(Case::new(Lobe::Pbr, m, 0.5));
    }
    for (case, samples) in cases.iter().zip(Kernel::new().sample(&cases, 4096, 61)) {
        let below = samples.iter().filter(|s| s.wi[2] < 0.0).count() as f64;
        let share = f64::from(case.material.diffuse_transmission);
        // The transmitted lobe is chosen with its share of the albedo (binomial, 5 sigma).
        let sigma = (share * (1.0 - share) / 4096.0).sqrt();
        assert!(
            (below / 4096.0 - share).abs() <= 5.0 * sigma + 1e-9,
            "{}: {below} of 4096 transmitted",
            case.describe()
        );
        for s in samples {
            assert!(
                s.pdf > 0.0 && s.weight.iter().all(|w| (w - 1.0).abs() < 1e-5),
                "{}: {s:?}",
                case.describe()
            );
        }
    }
}
