//! The exact SAH split of a small node: every split between neighbours in centroid order on
//! every axis, instead of bins.
//!
//! Most nodes of a tree are small (a node has two children, so half the nodes are parents of
//! leaves), and for a few primitives binning costs more than the answer: writing a set of
//! empty bins alone outweighs sorting eight centroids. The exact sweep also finds splits that
//! bins cannot, such as between centroids that share a bin. Costs are those of the binned
//! sweep (`bins.rs`), in the same unit, so the two compare, and the leaf test is the same.

use super::bins::{area_scale, half_area, BoxA, TRAVERSAL_COST};

/// Nodes of at most this many primitives are split exactly.
pub(super) const EXACT_MAX: usize = 8;

/// The cheapest split of a small node: the first `mid` primitives of `order` go left.
#[derive(Clone, Copy, Debug)]
pub(super) struct ExactSplit {
    pub axis: usize,
    pub mid: usize,
    /// The SAH cost, `C_trav A + A_L N_L + A_R N_R`, in the unit of [`area_scale`].
    pub cost: f32,
    /// What making the node a leaf would cost instead, `A N`, in the same unit.
    pub leaf_cost: f32,
    /// The primitives' positions in the node, sorted along `axis`.
    order: [u8; EXACT_MAX],
}

/// The positions `0..keys.len()` sorted by key, ties by id, so the order is unique.
fn sorted(keys: &[f32], ids: &[u32]) -> [u8; EXACT_MAX] {
    let before = |a: usize, b: usize| keys[a] < keys[b] || keys[a] == keys[b] && ids[a] < ids[b];
    let mut order = [0u8; EXACT_MAX];
    for i in 0..keys.len() {
        // Insertion sort: at most eight elements.
        let mut j = i;
        while j > 0 && before(i, order[j - 1] as usize) {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = i as u8;
    }
    order
}

/// The cheapest split of `boxes` (2 to [`EXACT_MAX`] of them, with `ids` and union `bounds`)
/// into two non-empty runs of centroid order on one axis. Ties keep the first axis and split,
/// so the choice is deterministic.
pub(super) fn best_exact_split(boxes: &[BoxA], ids: &[u32], bounds: &BoxA) -> ExactSplit {
    let n = boxes.len();
    assert!((2..=EXACT_MAX).contains(&n) && ids.len() == n);
    let scale = area_scale(bounds);
    let node_area = half_area(bounds, scale);
    let node_term = TRAVERSAL_COST * node_area;
    let mut centroids = [[0.0f32; EXACT_MAX]; 3];
    for (i, b) in boxes.iter().enumerate() {
        let c = b.doubled_centroid();
        for axis in 0..3 {
            centroids[axis][i] = c[axis];
        }
    }
    let mut best = (f32::INFINITY, 0, 0, [0u8; EXACT_MAX]);
    for (axis, keys) in centroids.iter().enumerate() {
        let order = sorted(&keys[..n], ids);
        // right_cost[k]: the cost of the primitives from the k-th in order on.
        let mut right_cost = [0.0f32; EXACT_MAX];
        let mut acc = BoxA::EMPTY;
        for k in (1..n).rev() {
            acc = acc.union(boxes[order[k] as usize]);
            right_cost[k] = half_area(&acc, scale) * (n - k) as f32;
        }
        let mut acc = BoxA::EMPTY;
        for mid in 1..n {
            acc = acc.union(boxes[order[mid - 1] as usize]);
            let cost = node_term + half_area(&acc, scale) * mid as f32 + right_cost[mid];
            // The first split is taken even at an infinite cost: there always is one.
            if cost < best.0 || mid == 1 && axis == 0 {
                best = (cost, axis, mid, order);
            }
        }
    }
    let (cost, axis, mid, order) = best;
    ExactSplit {
        axis,
        mid,
        cost,
        leaf_cost: node_area * n as f32,
        order,
    }
}

/// Puts `boxes` and `ids` in the order of `split`, so that its left side is the first
/// `split.mid`.
pub(super) fn apply(boxes: &mut [BoxA], ids: &mut [u32], split: &ExactSplit) {
    let n = boxes.len();
    let mut old_boxes = [BoxA::EMPTY; EXACT_MAX];
    let mut old_ids = [0u32; EXACT_MAX];
    old_boxes[..n].copy_from_slice(boxes);
    old_ids[..n].copy_from_slice(ids);
    for (k, &i) in split.order[..n].iter().enumerate() {
        boxes[k] = old_boxes[i as usize];
        ids[k] = old_ids[i as usize];
    }
    debug_assert!(boxes
        .windows(2)
        .all(|w| { w[0].doubled_centroid()[split.axis] <= w[1].doubled_centroid()[split.axis] }));
}

#[cfg(test)]
mod tests {
    use super::super::bins::{best_split, Binning, Extent};
    use super::*;
    use crate::harness::Rng;
    use glam::Vec3A;

    fn random_boxes(rng: &mut Rng, n: usize) -> Vec<BoxA> {
        (0..n)
            .map(|_| {
                let c = Vec3A::from(rng.vec3(-1.0, 1.0));
                // Some centroids shared, as in meshes with repeated geometry.
                let c = if rng.f32() < 0.2 { c.round() } else { c };
                let h = Vec3A::from(rng.vec3(0.0, 0.3));
                BoxA {
                    min: c - h,
                    max: c + h,
                }
            })
            .collect()
    }

    #[test]
    fn the_exact_split_is_the_best_run_of_every_sorted_order() {
        let mut rng = Rng::new(21);
        for case in 0..2000 {
            let n = 2 + case % (EXACT_MAX - 1);
            let boxes = random_boxes(&mut rng, n);
            let ids: Vec<u32> = (0..n as u32).rev().collect();
            let extent = Extent::of(&boxes);
            let split = best_exact_split(&boxes, &ids, &extent.bounds);
            // A plain search: sort with the library, try every run, in f64 from scratch.
            let scale = f64::from(area_scale(&extent.bounds));
            let area = |set: &[BoxA]| {
                let b = set.iter().fold(BoxA::EMPTY, |a, b| a.union(*b));
                let e = (b.max - b.min).as_dvec3() * scale;
                e.x * e.y + e.y * e.z + e.z * e.x
            };
            let mut best = f64::INFINITY;
            for axis in 0..3 {
                let mut sorted: Vec<(BoxA, u32)> = boxes.iter().copied().zip(ids.clone()).collect();
                sorted.sort_by(|a, b| {
                    let (ca, cb) = (a.0.doubled_centroid()[axis], b.0.doubled_centroid()[axis]);
                    ca.total_cmp(&cb).then(a.1.cmp(&b.1))
                });
                let sorted: Vec<BoxA> = sorted.into_iter().map(|s| s.0).collect();
                for mid in 1..n {
                    let cost = area(&boxes)
                        + area(&sorted[..mid]) * mid as f64
                        + area(&sorted[mid..]) * (n - mid) as f64;
                    best = best.min(cost);
                }
            }
            let tolerance = 1e-5 * best.max(1e-30);
            assert!(
                (f64::from(split.cost) - best).abs() <= tolerance,
                "{} {best}",
                split.cost
            );
            // Bins can only find some of these splits, never a cheaper one.
            let binning = Binning::new(&extent.centroids, n);
            if let Some(binned) = best_split(&boxes, &extent.bounds, &binning) {
                assert!(
                    split.cost <= binned.cost,
                    "{} > {}",
                    split.cost,
                    binned.cost
                );
            }
            // Applying the split puts the left side first, each box with its id.
            let (mut applied, mut applied_ids) = (boxes.clone(), ids.clone());
            apply(&mut applied, &mut applied_ids, &split);
            for (b, &id) in applied.iter().zip(&applied_ids) {
                assert_eq!(*b, boxes[(n - 1) - id as usize]);
            }
            let key = |b: &BoxA| b.doubled_centroid()[split.axis];
            let left_max = applied[..split.mid]
                .iter()
                .map(key)
                .fold(f32::MIN, f32::max);
            let right_min = applied[split.mid..]
                .iter()
                .map(key)
                .fold(f32::MAX, f32::min);
            assert!(left_max <= right_min);
        }
    }

    #[test]
    fn ties_in_centroid_are_ordered_by_id() {
        let b = BoxA {
            min: Vec3A::ZERO,
            max: Vec3A::ONE,
        };
        let keys = [b, b, b].map(|b| b.doubled_centroid().x);
        let order = sorted(&keys, &[7, 3, 5]);
        assert_eq!(&order[..3], &[1, 2, 0]);
    }
}
