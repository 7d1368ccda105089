//! The sheen and clearcoat layers of shaders/lib/gltf_layers.wgsl: without layers the material
//! is exactly the base; with them it is the composition the file documents, with lobes that
//! match their closed forms (in f64 here); and a white base under full sheen or clearcoat
//! reflects at most all the light, by Monte Carlo on the device.

use super::consistency::uniform;
use super::sheen_table;
use super::{material, Case, Grid, Kernel, Lobe};
use bounce::gpu_types::PbrParams;

/// A direction uniform over the sphere (so below the surface too).
fn direction(stream: u64, index: u64) -> [f32; 3] {
    let z = 2.0 * uniform(stream, 2 * index) - 1.0;
    let phi = 2.0 * std::f64::consts::PI * uniform(stream, 2 * index + 1);
    let r = (1.0 - z * z).max(0.0).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    let l = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.map(|x| x / l)
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3).map(|k| f64::from(a[k]) * f64::from(b[k])).sum()
}

/// A clearcoat normal leaning 0.5 rad towards wo (-x; in the plane of wo, which the
/// quadrature's phi symmetry needs), so that grazing views still see the coat from above.
pub const TILTED: [f32; 3] = [-0.479_425_55, 0.0, 0.877_582_6];

/// A base with sheen (colour, roughness) and clearcoat (factor, roughness, normal).
pub fn layered(
    base: PbrParams,
    sheen: ([f32; 3], f32),
    clearcoat: (f32, f32, [f32; 3]),
) -> PbrParams {
    PbrParams {
        sheen_color: sheen.0,
        sheen_roughness: sheen.1,
        clearcoat: clearcoat.0,
        clearcoat_roughness: clearcoat.1,
        clearcoat_normal: clearcoat.2,
        ..base
    }
}

/// The extension's blend factor clearcoat * F(n_c.wo), F Schlick's with f0 = 0.04.
fn blend(m: &PbrParams, wo: [f32; 3]) -> f64 {
    let c = dot(unit(m.clearcoat_normal), wo).clamp(0.0, 1.0);
    f64::from(m.clearcoat.clamp(0.0, 1.0)) * (0.04 + 0.96 * (1.0 - c).powi(5))
}

/// The clearcoat lobe D V (GGX, height-correlated) around the coat normal with the coat's
/// cosine over the shading one, in f64.
fn clearcoat_reference(m: &PbrParams, wo: [f32; 3], wi: [f32; 3]) -> f64 {
    let n = unit(m.clearcoat_normal);
    let (co, ci) = (dot(n, wo), dot(n, wi));
    if wo[2] <= 0.0 || wi[2] <= 0.0 || co <= 0.0 || ci <= 0.0 {
        return 0.0;
    }
    let r = f64::from(m.clearcoat_roughness);
    let a2 = (r * r).max(1e-3).powi(2);
    let h: Vec<f64> = (0..3).map(|k| f64::from(wo[k] + wi[k])).collect();
    let ch = (0..3).map(|k| h[k] * f64::from(n[k])).sum::<f64>()
        / h.iter().map(|x| x * x).sum::<f64>().sqrt();
    let d = a2 / (std::f64::consts::PI * (ch * ch * (a2 - 1.0) + 1.0).powi(2));
    let root = |c: f64| (a2 + (1.0 - a2) * c * c).sqrt();
    let v = 0.5 / (co * root(ci) + ci * root(co));
    blend(m, wo) * d * v * ci / f64::from(wi[2])
}

/// E of the sheen scaling, max(E(wo), E(wi)), from the committed table as the shader reads it.
fn sheen_albedo(table: &[f64], m: &PbrParams, wo: [f32; 3], wi: [f32; 3]) -> f64 {
    let r = f64::from(m.sheen_roughness);
    let e = sheen_table::lookup(table, f64::from(wo[2]), r);
    if wi[2] > 0.0 {
        return e.max(sheen_table::lookup(table, f64::from(wi[2]), r));
    }
    e
}

/// The white sheen lobe D V / max(1, E) (sheen_table's f64 integrand over the cosine).
fn sheen_reference(table: &[f64], m: &PbrParams, wo: [f32; 3], wi: [f32; 3]) -> f64 {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return 0.0;
    }
    let alpha = sheen_table::alpha(f64::from(m.sheen_roughness));
    let w = |v: [f32; 3]| v.map(f64::from);
    let lobe = sheen_table::integrand(alpha, w(wo), w(wi)) / f64::from(wi[2]);
    lobe / sheen_albedo(table, m, wo, wi).max(1.0)
}

/// The albedo scaling beneath the sheen.
fn sheen_scale(table: &[f64], m: &PbrParams, wo: [f32; 3], wi: [f32; 3]) -> f64 {
    let strength = m
        .sheen_color
        .iter()
        .fold(0.0f32, |a, c| a.max(c.clamp(0.0, 1.0)));
    (1.0 - f64::from(strength) * sheen_albedo(table, m, wo, wi)).max(0.0)
}

#[test]
fn without_layers_the_material_is_exactly_the_base() {
    // Layer parameters other than the factors must not matter while the factors are 0.
    let mut bases = Vec::new();
    for (base, metallic, roughness) in [(0.8, 0.0, 0.3), (0.9, 1.0, 0.6), (0.2, 0.5, 0.05)] {
        let m = layered(
            material(base, metallic, roughness, 1.5),
            ([0.0; 3], 0.7),
            (0.0, 0.2, TILTED),
        );
        for cos_o in [0.05, 0.5, 1.0] {
            bases.push(Case::new(Lobe::Pbr, m, cos_o));
        }
    }
    let materials: Vec<Case> = bases
        .iter()
        .map(|c| Case {
            lobe: Lobe::Material as u32,
            ..*c
        })
        .collect();
    let kernel = Kernel::new();
    let mut queries = Vec::new();
    for (c, case) in bases.iter().enumerate() {
        for k in 0..256 {
            queries.push((c, case.wo, direction(c as u64, k)));
        }
    }
    let (base, layered) = (
        kernel.eval(&bases, &queries),
        kernel.eval(&materials, &queries),
    );
    for ((q, b), l) in queries.iter().zip(&base).zip(&layered) {
        assert!(
            b.f == l.f && b.pdf.to_bits() == l.pdf.to_bits(),
            "{}: at {:?} the material gives {l:?}, the base {b:?}",
            materials[q.0].describe(),
            q.2
        );
    }
    // Case k draws from the same stream in both lists: the samples must be the same bits.
    let (base, layered) = (
        kernel.sample(&bases, 512, 3),
        kernel.sample(&materials, 512, 3),
    );
    for (c, (b, l)) in base.iter().zip(&layered).enumerate() {
        for (b, l) in b.iter().zip(l) {
            let bits = |s: &super::Sample| {
                (
                    s.wi.map(f32::to_bits),
                    s.pdf.to_bits(),
                    s.weight.map(f32::to_bits),
                )
            };
            assert_eq!(bits(b), bits(l), "{}", materials[c].describe());
        }
    }
}

#[test]
fn layers_compose_as_documented_and_match_their_closed_forms() {
    let table = sheen_table::committed();
    let mut cases = Vec::new();
    for (base, metallic, roughness, compensation) in [(0.8, 0.0, 0.4, 1), (0.6, 1.0, 0.2, 0)] {
        let mut b = material(base, metallic, roughness, 1.5);
        b.energy_compensation = compensation;
        for (sheen, clearcoat) in [
            (([0.9, 0.5, 0.2], 0.35), (0.0, 0.0, [0.0, 0.0, 1.0])),
            (([0.0; 3], 0.0), (0.8, 0.15, [0.0, 0.0, 1.0])),
            (([0.0; 3], 0.0), (1.0, 0.4, TILTED)),
            (([1.0; 3], 0.8), (0.6, 0.3, TILTED)),
            (([0.3, 1.0, 0.6], 0.05), (1.0, 0.0, [0.6, 0.0, 0.8])),
        ] {
            for cos_o in [0.02, 0.3, 0.8, 1.0] {
                cases.push(Case::new(
                    Lobe::Material,
                    layered(b, sheen, clearcoat),
                    cos_o,
                ));
            }
        }
    }
    let lobes = |lobe: Lobe| -> Vec<Case> {
        cases
            .iter()
            .map(|c| Case {
                lobe: lobe as u32,
                ..*c
            })
            .collect()
    };
    let kernel = Kernel::new();
    let mut queries = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        let mirror = [-case.wo[0], -case.wo[1], case.wo[2]];
        for wi in [mirror, [0.0, 0.0, 1.0], [1.0, 0.0, 1e-6], [-0.6, 0.0, -0.8]] {
            queries.push((c, case.wo, wi));
        }
        for k in 0..200 {
            queries.push((c, case.wo, direction(100 + c as u64, k)));
        }
    }
    let full = kernel.eval(&cases, &queries);
    let base = kernel.eval(&lobes(Lobe::Pbr), &queries);
    let sheen = kernel.eval(&lobes(Lobe::Sheen), &queries);
    let coat = kernel.eval(&lobes(Lobe::Clearcoat), &queries);
    let (mut worst_lobe, mut worst_sum) = (0.0f64, 0.0f64);
    for (k, &(c, wo, wi)) in queries.iter().enumerate() {
        let m = &cases[c].material;
        let what = format!("{} at wi {wi:?}", cases[c].describe());
        let values = [full[k].f, base[k].f, sheen[k].f, coat[k].f];
        assert!(
            values.iter().flatten().all(|v| v.is_finite() && *v >= 0.0)
                && full[k].pdf.is_finite()
                && full[k].pdf >= 0.0,
            "{what}: {:?}",
            (full[k], base[k], sheen[k], coat[k])
        );
        // The lobes against f64; f32 rounding of h amplified by narrow lobes near their peak.
        let coat_ref = clearcoat_reference(m, wo, wi);
        let sheen_ref = sheen_reference(&table, m, wo, wi);
        let coat_error = (f64::from(coat[k].f[0]) - coat_ref).abs() / coat_ref.max(1.0);
        let sheen_white = f64::from(sheen[k].f[0]) / f64::from(m.sheen_color[0]).max(1e-30);
        let sheen_error = if m.sheen_color[0] > 0.0 {
            (sheen_white - sheen_ref).abs() / sheen_ref.max(1e-3)
        } else {
            f64::from(sheen[k].f[0])
        };
        worst_lobe = worst_lobe.max(coat_error).max(sheen_error);
        assert!(
            coat_error < 1e-3,
            "{what}: clearcoat {} vs f64 {coat_ref}",
            coat[k].f[0]
        );
        assert!(
            sheen_error < 1e-3,
            "{what}: sheen {sheen_white} vs f64 {sheen_ref}"
        );
        // The composition, per channel, with the scaling and blend computed here.
        let scale = sheen_scale(&table, m, wo, wi);
        let b = blend(m, wo);
        for ch in 0..3 {
            let expected = f64::from(coat[k].f[ch])
                + (1.0 - b) * (f64::from(sheen[k].f[ch]) + scale * f64::from(base[k].f[ch]));
            let error = (f64::from(full[k].f[ch]) - expected).abs() / expected.max(1e-3);
            worst_sum = worst_sum.max(error);
            assert!(
                error < 2e-5,
                "{what}: material {:?} channel {ch}, composition {expected} (blend {b}, \
                 sheen scale {scale})",
                full[k].f
            );
        }
    }
    println!(
        "{} queries: lobes vs f64 within {worst_lobe:.2e}, composition within {worst_sum:.2e}",
        queries.len()
    );
    // With a reciprocal base (the specification's model) and sheen alone, the min form of the
    // albedo scaling keeps the material reciprocal.
    let mut reciprocal = Vec::new();
    for (r, metallic) in [(0.3, 0.0), (0.8, 1.0), (0.05, 0.5)] {
        let mut b = material(0.7, metallic, 0.4, 1.5);
        b.energy_compensation = 0;
        let m = layered(b, ([1.0, 0.6, 0.8], r), (0.0, 0.0, [0.0, 0.0, 1.0]));
        reciprocal.push(Case::new(Lobe::Material, m, 1.0));
    }
    let mut pairs = Vec::new();
    for c in 0..reciprocal.len() {
        for k in 0..256 {
            let (a, b) = (direction(7, k), direction(8, k));
            let (a, b) = ([a[0], a[1], a[2].abs()], [b[0], b[1], b[2].abs()]);
            pairs.push((c, a, b));
            pairs.push((c, b, a));
        }
    }
    let evals = kernel.eval(&reciprocal, &pairs);
    for (e, q) in evals.chunks_exact(2).zip(pairs.chunks_exact(2)) {
        let scale = e[0].f.iter().fold(0.0f32, |m, f| m.max(*f)).max(1e-30);
        for ch in 0..3 {
            assert!(
                (e[0].f[ch] - e[1].f[ch]).abs() / scale < 1e-5,
                "{}: f({:?}, {:?}) = {:?}, swapped {:?}",
                reciprocal[q[0].0].describe(),
                q[0].1,
                q[0].2,
                e[0].f,
                e[1].f
            );
        }
    }
}

const FURNACE_SAMPLES: u32 = 1 << 18;
/// Standard errors allowed in each comparison.
const SIGMAS: f64 = 4.0;

#[test]
fn white_bases_under_full_layers_reflect_at_most_all_light() {
    let table = sheen_table::committed();
    // Grazing views of smooth sheens are where the Charlie lobe alone would gain energy.
    let cos_o = [0.02f32, 0.4, 1.0];
    let none = ([0.0; 3], 0.0);
    let no_coat = (0.0, 0.0, [0.0, 0.0, 1.0]);
    // Per white base (metal, dielectric; compensated) and angle: the base alone, then sheen
    // and clearcoat at two roughnesses each (layered, then the layer's lobe alone).
    let mut cases = Vec::new();
    for metallic in [1.0, 0.0] {
        let base = material(1.0, metallic, 0.5, 1.5);
        for c in cos_o {
            cases.push(Case::new(Lobe::Pbr, base, c));
            for r in [0.1, 0.8] {
                let m = layered(base, ([1.0; 3], r), no_coat);
                cases.push(Case::new(Lobe::Material, m, c));
                cases.push(Case::new(Lobe::Sheen, m, c));
            }
            for (r, normal) in [(0.1, [0.0, 0.0, 1.0]), (0.5, TILTED)] {
                let m = layered(base, none, (1.0, r, normal));
                cases.push(Case::new(Lobe::Material, m, c));
                cases.push(Case::new(Lobe::Clearcoat, m, c));
            }
        }
    }
    let kernel = Kernel::new();
    let started = std::time::Instant::now();
    let stats = kernel.stats(&cases, FURNACE_SAMPLES, Grid { z: 1, phi: 1 }, 41);
    println!(
        "{} cases x {FURNACE_SAMPLES} samples: {:.2} s",
        cases.len(),
        started.elapsed().as_secs_f64()
    );
    let estimate = |k: usize| {
        let (mean, error) = stats[k].mean_and_error();
        (mean[0], error[0])
    };
    let mut failures = Vec::new();
    let per_angle = 9;
    for group in 0..cases.len() / per_angle {
        let first = group * per_angle;
        let (base, base_sigma) = estimate(first);
        // What the base itself gains through its compensation's interpolation error.
        let excess = (base - 1.0).max(0.0);
        let wo = cases[first].wo;
        for k in (first + 1..first + per_angle).step_by(2) {
            let (m, lobe) = (&cases[k].material, estimate(k + 1));
            let (albedo, sigma) = estimate(k);
            let what = cases[k].describe();
            println!(
                "{what}: albedo {albedo:.5} +- {sigma:.5} (base {base:.5}, layer lobe {:.5})",
                lobe.0
            );
            if albedo > 1.0 + excess + SIGMAS * sigma {
                failures.push(format!(
                    "{what}: albedo {albedo:.5} +- {sigma:.5} exceeds 1"
                ));
            }
            if m.sheen_color[0] > 0.0 {
                // Scaling by at most 1 - E_table(wo): the base keeps at most that share,
                // the sheen lobe adds its own albedo.
                let e = sheen_table::lookup(&table, f64::from(wo[2]), f64::from(m.sheen_roughness));
                let bound = lobe.0 + (1.0 - e).max(0.0) * base;
                let spread = (sigma.powi(2) + lobe.1.powi(2) + base_sigma.powi(2)).sqrt();
                if albedo > bound + SIGMAS * spread {
                    failures.push(format!(
                        "{what}: albedo {albedo:.5} above sheen {:.5} + (1 - E {e:.5}) base {base:.5}",
                        lobe.0
                    ));
                }
                // The table is the lobe's albedo (to its interpolation between nodes) where
                // the lobe is not normalised; where it is, the lobe keeps at most all.
                let exact = sheen_table::albedo(
                    f64::from(wo[2]),
                    sheen_table::alpha(f64::from(m.sheen_roughness)),
                    1e-6,
                );
                println!("  sheen lobe: table {e:.5}, f64 {exact:.5}");
                // Normalised somewhere (at wo or at some wi) when the roughness's row of the
                // table exceeds 1 anywhere.
                let r = f64::from(m.sheen_roughness);
                let normalised = (0..sheen_table::SIZE)
                    .any(|i| sheen_table::lookup(&table, sheen_table::node_mu(i), r) > 1.0);
                let wrong = if normalised {
                    lobe.0 > 1.0 + SIGMAS * lobe.1
                } else {
                    (lobe.0 - exact).abs() > SIGMAS * lobe.1 + 1e-4 || (e - exact).abs() > 0.01
                };
                if wrong {
                    failures.push(format!(
                        "{what}: sheen lobe albedo {:.5} +- {:.5}, table {e:.5}, f64 {exact:.5}",
                        lobe.0, lobe.1
                    ));
                }
            } else {
                // The blend depends on wo alone: the coat's albedo plus the attenuated base's.
                let expected = lobe.0 + (1.0 - blend(m, wo)) * base;
                let spread = (sigma.powi(2) + lobe.1.powi(2) + base_sigma.powi(2)).sqrt();
                if (albedo - expected).abs() > SIGMAS * spread {
                    failures.push(format!(
                        "{what}: albedo {albedo:.5} +- {sigma:.5}, coat {:.5} + (1 - blend) base = {expected:.5}",
                        lobe.0
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn degenerate_layers_stay_finite() {
    // Smoothest and roughest layers, coat normals towards, away from and across wo, views
    // from grazing to normal and from below.
    let mut cases = Vec::new();
    for (sheen_roughness, coat_roughness) in [(0.0, 0.0), (1.0, 1.0), (0.02, 0.6)] {
        for normal in [[0.0, 0.0, 1.0], TILTED, [0.8, 0.0, 0.6], [0.0, 0.6, 0.8]] {
            for metallic in [0.0, 1.0] {
                let m = layered(
                    material(0.9, metallic, 0.3, 1.5),
                    ([1.0, 0.0, 0.5], sheen_roughness),
                    (1.0, coat_roughness, normal),
                );
                for cos_o in [1e-6f32, 1e-4, 0.05, 1.0] {
                    cases.push(Case::new(Lobe::Material, m, cos_o));
                }
            }
        }
    }
    let kernel = Kernel::new();
    let mut lost = 0;
    for (case, samples) in cases.iter().zip(kernel.sample(&cases, 256, 13)) {
        for s in samples {
            let finite = s.wi.iter().chain(&s.weight).all(|v| v.is_finite()) && s.pdf.is_finite();
            assert!(finite && s.pdf >= 0.0, "{}: {s:?}", case.describe());
            assert!(
                s.weight.iter().all(|w| *w >= 0.0),
                "{}: {s:?}",
                case.describe()
            );
            if s.pdf > 0.0 {
                assert!(s.wi[2] > 0.0, "{}: {s:?}", case.describe());
            } else {
                lost += 1;
                assert_eq!(s.weight, [0.0; 3], "{}: {s:?}", case.describe());
            }
        }
    }
    let below = [0.6, 0.0, -0.8];
    let mut queries = Vec::new();
    for (c, case) in cases.iter().enumerate() {
        let mirror = [-case.wo[0], -case.wo[1], case.wo[2]];
        for wi in [
            [1.0, 0.0, 1e-6],
            [0.0, 0.0, 1.0],
            mirror,
            below,
            [-0.6, 0.0, 1e-7],
        ] {
            queries.push((c, case.wo, wi));
        }
        queries.push((c, below, [0.0, 0.0, 1.0]));
    }
    for (q, e) in queries.iter().zip(kernel.eval(&cases, &queries)) {
        let what = format!("{} at {q:?}: {e:?}", cases[q.0].describe());
        assert!(
            e.f.iter()
                .chain(&e.weight)
                .all(|v| v.is_finite() && *v >= 0.0)
                && e.pdf.is_finite()
                && e.pdf >= 0.0,
            "{what}"
        );
        if q.1[2] <= 0.0 || q.2[2] <= 0.0 {
            assert_eq!((e.f, e.pdf), ([0.0; 3], 0.0), "{what}");
        }
    }
    println!(
        "{} cases x 256 samples: all finite, {lost} lost",
        cases.len()
    );
}
