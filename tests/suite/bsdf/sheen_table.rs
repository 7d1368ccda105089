//! The sheen albedo table of src/sheen_albedo/table.rs: its generator (double precision, on
//! the CPU, independent of the WGSL code), the check that the committed file is what it
//! generates, and the check that the WGSL sheen lobe integrates (on the device) to it. Run
//! with `BOUNCE_UPDATE_SHEEN_TABLE=1` to rewrite the file.
//!
//! E(mu, r) is the directional albedo of the Charlie sheen lobe D V (sheen.wgsl: the
//! extension's distribution and Charlie visibility, alpha = max(r^2, 1e-3)) at cos theta_o
//! = mu: the integral of f cos over the hemisphere by adaptive Simpson.

use std::fmt::Write as _;
use std::path::PathBuf;

use rayon::prelude::*;

/// Nodes per axis: x = sqrt(mu) and r, each uniform over [0, 1].
pub const SIZE: usize = 32;
/// SHEEN_ALPHA_MIN of shaders/lib/sheen.wgsl.
const ALPHA_MIN: f64 = 1e-3;
/// The lobe is singular at exactly grazing wo (Lambda's fit stays finite there, so V = 1 /
/// (4 n.o ...) diverges): the first node stands for this cosine.
pub const MU_MIN: f64 = 1e-4;
const DECIMALS: usize = 6;
const TOLERANCE: f64 = 1e-7;
const UPDATE_VAR: &str = "BOUNCE_UPDATE_SHEEN_TABLE";

fn table_path() -> PathBuf {
    crate::common::repo().join("src/sheen_albedo/table.rs")
}

pub fn node_mu(i: usize) -> f64 {
    let x = i as f64 / (SIZE - 1) as f64;
    (x * x).max(MU_MIN)
}

pub fn node_roughness(j: usize) -> f64 {
    j as f64 / (SIZE - 1) as f64
}

pub fn alpha(roughness: f64) -> f64 {
    (roughness * roughness).max(ALPHA_MIN)
}

type V3 = [f64; 3];

/// ln Lambda's fit over cos theta in [0, 0.5] (Estevez & Kulla 2017), its coefficients
/// interpolated by (1 - alpha)^2.
fn fit(x: f64, alpha: f64) -> f64 {
    let t = (1.0 - alpha) * (1.0 - alpha);
    let mix = |a: f64, b: f64| a + (b - a) * t;
    let (a, b, c) = (
        mix(21.5473, 25.3245),
        mix(3.82987, 3.32435),
        mix(0.19823, 0.16801),
    );
    let (d, e) = (mix(-1.97760, -1.27393), mix(-4.32054, -4.85967));
    a / (1.0 + b * x.powf(c)) + d * x + e
}

fn lambda(cos: f64, alpha: f64) -> f64 {
    if cos < 0.5 {
        fit(cos, alpha).exp()
    } else {
        (2.0 * fit(0.5, alpha) - fit(1.0 - cos, alpha)).exp()
    }
}

/// f cos of the sheen lobe, with sin^2 theta_h from the unnormalised h = wo + wi.
pub fn integrand(alpha: f64, wo: V3, wi: V3) -> f64 {
    let h = [wo[0] + wi[0], wo[1] + wi[1], wo[2] + wi[2]];
    let length2 = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
    let sin2 = ((h[0] * h[0] + h[1] * h[1]) / length2).min(1.0);
    let d = (2.0 + 1.0 / alpha) * sin2.powf(0.5 / alpha) / (2.0 * std::f64::consts::PI);
    let masking = 1.0 + lambda(wo[2], alpha) + lambda(wi[2], alpha);
    d / (masking * 4.0 * wo[2])
}

/// The direction at (u, phi), u = sqrt(1 - cos theta).
fn direction(u: f64, phi: f64) -> V3 {
    let z = (1.0 - u * u).max(1e-12);
    let r = u * (2.0 - u * u).max(0.0).sqrt();
    [r * phi.cos(), r * phi.sin(), z]
}

/// Composite Simpson, 4 x 4 intervals over (u0, u1) x (p0, p1) (dz = 2 u du).
fn simpson(alpha: f64, wo: V3, [u0, u1, p0, p1]: [f64; 4]) -> f64 {
    const N: usize = 4;
    let weight = |i: usize| match i {
        0 | N => 1.0,
        i if i % 2 == 1 => 4.0,
        _ => 2.0,
    };
    let (du, dp) = ((u1 - u0) / N as f64, (p1 - p0) / N as f64);
    let mut sum = 0.0;
    for i in 0..=N {
        let u = u0 + i as f64 * du;
        for j in 0..=N {
            let v = integrand(alpha, wo, direction(u, p0 + j as f64 * dp));
            sum += weight(i) * weight(j) * 2.0 * u * v;
        }
    }
    sum * du * dp / 9.0
}

/// E at cos theta_o = mu: adaptive Simpson over half the hemisphere (the lobe is symmetric
/// about the plane of wo), rectangles split into quadrants until the quadrants' sum agrees
/// with the whole to `tolerance` relative (1e-6 of it absolute), with the Richardson term.
pub fn albedo(mu: f64, alpha: f64, tolerance: f64) -> f64 {
    let wo = [(1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu];
    let pi = std::f64::consts::PI;
    let mut stack = Vec::new();
    for i in 0..8 {
        for k in 0..8 {
            let b = [
                i as f64 / 8.0,
                (i + 1) as f64 / 8.0,
                k as f64 * pi / 8.0,
                (k + 1) as f64 * pi / 8.0,
            ];
            stack.push((b, simpson(alpha, wo, b), 0u32));
        }
    }
    let (mut total, mut unresolved) = (0.0, 0);
    while let Some(([u0, u1, p0, p1], whole, depth)) = stack.pop() {
        let (um, pm) = (0.5 * (u0 + u1), 0.5 * (p0 + p1));
        let quads = [
            [u0, um, p0, pm],
            [u0, um, pm, p1],
            [um, u1, p0, pm],
            [um, u1, pm, p1],
        ];
        let values = quads.map(|q| simpson(alpha, wo, q));
        let refined: f64 = values.iter().sum();
        let converged = (refined - whole).abs() <= tolerance * (refined.abs() + 1e-6);
        if converged || depth >= 24 {
            unresolved += usize::from(!converged);
            total += refined + (refined - whole) / 15.0;
        } else {
            stack.extend(
                quads
                    .into_iter()
                    .zip(values)
                    .map(|(q, v)| (q, v, depth + 1)),
            );
        }
    }
    assert!(
        unresolved <= 64,
        "sheen albedo({mu}, {alpha}): {unresolved} rectangles unresolved"
    );
    2.0 * total
}

fn round(v: f64) -> f64 {
    let scale = 10f64.powi(DECIMALS as i32);
    (v * scale).round() / scale
}

fn generate() -> Vec<f64> {
    (0..SIZE * SIZE)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % SIZE, k / SIZE);
            round(albedo(node_mu(i), alpha(node_roughness(j)), TOLERANCE))
        })
        .collect()
}

fn render(values: &[f64]) -> String {
    let (d, last) = (DECIMALS, SIZE - 1);
    let mut out = format!(
        "//! Generated by tests/suite/bsdf/sheen_table.rs: do not edit; regenerate with\n\
         //! `{UPDATE_VAR}=1 cargo test --test suite sheen_table`.\n\
         //!\n\
         //! Directional albedo E of the Charlie sheen lobe of shaders/lib/sheen.wgsl at\n\
         //! cos theta_o = max((i / {last})^2, {MU_MIN:e}) and sheen roughness j / {last}\n\
         //! (alpha = max(roughness^2, {ALPHA_MIN:e})).\n\
         \n\
         #![allow(clippy::approx_constant, clippy::excessive_precision)]\n\
         \n\
         /// Nodes per axis.\n\
         pub const SIZE: usize = {SIZE};\n\
         \n\
         /// Entry j * SIZE + i: E at node i of cos theta_o and j of roughness.\n\
         #[rustfmt::skip]\n\
         pub const SHEEN_ALBEDO: [f32; SIZE * SIZE] = [\n"
    );
    for line in values.chunks(8) {
        let cells: Vec<String> = line.iter().map(|e| format!("{e:.d$}")).collect();
        let _ = writeln!(out, "    {},", cells.join(", "));
    }
    out.push_str("];\n");
    out
}

/// The committed table, as the library compiled it: entry j * SIZE + i.
pub fn committed() -> Vec<f64> {
    assert_eq!(bounce::sheen_albedo::SIZE, SIZE);
    bounce::sheen_albedo::SHEEN_ALBEDO
        .iter()
        .map(|v| f64::from(*v))
        .collect()
}

/// What the shader's sheen_albedo returns (bilinear in sqrt(mu) and roughness), in f64.
pub fn lookup(table: &[f64], mu: f64, roughness: f64) -> f64 {
    let last = (SIZE - 1) as f64;
    let x = mu.clamp(0.0, 1.0).sqrt() * last;
    let y = roughness.clamp(0.0, 1.0) * last;
    let (i, j) = ((x as usize).min(SIZE - 2), (y as usize).min(SIZE - 2));
    let (fx, fy) = (x - i as f64, y - j as f64);
    let at = |i: usize, j: usize| table[j * SIZE + i];
    let below = at(i, j) + (at(i + 1, j) - at(i, j)) * fx;
    let above = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fx;
    below + (above - below) * fy
}

#[test]
fn committed_sheen_table_is_current() {
    if std::env::var_os(UPDATE_VAR).is_some() {
        std::fs::write(table_path(), render(&generate())).expect("write the sheen table");
        println!(
            "wrote {}; rerun without {UPDATE_VAR} to check it",
            table_path().display()
        );
        return;
    }
    let table = committed();
    let entries = [
        (0, 0),
        (31, 0),
        (0, 31),
        (31, 31),
        (2, 5),
        (5, 20),
        (12, 9),
        (20, 26),
        (27, 14),
    ];
    let fresh: Vec<f64> = entries
        .par_iter()
        .map(|&(i, j)| albedo(node_mu(i), alpha(node_roughness(j)), TOLERANCE))
        .collect();
    // Half a unit of the last decimal, and f32 rounding.
    let rounding = 0.5 * 10f64.powi(-(DECIMALS as i32)) + 2e-7;
    for (&(i, j), fresh) in entries.iter().zip(&fresh) {
        let stored = table[j * SIZE + i];
        assert!(
            (stored - fresh).abs() <= rounding,
            "sheen entry (mu {:.5}, roughness {:.4}): committed {stored}, generator {fresh} \
             (rerun with {UPDATE_VAR}=1)",
            node_mu(i),
            node_roughness(j)
        );
    }
    // The fitted Lambda lets the lobe reflect more than it receives only at grazing views of
    // smooth sheens, as gltf_layers.wgsl documents (and normalises away); from roughness 0.3
    // on, the extension's lobe keeps the albedo scaling's bound by itself.
    let largest = |rows: std::ops::Range<usize>| {
        rows.flat_map(|j| (0..SIZE).map(move |i| (i, j)))
            .map(|(i, j)| table[j * SIZE + i])
            .fold(0.0f64, f64::max)
    };
    let (smooth, rough) = (largest(0..10), largest(10..SIZE));
    println!("sheen table: largest albedo {smooth:.4} below roughness 0.3, {rough:.4} above");
    assert!(
        rough < 1.0,
        "sheen albedo reaches {rough} at roughness >= 0.3"
    );
}

#[test]
fn the_wgsl_sheen_lobe_integrates_to_the_table() {
    use super::quadrature::integrate_hemisphere;
    use super::{material, Case, Kernel, Lobe};
    // Rows that stay below 1, where the material's lobe is the extension's unnormalised one.
    let nodes = [
        (3, 10),
        (6, 25),
        (9, 31),
        (14, 12),
        (19, 17),
        (25, 11),
        (31, 20),
    ];
    let cases: Vec<Case> = nodes
        .iter()
        .map(|&(i, j)| {
            let mut m = material(0.5, 0.0, 0.5, 1.5);
            m.sheen_color = [1.0; 3];
            m.sheen_roughness = node_roughness(j) as f32;
            Case::new(Lobe::Sheen, m, node_mu(i) as f32)
        })
        .collect();
    let integrals = integrate_hemisphere(&Kernel::new(), &cases);
    let table = committed();
    let mut worst = 0.0f64;
    for (&(i, j), integral) in nodes.iter().zip(&integrals) {
        let (device, stored) = (integral[0], table[j * SIZE + i]);
        worst = worst.max((device - stored).abs());
        // The device quadrature accepts rectangles at 1e-4 relative; the table has 6 decimals.
        assert!(
            (device - stored).abs() < 3e-4,
            "mu {:.4} roughness {:.4}: the WGSL sheen lobe integrates to {device:.6}, the \
             table has {stored:.6}",
            node_mu(i),
            node_roughness(j)
        );
    }
    println!(
        "WGSL sheen lobe vs table at {} nodes: largest difference {worst:.2e}",
        nodes.len()
    );
}

/// The table is built with the kernel's floor on alpha (kept in f64 here, as the file's
/// header prints it).
#[test]
fn alpha_floor_is_the_kernels() {
    assert_eq!(ALPHA_MIN as f32, bounce::shader_constants::SHEEN_ALPHA_MIN);
}
