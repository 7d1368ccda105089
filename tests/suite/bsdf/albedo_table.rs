//! The GGX albedo tables of src/ggx_albedo/table.rs: their generator (double precision, on the
//! CPU) and the checks that the committed file is what it generates and what the WGSL lobe
//! integrates to. Run with `BOUNCE_UPDATE_ALBEDO_TABLE=1` to rewrite the file.
//!
//! E(mu, r) is the directional albedo of the single-scattering GGX lobe with F = 1 and E_s the
//! same with F = (1 - wo.h)^5, at cos theta_o = mu and roughness r (alpha = max(r^2, 1e-3)):
//! integrals of f cos over the hemisphere by adaptive Simpson, in f64 and independent of the
//! WGSL code and of its sampling.

use std::fmt::Write as _;
use std::path::PathBuf;

use rayon::prelude::*;

/// Nodes per axis: x = sqrt(mu) and r, each uniform over [0, 1].
pub const SIZE: usize = 32;
/// GGX_ALPHA_MIN of shaders/lib/microfacet.wgsl.
const ALPHA_MIN: f64 = 1e-3;
/// Decimals written to the file.
const DECIMALS: usize = 6;

const UPDATE_VAR: &str = "BOUNCE_UPDATE_ALBEDO_TABLE";

pub fn table_path() -> PathBuf {
    crate::common::repo().join("src/ggx_albedo/table.rs")
}

pub fn node_mu(i: usize) -> f64 {
    let x = i as f64 / (SIZE - 1) as f64;
    x * x
}

pub fn node_roughness(j: usize) -> f64 {
    j as f64 / (SIZE - 1) as f64
}

pub fn alpha(roughness: f64) -> f64 {
    (roughness * roughness).max(ALPHA_MIN)
}

type V3 = [f64; 3];

/// sqrt(alpha^2 + (1 - alpha^2) cos^2) of a unit vector.
fn lambda_root(alpha: f64, w: V3) -> f64 {
    (w[2] * w[2] + alpha * alpha * (w[0] * w[0] + w[1] * w[1])).sqrt()
}

/// (f cos, f cos (1 - wo.h)^5) of the GGX lobe with F = 1: D(h) V(wo, wi) cos theta_i (the
/// glTF specification's D and height-correlated V), with D = alpha^2 |h|^4 / (pi (x^2 + y^2 +
/// alpha^2 z^2)^2) for the unnormalised h = wo + wi.
fn integrand(alpha: f64, wo: V3, wi: V3) -> [f64; 2] {
    let h = [wo[0] + wi[0], wo[1] + wi[1], wo[2] + wi[2]];
    let length2 = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
    let a2 = alpha * alpha;
    let t = h[0] * h[0] + h[1] * h[1] + a2 * h[2] * h[2];
    let d = a2 * length2 * length2 / (std::f64::consts::PI * t * t);
    let (co, ci) = (wo[2], wi[2]);
    let f_cos = d * 0.5 * ci / (co * lambda_root(alpha, wi) + ci * lambda_root(alpha, wo));
    let m = 1.0 - (wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2]) / length2.sqrt();
    [f_cos, f_cos * (m * m) * (m * m) * m]
}

/// The direction at (u, phi), u = sqrt(1 - cos theta): smooth at the normal.
fn direction(u: f64, phi: f64) -> V3 {
    let z = (1.0 - u * u).max(1e-12);
    let r = u * (2.0 - u * u).max(0.0).sqrt();
    [r * phi.cos(), r * phi.sin(), z]
}

/// Composite Simpson with 4 x 4 intervals of both integrals over (u0, u1) x (p0, p1).
fn simpson(alpha: f64, wo: V3, [u0, u1, p0, p1]: [f64; 4]) -> [f64; 2] {
    const N: usize = 4;
    let weight = |i: usize| match i {
        0 | N => 1.0,
        i if i % 2 == 1 => 4.0,
        _ => 2.0,
    };
    let (du, dp) = ((u1 - u0) / N as f64, (p1 - p0) / N as f64);
    let mut sum = [0.0; 2];
    for i in 0..=N {
        let u = u0 + i as f64 * du;
        for j in 0..=N {
            let v = integrand(alpha, wo, direction(u, p0 + j as f64 * dp));
            // dz = 2 u du.
            let w = weight(i) * weight(j) * 2.0 * u;
            sum[0] += w * v[0];
            sum[1] += w * v[1];
        }
    }
    sum.map(|s| s * du * dp / 9.0)
}

/// Deepest refinement of a rectangle.
const MAX_DEPTH: u32 = 24;

fn normalize(v: V3) -> V3 {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

/// (E, E_s) in the limit mu -> 0, where the mirror direction meets -wo and f cos becomes
/// singular there. In that limit every reflection of a visible normal stays above the surface
/// and its weight G2 / G1(wo) tends to 1, so E = 1 and E_s is the mean of (1 - wo.h)^5 over
/// visible normals, a smooth function of the spherical-cap sample numbers (Dupuy & Benyoub
/// 2023): the midpoint rule on an n x n grid.
fn grazing_albedo(alpha: f64, n: usize) -> [f64; 2] {
    let wo_std = [1.0, 0.0, 0.0];
    let mut e_s = 0.0;
    for b in 0..n {
        let z = 1.0 - (b as f64 + 0.5) / n as f64;
        let sin_theta = (1.0 - z * z).max(0.0).sqrt();
        for a in 0..n {
            let phi = 2.0 * std::f64::consts::PI * (a as f64 + 0.5) / n as f64;
            let h_std = [sin_theta * phi.cos() + wo_std[0], sin_theta * phi.sin(), z];
            let h = normalize([alpha * h_std[0], alpha * h_std[1], h_std[2].max(0.0)]);
            let m = 1.0 - h[0];
            e_s += (m * m) * (m * m) * m;
        }
    }
    [1.0, e_s / (n * n) as f64]
}

/// The generator's accuracy: enough for six decimals.
const TOLERANCE: f64 = 1e-7;

/// (E, E_s) at cos theta_o = mu: adaptive Simpson of f cos over the hemisphere of wi in
/// (u, phi) (half of it: the lobe is symmetric about the plane of wo), each rectangle split
/// into quadrants until they agree with it to `tolerance` relative (1e-5 of that absolute),
/// with the Richardson correction.
pub fn albedo(mu: f64, alpha: f64, tolerance: f64) -> [f64; 2] {
    if mu == 0.0 {
        return grazing_albedo(alpha, 1024);
    }
    let wo = [(1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu];
    let pi = std::f64::consts::PI;
    let mut stack: Vec<([f64; 4], [f64; 2], u32)> = Vec::new();
    for i in 0..8 {
        for k in 0..8 {
            let b = [
                i as f64 / 8.0,
                (i + 1) as f64 / 8.0,
                k as f64 * pi / 8.0,
                (k + 1) as f64 * pi / 8.0,
            ];
            stack.push((b, simpson(alpha, wo, b), 0));
        }
    }
    let (mut total, mut unresolved) = ([0.0; 2], 0);
    while let Some(([u0, u1, p0, p1], whole, depth)) = stack.pop() {
        let (um, pm) = (0.5 * (u0 + u1), 0.5 * (p0 + p1));
        let quads = [
            [u0, um, p0, pm],
            [u0, um, pm, p1],
            [um, u1, p0, pm],
            [um, u1, pm, p1],
        ];
        let values = quads.map(|q| simpson(alpha, wo, q));
        let refined = [0, 1].map(|c| values.iter().map(|v| v[c]).sum::<f64>());
        let converged =
            (0..2).all(|c| (refined[c] - whole[c]).abs() <= tolerance * (refined[c].abs() + 1e-5));
        if converged || depth >= MAX_DEPTH {
            unresolved += usize::from(!converged);
            for c in 0..2 {
                total[c] += refined[c] + (refined[c] - whole[c]) / 15.0;
            }
        } else {
            for (q, v) in quads.into_iter().zip(values) {
                stack.push((q, v, depth + 1));
            }
        }
    }
    // A few rectangles around a point; more would be a feature the rule misses.
    assert!(
        unresolved <= 64,
        "albedo({mu}, {alpha}): {unresolved} rectangles unresolved"
    );
    total.map(|t| 2.0 * t)
}

/// Row-major (roughness row j, column i) (E, E_s) and per row the averages.
pub struct Table {
    pub values: Vec<[f64; 2]>,
    pub averages: Vec<[f64; 3]>,
}

/// The cosine-weighted averages 2 int g(mu) mu dmu = 4 int g(x) x^3 dx of g = (E, E_s, E_s/E)
/// with E and E_s linear in x = sqrt(mu) between nodes, as the shader interpolates them:
/// 5-point Gauss-Legendre per interval (exact for the polynomial parts).
pub fn averages(row: &[[f64; 2]]) -> [f64; 3] {
    const NODES: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683,
        0.0,
        0.538_469_310_105_683,
        0.906_179_845_938_664,
    ];
    const WEIGHTS: [f64; 5] = [
        0.236_926_885_056_189,
        0.478_628_670_499_366,
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
    ];
    let h = 1.0 / (SIZE - 1) as f64;
    let mut sum = [0.0; 3];
    for i in 0..SIZE - 1 {
        for (t, w) in NODES.iter().zip(WEIGHTS) {
            let f = 0.5 * (t + 1.0);
            let x = (i as f64 + f) * h;
            let e = row[i][0] + (row[i + 1][0] - row[i][0]) * f;
            let e_s = row[i][1] + (row[i + 1][1] - row[i][1]) * f;
            let weight = 4.0 * x * x * x * w * 0.5 * h;
            sum[0] += weight * e;
            sum[1] += weight * e_s;
            sum[2] += weight * e_s / e;
        }
    }
    sum
}

fn round(v: f64) -> f64 {
    let scale = 10f64.powi(DECIMALS as i32);
    (v * scale).round() / scale
}

/// Every entry, in parallel; the averages from the entries as written, so that the file is
/// consistent with itself.
fn generate() -> Table {
    let values: Vec<[f64; 2]> = (0..SIZE * SIZE)
        .into_par_iter()
        .map(|k| {
            let [e, e_s] = albedo(
                node_mu(k % SIZE),
                alpha(node_roughness(k / SIZE)),
                TOLERANCE,
            );
            [round(e), round(e_s)]
        })
        .collect();
    let averages = values.chunks(SIZE).map(averages).collect();
    Table { values, averages }
}

fn render(table: &Table) -> String {
    let mut out = String::new();
    let d = DECIMALS;
    let last = SIZE - 1;
    let _ = writeln!(
        out,
        "//! Generated by tests/suite/bsdf/albedo_table.rs: do not edit; regenerate with\n\
         //! `{UPDATE_VAR}=1 cargo test --test suite albedo_table`.\n\
         //!\n\
         //! Directional albedo of the single-scattering GGX lobe of shaders/lib/microfacet.wgsl\n\
         //! (height-correlated Smith G2): E with F = 1 and E_s with F = (1 - wo.h)^5, at\n\
         //! cos theta_o = (i / {last})^2 and roughness j / {last} (alpha = max(roughness^2, 1e-3)),\n\
         //! and their cosine-weighted averages over cos theta_o.\n\
         \n\
         #![allow(clippy::approx_constant, clippy::excessive_precision)]\n\
         \n\
         /// Nodes per axis.\n\
         pub const SIZE: usize = {SIZE};\n\
         \n\
         /// Entry j * SIZE + i: (E, E_s) at cos theta_o = (i / {last})^2, roughness j / {last}.\n\
         #[rustfmt::skip]\n\
         pub const GGX_ALBEDO: [[f32; 2]; SIZE * SIZE] = ["
    );
    for row in table.values.chunks(SIZE) {
        for line in row.chunks(4) {
            let cells: Vec<String> = line
                .iter()
                .map(|[e, s]| format!("[{e:.d$}, {s:.d$}]"))
                .collect();
            let _ = writeln!(out, "    {},", cells.join(", "));
        }
    }
    let _ = writeln!(
        out,
        "];\n\n\
         /// Per roughness row j: the averages 2 int g(mu) mu dmu of g = (E, E_s, E_s / E).\n\
         #[rustfmt::skip]\n\
         pub const GGX_ALBEDO_AVERAGE: [[f32; 3]; SIZE] = ["
    );
    for [a, b, c] in &table.averages {
        let _ = writeln!(out, "    [{a:.d$}, {b:.d$}, {c:.d$}],");
    }
    let _ = writeln!(out, "];");
    out
}

/// The committed table, as the library compiled it.
pub fn committed() -> Table {
    use bounce::ggx_albedo::{GGX_ALBEDO, GGX_ALBEDO_AVERAGE};
    assert_eq!(bounce::ggx_albedo::SIZE, SIZE);
    Table {
        values: GGX_ALBEDO.iter().map(|v| v.map(f64::from)).collect(),
        averages: GGX_ALBEDO_AVERAGE
            .iter()
            .map(|v| v.map(f64::from))
            .collect(),
    }
}

/// What the shader's ggx_albedo returns (bilinear in sqrt(mu) and roughness), in f64.
pub fn lookup(table: &Table, mu: f64, roughness: f64) -> [f64; 2] {
    let last = (SIZE - 1) as f64;
    let x = mu.clamp(0.0, 1.0).sqrt() * last;
    let y = roughness.clamp(0.0, 1.0) * last;
    let i = (x as usize).min(SIZE - 2);
    let j = (y as usize).min(SIZE - 2);
    let (fx, fy) = (x - i as f64, y - j as f64);
    let at = |i: usize, j: usize| table.values[j * SIZE + i];
    let mut out = [0.0; 2];
    for (c, o) in out.iter_mut().enumerate() {
        let below = at(i, j)[c] + (at(i + 1, j)[c] - at(i, j)[c]) * fx;
        let above = at(i, j + 1)[c] + (at(i + 1, j + 1)[c] - at(i, j + 1)[c]) * fx;
        *o = below + (above - below) * fy;
    }
    out
}

/// What the shader's ggx_albedo_average returns (linear in roughness), in f64.
pub fn lookup_average(table: &Table, roughness: f64) -> [f64; 3] {
    let y = roughness.clamp(0.0, 1.0) * (SIZE - 1) as f64;
    let j = (y as usize).min(SIZE - 2);
    let f = y - j as f64;
    let (a, b) = (table.averages[j], table.averages[j + 1]);
    [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * f)
}

#[test]
fn committed_albedo_table_is_current() {
    if std::env::var_os(UPDATE_VAR).is_some() {
        // The library holds the table as compiled: check it after the rebuild.
        let text = render(&generate());
        std::fs::write(table_path(), text).expect("write the albedo table");
        println!(
            "wrote {}; rerun without {UPDATE_VAR} to check it",
            table_path().display()
        );
        return;
    }
    let table = committed();
    // Entries spread over the table: corners, grazing and normal incidence, smooth and rough.
    let entries = [
        (0, 0),
        (31, 0),
        (2, 4),
        (3, 5),
        (6, 9),
        (10, 31),
        (17, 13),
        (24, 20),
        (31, 31),
        (0, 31),
        (2, 27),
    ];
    let recomputed: Vec<[f64; 2]> = entries
        .par_iter()
        .map(|&(i, j)| albedo(node_mu(i), alpha(node_roughness(j)), TOLERANCE))
        .collect();
    // Half a unit of the last decimal written, and f32 rounding.
    let rounding = 0.5 * 10f64.powi(-(DECIMALS as i32)) + 2e-7;
    for (&(i, j), fresh) in entries.iter().zip(&recomputed) {
        let stored = table.values[j * SIZE + i];
        for c in 0..2 {
            assert!(
                (stored[c] - fresh[c]).abs() <= rounding,
                "entry (mu {:.4}, roughness {:.4}) component {c}: committed {}, generator {} \
                 (rerun with {UPDATE_VAR}=1)",
                node_mu(i),
                node_roughness(j),
                stored[c],
                fresh[c]
            );
        }
    }
    // Averages follow from the committed entries alone: all of them.
    for (j, row) in table.values.chunks(SIZE).enumerate() {
        let fresh = averages(row);
        for (c, (stored, fresh)) in table.averages[j].iter().zip(fresh).enumerate() {
            assert!(
                (stored - fresh).abs() <= rounding,
                "average {c} of row {j}: committed {stored}, recomputed {fresh}"
            );
        }
    }
}

#[test]
fn the_wgsl_lobe_integrates_to_the_table() {
    use super::quadrature::integrate_hemisphere;
    use super::{material, Case, Kernel, Lobe};
    // The conductor lobe with base colour 1 has F = 1 (E); with base colour 0, F = (1 - wo.h)^5
    // (E_s). Nodes above grazing (the kernel needs cos theta_o > 0).
    // Grazing and smooth at once, f32 cannot resolve the lobe (wo + wi cancels) to the
    // tolerance: such nodes are left to the CPU check.
    let nodes = [
        (3, 9),
        (3, 20),
        (5, 31),
        (8, 4),
        (8, 13),
        (12, 6),
        (16, 2),
        (16, 27),
        (20, 9),
        (24, 17),
        (31, 2),
        (31, 31),
    ];
    let mut cases = Vec::new();
    for &(i, j) in &nodes {
        for base in [1.0, 0.0] {
            let m = material(base, 1.0, node_roughness(j) as f32, 1.5);
            cases.push(Case::new(Lobe::Conductor, m, node_mu(i) as f32));
        }
    }
    let kernel = Kernel::new();
    let integrals = integrate_hemisphere(&kernel, &cases);
    let table = committed();
    let mut worst = 0.0f64;
    for (k, &(i, j)) in nodes.iter().enumerate() {
        let stored = table.values[j * SIZE + i];
        for c in 0..2 {
            let device = integrals[2 * k + c][0];
            let error = (device - stored[c]).abs();
            worst = worst.max(error);
            // The quadrature accepts rectangles at 1e-4 relative; the table is rounded to 1e-6.
            assert!(
                error < 3e-4,
                "mu {:.5} roughness {:.4}: the WGSL lobe integrates to {device:.6}, the table \
                 has {:.6} (component {c})",
                node_mu(i),
                node_roughness(j),
                stored[c]
            );
        }
    }
    println!(
        "WGSL lobe vs table at {} nodes: largest difference {worst:.2e}",
        nodes.len()
    );
}

/// The table is built with the kernel's floor on alpha (kept in f64 here, as the file's
/// header prints it).
#[test]
fn alpha_floor_is_the_kernels() {
    assert_eq!(ALPHA_MIN as f32, bounce::shader_constants::GGX_ALPHA_MIN);
}
