//! Integrals of f |cos| and of the pdf over cells of (cos theta, phi), computed on the device
//! from the WGSL code: adaptive composite Simpson in (sqrt(1 - cos theta), phi), which is
//! smooth at the normal where lobes around it peak. Each rectangle's integral is compared
//! with the sum over its four quadrants; where they agree within the tolerance the quadrants'
//! sum (with the Richardson correction, the error of Simpson's rule falling 16-fold per
//! halving) is kept, elsewhere each quadrant is refined in the next round. One dispatch per
//! round covers every case, so narrow lobes cost a few extra rounds, not a finer grid everywhere.

use super::{Case, Kernel};

/// Simpson intervals per side of each rectangle.
const SIMPSON_N: u32 = 8;
/// Rounds of refinement at most: rectangles 2^-MAX_DEPTH of a cell across.
const MAX_DEPTH: u32 = 16;
/// Acceptance: |quadrants - whole| <= RELATIVE |quadrants| + ABSOLUTE, per component.
const RELATIVE: f64 = 1e-4;
const ABSOLUTE: f64 = 1e-9;

/// Which integrals must meet the tolerance (both are always computed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Converge {
    /// The pdf (for expected sample counts).
    Pdf,
    /// The pdf and f cos (for albedos).
    Both,
}

/// (int f cos rgb, int pdf) of every case over every cell (z0, z1, phi0, phi1). Every case
/// has wo in the xz plane, so an isotropic lobe (or one anisotropic along x or y) is
/// symmetric in phi: a cell below phi = 0 takes the value of its mirror image, which is
/// integrated once. Other anisotropic cases are integrated over every cell.
pub fn integrate_cells(
    kernel: &Kernel,
    cases: &[Case],
    cells: &[[f64; 4]],
    converge: Converge,
) -> Vec<Vec<[f64; 4]>> {
    assert!(cases.iter().all(|c| c.wo[1] == 0.0), "wo off the xz plane");
    let mirrored = |c: &Case| {
        let [x, y, _] = c.material.anisotropy_direction;
        c.material.anisotropy <= 0.0 || x * y == 0.0
    };
    let (symmetric, asymmetric): (Vec<usize>, Vec<usize>) =
        (0..cases.len()).partition(|&k| mirrored(&cases[k]));
    let mut out = vec![Vec::new(); cases.len()];
    for (group, symmetric) in [(symmetric, true), (asymmetric, false)] {
        if group.is_empty() {
            continue;
        }
        let subset: Vec<Case> = group.iter().map(|&k| cases[k]).collect();
        let values = integrate_group(kernel, &subset, cells, converge, symmetric);
        for (k, v) in group.into_iter().zip(values) {
            out[k] = v;
        }
    }
    out
}

fn integrate_group(
    kernel: &Kernel,
    cases: &[Case],
    cells: &[[f64; 4]],
    converge: Converge,
    symmetric: bool,
) -> Vec<Vec<[f64; 4]>> {
    let mut unique: Vec<[f64; 4]> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let of_cell: Vec<usize> = cells
        .iter()
        .map(|&[z0, z1, p0, p1]| {
            let canonical = if symmetric && p1 <= 0.0 {
                [z0, z1, -p1, -p0]
            } else {
                [z0, z1, p0, p1]
            };
            *index.entry(canonical.map(f64::to_bits)).or_insert_with(|| {
                unique.push(canonical);
                unique.len() - 1
            })
        })
        .collect();
    let values = integrate_unique(kernel, cases, &unique, converge);
    values
        .iter()
        .map(|per_cell| of_cell.iter().map(|&k| per_cell[k]).collect())
        .collect()
}

fn integrate_unique(
    kernel: &Kernel,
    cases: &[Case],
    cells: &[[f64; 4]],
    converge: Converge,
) -> Vec<Vec<[f64; 4]>> {
    struct Rect {
        case: usize,
        cell: usize,
        bounds: [f64; 4],
        whole: [f64; 4],
        depth: u32,
    }
    let mut out = vec![vec![[0.0; 4]; cells.len()]; cases.len()];
    // Refinement works in u = sqrt(1 - z), the kernel's coordinate; below the surface in
    // u = -sqrt(1 + z) (negative: the kernel's mark for it), again smooth at the pole.
    let all: Vec<(usize, [f64; 4])> = (0..cases.len())
        .flat_map(|c| {
            cells.iter().map(move |&[z0, z1, p0, p1]| {
                if z1 <= 0.0 {
                    (c, [-(1.0 + z1).sqrt(), -(1.0 + z0).sqrt(), p0, p1])
                } else {
                    (c, [(1.0 - z1).sqrt(), (1.0 - z0).sqrt(), p0, p1])
                }
            })
        })
        .collect();
    let wholes = kernel.integrate(cases, &all, SIMPSON_N);
    let mut pending: Vec<Rect> = all
        .iter()
        .zip(wholes)
        .enumerate()
        .map(|(k, ((case, bounds), whole))| Rect {
            case: *case,
            cell: k % cells.len(),
            bounds: *bounds,
            whole,
            depth: 0,
        })
        .collect();
    let mut unconverged = 0;
    let (mut rounds, mut rectangles) = (0, pending.len());
    while !pending.is_empty() {
        rounds += 1;
        rectangles += 4 * pending.len();
        let quadrants: Vec<(usize, [f64; 4])> = pending
            .iter()
            .flat_map(|r| {
                let [u0, u1, p0, p1] = r.bounds;
                let (um, pm) = (0.5 * (u0 + u1), 0.5 * (p0 + p1));
                [
                    [u0, um, p0, pm],
                    [u0, um, pm, p1],
                    [um, u1, p0, pm],
                    [um, u1, pm, p1],
                ]
                .map(|b| (r.case, b))
            })
            .collect();
        let values = kernel.integrate(cases, &quadrants, SIMPSON_N);
        let mut next = Vec::new();
        for (k, rect) in pending.iter().enumerate() {
            let quads = &values[4 * k..4 * k + 4];
            let mut refined = [0.0; 4];
            for q in quads {
                for c in 0..4 {
                    refined[c] += q[c];
                }
            }
            let first = if converge == Converge::Pdf { 3 } else { 0 };
            let converged = (first..4).all(|c| {
                (refined[c] - rect.whole[c]).abs() <= RELATIVE * refined[c].abs() + ABSOLUTE
            });
            if converged || rect.depth + 1 >= MAX_DEPTH {
                unconverged += usize::from(!converged);
                for c in 0..4 {
                    out[rect.case][rect.cell][c] +=
                        refined[c] + (refined[c] - rect.whole[c]) / 15.0;
                }
            } else {
                for (q, value) in quadrants[4 * k..4 * k + 4].iter().zip(quads) {
                    next.push(Rect {
                        case: rect.case,
                        cell: rect.cell,
                        bounds: q.1,
                        whole: *value,
                        depth: rect.depth + 1,
                    });
                }
            }
        }
        pending = next;
    }
    println!("quadrature: {rectangles} rectangles in {rounds} rounds");
    assert_eq!(
        unconverged, 0,
        "{unconverged} rectangles did not converge in {MAX_DEPTH} rounds"
    );
    out
}

/// Cells of the hemisphere whose cos theta edges are the albedo table's nodes (i / 31)^2, by
/// `phi` in phi: the compensated BSDF interpolates the table linearly in sqrt(cos theta_i), so
/// its derivative jumps there, which Simpson's rule only resolves on a cell edge.
pub fn table_aligned_cells(phi: u32) -> Vec<[f64; 4]> {
    let pi = std::f64::consts::PI;
    let last = (bounce::ggx_albedo::SIZE - 1) as f64;
    let node = |i: usize| (i as f64 / last).powi(2);
    let dphi = 2.0 * pi / f64::from(phi);
    (0..bounce::ggx_albedo::SIZE - 1)
        .flat_map(|i| {
            (0..phi).map(move |k| {
                let p0 = f64::from(k) * dphi - pi;
                [node(i), node(i + 1), p0, p0 + dphi]
            })
        })
        .collect()
}

/// (int f cos rgb, int pdf) of every case over the whole hemisphere, both converged.
pub fn integrate_hemisphere(kernel: &Kernel, cases: &[Case]) -> Vec<[f64; 4]> {
    integrate_cells(kernel, cases, &table_aligned_cells(8), Converge::Both)
        .iter()
        .map(|cells| {
            cells.iter().fold([0.0; 4], |mut sum, v| {
                for c in 0..4 {
                    sum[c] += v[c];
                }
                sum
            })
        })
        .collect()
}
