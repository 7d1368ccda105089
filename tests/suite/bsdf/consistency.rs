//! The pieces of each BSDF agree with each other: a sample's pdf and weight are what pdf and
//! eval give at its direction; the specification's model is reciprocal and the compensated one
//! differs from it by exactly the table's factor; degenerate materials and directions give
//! finite, non-negative values; the microfacet and Fresnel terms match their closed forms.

use super::albedo_table;
use super::chi_square;
use super::{material, Case, Kernel, Lobe};

/// A deterministic uniform number in [0, 1) per (stream, index): a 64-bit mix (SplitMix64).
pub(super) fn uniform(stream: u64, index: u64) -> f64 {
    let mut z = stream
        .wrapping_mul(0x9e37_79b9_7f4a_7c15)
        .wrapping_add(index.wrapping_mul(0xbf58_476d_1ce4_e5b9));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (z ^ (z >> 31)) as f64 / 2f64.powi(64)
}

/// A direction in the upper hemisphere, uniform in (cos theta, phi).
fn direction(stream: u64, index: u64) -> [f32; 3] {
    let z = uniform(stream, 2 * index).max(1e-3);
    let phi = 2.0 * std::f64::consts::PI * uniform(stream, 2 * index + 1);
    let r = (1.0 - z * z).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

fn relative(a: f32, b: f32) -> f64 {
    let (a, b) = (f64::from(a), f64::from(b));
    (a - b).abs() / a.abs().max(b.abs()).max(1e-30)
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// How far two f32 evaluations of D at the same (wo, wi) may differ by rounding alone: h comes
/// from wo + wi, whose components carry absolute errors of a few 2^-24 (more, relative to its
/// length, where the sum cancels at grazing reflection), and D changes by up to
/// 2 |dh| / alpha relative.
pub(super) fn half_vector_conditioning(case: &Case, wo: [f32; 3], wi: [f32; 3]) -> f64 {
    let m = &case.material;
    // A clearcoat adds a lobe of its own roughness.
    let coat = if m.clearcoat > 0.0 {
        m.clearcoat_roughness
    } else {
        1.0
    };
    let r = f64::from(m.roughness.min(coat)).clamp(0.0, 1.0);
    let alpha = (r * r).max(1e-3);
    let sum = (0..3)
        .map(|k| f64::from(wo[k] + wi[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    2.0 * 4.0 * 2f64.powi(-24) / (alpha * sum)
}

#[test]
fn samples_carry_the_pdf_and_weight_of_their_direction() {
    let mut cases = chi_square::cases();
    let specification: Vec<Case> = cases
        .iter()
        .filter(|c| c.lobe == Lobe::Pbr as u32)
        .map(|c| {
            let mut c = *c;
            c.material.energy_compensation = 0;
            c
        })
        .collect();
    cases.extend(specification);
    let kernel = Kernel::new();
    check_samples_against_eval(&kernel, &cases, 5, false, |case, wi| {
        1e-4 + half_vector_conditioning(case, case.wo, wi)
    });
}

/// Draws 2048 samples of every case and checks each against the kernel's own evaluation at
/// its direction: finite, wi of unit length, a non-negative weight, the pdf equal to the
/// lobe's pdf and the weight to f |cos| / pdf, within `tolerance(case, wi)`. Lost samples
/// must weigh nothing. Directions below the surface count as lost unless `sphere` (the
/// transmitting cases). Returns, per case, how many kept samples were transmitted.
pub(super) fn check_samples_against_eval(
    kernel: &Kernel,
    cases: &[Case],
    seed: u32,
    sphere: bool,
    tolerance: impl Fn(&Case, [f32; 3]) -> f64,
) -> Vec<usize> {
    let samples = kernel.sample(cases, 2048, seed);
    let (mut queries, mut kept) = (Vec::new(), Vec::new());
    let mut below = vec![0usize; cases.len()];
    for (c, (case, samples)) in cases.iter().zip(&samples).enumerate() {
        let what = case.describe();
        for s in samples {
            assert!(
                all_finite(&s.wi) && all_finite(&s.weight) && s.pdf.is_finite(),
                "{what}: {s:?}"
            );
            if s.pdf == 0.0 {
                assert_eq!(s.weight, [0.0; 3], "{what}: a lost sample with a weight");
                continue;
            }
            let length = s.wi.iter().map(|v| v * v).sum::<f32>().sqrt();
            let side_ok = if sphere {
                s.wi[2] != 0.0
            } else {
                s.wi[2] > 0.0
            };
            assert!(s.pdf > 0.0 && side_ok, "{what}: {s:?}");
            assert!((length - 1.0).abs() < 1e-5, "{what}: |wi| = {length}");
            assert!(s.weight.iter().all(|w| *w >= 0.0), "{what}: {s:?}");
            below[c] += usize::from(s.wi[2] < 0.0);
            queries.push((c, case.wo, s.wi));
            kept.push(*s);
        }
    }
    let evals = kernel.eval(cases, &queries);
    let (mut worst_pdf, mut worst_weight) = (0.0f64, 0.0f64);
    for ((q, s), e) in queries.iter().zip(&kept).zip(&evals) {
        let case = &cases[q.0];
        let what = case.describe();
        let tolerance = tolerance(case, s.wi);
        let pdf_error = relative(s.pdf, e.pdf);
        // Per channel, relative to the largest channel (a black channel stays exactly 0).
        let scale = s.weight.iter().fold(0.0f32, |m, w| m.max(*w)).max(1e-30);
        let weight_error = (0..3)
            .map(|c| f64::from((s.weight[c] - e.weight[c]).abs() / scale))
            .fold(0.0, f64::max);
        worst_pdf = worst_pdf.max(pdf_error);
        worst_weight = worst_weight.max(weight_error);
        assert!(
            pdf_error < tolerance,
            "{what}: sample pdf {} vs pdf {} at {:?}",
            s.pdf,
            e.pdf,
            s.wi
        );
        assert!(
            weight_error < tolerance,
            "{what}: sample weight {:?} vs f |cos| / pdf {:?} at {:?}",
            s.weight,
            e.weight,
            s.wi
        );
    }
    println!(
        "{} samples of {} cases ({} transmitted): largest relative difference pdf \
         {worst_pdf:.2e}, weight {worst_weight:.2e}",
        kept.len(),
        cases.len(),
        below.iter().sum::<usize>()
    );
    below
}

#[test]
fn the_specification_model_is_reciprocal_and_compensation_is_the_table_factor() {
    let mut cases = Vec::new();
    for (roughness, metallic, ior) in [
        (0.05, 0.0, 1.5),
        (0.3, 0.5, 1.33),
        (0.6, 1.0, 1.5),
        (1.0, 0.0, 2.0),
        (0.45, 0.25, 1.7),
    ] {
        let mut m = material(0.0, metallic, roughness, ior);
        m.base_color = [0.8, 0.5, 0.2];
        m.energy_compensation = 0;
        cases.push(Case::new(Lobe::Pbr, m, 1.0));
    }
    let mut tinted = material(0.6, 0.0, 0.4, 1.5);
    tinted.specular = 0.7;
    tinted.specular_color = [1.4, 0.5, 0.9];
    tinted.energy_compensation = 0;
    cases.push(Case::new(Lobe::Pbr, tinted, 1.0));
    let kernel = Kernel::new();
    let pairs = 512;
    let mut queries = Vec::new();
    for c in 0..cases.len() {
        for k in 0..pairs {
            let (a, b) = (direction(1, k), direction(2, k));
            queries.push((c, a, b));
            queries.push((c, b, a));
        }
    }
    let evals = kernel.eval(&cases, &queries);
    let mut worst = 0.0f64;
    for (pair, q) in evals.chunks_exact(2).zip(queries.chunks_exact(2)) {
        let scale = pair[0].f.iter().fold(0.0f32, |m, f| m.max(*f)).max(1e-30);
        for c in 0..3 {
            let error = f64::from((pair[0].f[c] - pair[1].f[c]).abs() / scale);
            worst = worst.max(error);
            assert!(
                error < 1e-5,
                "{}: f({:?}, {:?}) = {:?} but f with the directions swapped = {:?}",
                cases[q[0].0].describe(),
                q[0].1,
                q[0].2,
                pair[0].f,
                pair[1].f
            );
        }
    }
    println!("reciprocity: largest relative difference {worst:.2e}");

    // Compensated, a white metal is the specification's lobe over the table's E(wo): not
    // reciprocal, by exactly E(wi) / E(wo).
    let table = albedo_table::committed();
    let mut metals = Vec::new();
    for roughness in [0.05f32, 0.35, 0.8, 1.0] {
        let mut m = material(1.0, 1.0, roughness, 1.5);
        metals.push(Case::new(Lobe::Pbr, m, 1.0));
        m.energy_compensation = 0;
        metals.push(Case::new(Lobe::Pbr, m, 1.0));
    }
    let mut queries = Vec::new();
    for c in 0..metals.len() {
        for k in 0..pairs {
            queries.push((c, direction(3, k), direction(4, k)));
        }
    }
    let evals = kernel.eval(&metals, &queries);
    let per_case = pairs as usize;
    for pair in 0..metals.len() / 2 {
        let roughness = f64::from(metals[2 * pair].material.roughness);
        for k in 0..per_case {
            let on = &evals[2 * pair * per_case + k];
            let off = &evals[(2 * pair + 1) * per_case + k];
            let wo = queries[2 * pair * per_case + k].1;
            let e = albedo_table::lookup(&table, f64::from(wo[2]), roughness)[0];
            let expected = f64::from(off.f[0]) / e;
            let error = (f64::from(on.f[0]) - expected).abs() / expected.max(1e-30);
            assert!(
                error < 1e-4,
                "white metal, roughness {roughness}, wo {wo:?}: compensated f {} but the \
                 specification's f {} / E {e} = {expected}",
                on.f[0],
                off.f[0]
            );
        }
    }
}

#[test]
fn degenerate_materials_and_directions_stay_finite() {
    let mut materials = Vec::new();
    for compensation in [0, 1] {
        for (base, metallic, roughness, ior) in [
            (0.0, 0.0, 0.5, 1.5),
            (0.0, 1.0, 0.5, 1.5),
            (1.0, 0.0, 0.0, 1.5),
            (1.0, 1.0, 0.0, 1.5),
            (0.7, 0.5, 0.0, 1.5),
            (1.0, 0.0, 1.0, 0.0),
            (0.5, 0.0, 0.3, 1.0),
            (0.5, 0.0, 0.3, 100.0),
        ] {
            let mut m = material(base, metallic, roughness, ior);
            m.energy_compensation = compensation;
            materials.push(m);
        }
        let mut no_layer = material(0.6, 0.0, 0.2, 1.5);
        no_layer.specular = 0.0;
        no_layer.energy_compensation = compensation;
        materials.push(no_layer);
        let mut black_tint = material(0.6, 0.0, 0.2, 1.5);
        black_tint.specular_color = [0.0; 3];
        black_tint.energy_compensation = compensation;
        materials.push(black_tint);
    }
    let mut cases = Vec::new();
    for m in &materials {
        for cos_o in [1e-6f32, 1e-4, 0.05, 1.0] {
            for lobe in [Lobe::Conductor, Lobe::Dielectric, Lobe::Pbr] {
                cases.push(Case::new(lobe, *m, cos_o));
            }
        }
    }
    let kernel = Kernel::new();
    let samples = kernel.sample(&cases, 256, 9);
    let mut lost = 0;
    for (case, samples) in cases.iter().zip(&samples) {
        for s in samples {
            let what = case.describe();
            assert!(
                all_finite(&s.wi) && all_finite(&s.weight) && s.pdf.is_finite(),
                "{what}: {s:?}"
            );
            assert!(
                s.pdf >= 0.0 && s.weight.iter().all(|w| *w >= 0.0),
                "{what}: {s:?}"
            );
            if s.pdf > 0.0 {
                assert!(s.wi[2] > 0.0, "{what}: {s:?}");
            } else {
                lost += 1;
            }
        }
    }
    // Evaluation at grazing, normal and mirror directions, and from below the surface.
    let grazing = [1.0, 0.0, 1e-6];
    let normal = [0.0, 0.0, 1.0];
    let mut queries = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        let mirror = [-case.wo[0], -case.wo[1], case.wo[2]];
        for wi in [grazing, normal, mirror, [0.6, 0.0, -0.8]] {
            queries.push((c, case.wo, wi));
        }
        queries.push((c, [0.6, 0.0, -0.8], normal));
        queries.push((c, [1.0, 0.0, 0.0], normal));
    }
    let evals = kernel.eval(&cases, &queries);
    for (q, e) in queries.iter().zip(&evals) {
        let what = cases[q.0].describe();
        assert!(
            all_finite(&e.f) && e.pdf.is_finite() && all_finite(&e.weight),
            "{what}: {q:?} {e:?}"
        );
        assert!(
            e.pdf >= 0.0 && e.f.iter().all(|f| *f >= 0.0),
            "{what}: {q:?} {e:?}"
        );
        if q.1[2] <= 0.0 || q.2[2] <= 0.0 {
            assert_eq!((e.f, e.pdf), ([0.0; 3], 0.0), "{what}: {q:?}");
        }
    }
    // From below the surface every sampler gives up.
    let below: Vec<Case> = cases
        .iter()
        .map(|c| Case {
            wo: [0.6, 0.0, -0.8],
            ..*c
        })
        .collect();
    for (case, samples) in below.iter().zip(kernel.sample(&below, 4, 1)) {
        for s in samples {
            assert_eq!(
                (s.pdf, s.weight),
                (0.0, [0.0; 3]),
                "{}: {s:?}",
                case.describe()
            );
        }
    }
    println!(
        "{} cases x 256 samples: all finite, {lost} lost",
        cases.len()
    );
}

#[test]
fn microfacet_terms_satisfy_their_definitions() {
    // Lambda from its closed form (Heitz 2014, eq. 72) in f64; G1, G2 and the pdfs from it.
    let roughness = [0.05f32, 0.3, 0.7, 1.0];
    let cases: Vec<Case> = roughness
        .iter()
        .map(|r| Case::new(Lobe::Conductor, material(1.0, 1.0, *r, 1.5), 1.0))
        .collect();
    let mut queries = Vec::new();
    for c in 0..cases.len() {
        for k in 0..256 {
            queries.push((c, direction(5, k), direction(6, k)));
        }
    }
    let terms = Kernel::new().microfacet(&cases, &queries);
    for ((c, wo, wi), t) in queries.iter().zip(&terms) {
        let alpha = albedo_table::alpha(f64::from(roughness[*c]));
        let lambda = |w: [f32; 3]| {
            let z = f64::from(w[2]);
            let tan2 = (1.0 - z * z).max(0.0) / (z * z);
            0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0)
        };
        let (lo, li) = (lambda(*wo), lambda(*wi));
        let g1 = 1.0 / (1.0 + lo);
        let g2 = 1.0 / (1.0 + lo + li);
        let (zo, zi) = (f64::from(wo[2]), f64::from(wi[2]));
        let t: Vec<f64> = t.iter().map(|v| f64::from(*v)).collect();
        let what = format!("alpha {alpha}, wo {wo:?}, wi {wi:?}: {t:?}");
        let close = |a: f64, b: f64| (a - b).abs() <= 2e-5 * b.abs().max(1e-3);
        assert!(close(t[0], lo), "Lambda(wo) {} vs {lo}: {what}", t[0]);
        assert!(close(t[1], g1), "G1 {} vs {g1}: {what}", t[1]);
        assert!(close(t[2], g2), "G2 {} vs {g2}: {what}", t[2]);
        assert!(
            close(t[3], g2 / g1),
            "G2 / G1 {} vs {}: {what}",
            t[3],
            g2 / g1
        );
        let v = g2 / (4.0 * zo * zi);
        assert!(close(t[4], v), "V {} vs {v}: {what}", t[4]);
        // D V and the two forms of the reflection pdf, G1(wo) D / (4 wo.z), share D.
        let d = t[5] / t[4];
        let pdf = g1 * d / (4.0 * zo);
        assert!(
            close(t[6], pdf) && close(t[7], pdf),
            "pdfs {} {} vs {pdf}: {what}",
            t[6],
            t[7]
        );
    }
}

/// The unpolarised Fresnel reflectance in f64, from Snell's law with n1 on the side of the
/// light: the average of the s and p reflectances; and the transmitted cosine (0 for total
/// internal reflection).
fn fresnel_reference(cos_i: f64, eta: f64) -> (f64, f64) {
    let (n1, n2, c) = if cos_i >= 0.0 {
        (1.0, eta, cos_i)
    } else {
        (eta, 1.0, -cos_i)
    };
    let sin_t = n1 / n2 * (1.0 - c * c).sqrt();
    if sin_t >= 1.0 {
        return (1.0, 0.0);
    }
    let t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (n1 * c - n2 * t) / (n1 * c + n2 * t);
    let rp = (n1 * t - n2 * c) / (n1 * t + n2 * c);
    (0.5 * (rs * rs + rp * rp), t)
}

#[test]
fn fresnel_matches_the_closed_forms() {
    let kernel = Kernel::new();
    let mut queries = Vec::new();
    for eta in [1.0f32, 1.33, 1.5, 2.4, 1.0 / 1.5] {
        for k in 0..=200 {
            queries.push((k as f32 / 100.0 - 1.0, eta));
        }
    }
    let values = kernel.fresnel(&queries);
    for ((c, eta), [exact, schlick]) in queries.iter().zip(&values) {
        let (reference, cos_t) = fresnel_reference(f64::from(*c), f64::from(*eta));
        // f32 rounding, amplified near the critical angle: the transmitted cosine
        // sqrt(1 - sin^2) has absolute error ~ 2^-24 / cos_t.
        let tolerance = 2e-6 + 4.0 * 2f64.powi(-24) / cos_t.max(1e-3);
        assert!(
            (f64::from(*exact) - reference).abs() < tolerance,
            "fresnel_dielectric({c}, {eta}) = {exact}, expected {reference}"
        );
        let f0 = ((f64::from(*eta) - 1.0) / (f64::from(*eta) + 1.0)).powi(2);
        let s = f0 + (1.0 - f0) * (1.0 - f64::from(c.abs())).powi(5);
        assert!(
            (f64::from(*schlick) - s).abs() < 2e-6,
            "Schlick({c}, {eta}) = {schlick}, expected {s}"
        );
    }
    // Seen from inside at the refracted angle, the interface reflects as much.
    let eta = 1.5f64;
    let mut pairs = Vec::new();
    for k in 1..20 {
        let cos_i = k as f64 / 20.0;
        let sin_t = (1.0 - cos_i * cos_i).sqrt() / eta;
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        pairs.push((cos_i as f32, eta as f32));
        pairs.push((-cos_t as f32, eta as f32));
    }
    let values = kernel.fresnel(&pairs);
    for (q, v) in pairs.chunks_exact(2).zip(values.chunks_exact(2)) {
        // Inside, the light arrives near the critical angle when outside it grazes: the same
        // f32 amplification, with the outside cosine as the transmitted one.
        let tolerance = 2e-6 + 4.0 * 2f64.powi(-24) / f64::from(q[0].0);
        assert!(
            f64::from((v[0][0] - v[1][0]).abs()) < tolerance,
            "F({}) = {} but F({}) = {} from inside",
            q[0].0,
            v[0][0],
            q[1].0,
            v[1][0]
        );
    }
    // Total internal reflection beyond the critical angle.
    let tir = kernel.fresnel(&[(-0.3, 1.5), (-0.8, 1.5)]);
    assert_eq!(tir[0][0], 1.0);
    assert!(tir[1][0] < 1.0);
}
