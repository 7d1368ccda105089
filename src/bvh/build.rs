//! The binned SAH builder: splits triangles top down, in parallel below the top levels, into a
//! tree whose shape does not depend on thread count or scheduling.
//!
//! Binning follows Wald 2007, "On fast Construction of SAH-based Bounding Volume Hierarchies"
//! (IEEE RT'07): centroids are binned into 16 equal intervals per axis and the SAH is evaluated
//! at the 15 bin boundaries. Depth is bounded by switching to median splits when the remaining
//! depth budget would not survive a run of lopsided SAH splits.

use glam::Vec3;
use rayon::prelude::*;

use super::flatten::{flatten, BuildNode};
use super::{Aabb, Bvh, Node, PackedNode, MAX_DEPTH, MAX_LEAF_SIZE};

/// Bins per axis.
const BINS: usize = 16;

/// Subtrees with at least this many triangles build their two halves with `rayon::join`, at
/// every level, not only at the root: a root split often peels off a small part, leaving one
/// big half that must itself be split in parallel.
const PARALLEL_MIN: usize = 4096;

/// Nodes with at least this many triangles also scan their bounds in parallel. Box unions are
/// exact, so the result does not depend on how rayon groups the scan.
const PARALLEL_SCAN_MIN: usize = 1 << 16;

/// The SAH cost of visiting a node, relative to intersecting one triangle.
const TRAVERSAL_COST: f64 = 1.0;

/// Per-primitive bounds and bounds centroids, indexed by original primitive index.
struct Prims {
    bounds: Vec<Aabb>,
    centroids: Vec<Vec3>,
    /// The most nodes allowed on a path ([`MAX_DEPTH`] outside tests).
    max_depth: usize,
    /// The most primitives in one leaf.
    max_leaf: usize,
}

/// Builds the BVH over `triangles` (original order). An empty input gives a root with two empty
/// slots, which every ray misses.
pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
    build_bounded(triangles, MAX_DEPTH)
}

/// [`build`] with paths of at most `max_depth` nodes, given
/// `max_depth >= median_levels(triangles.len())` (60 is enough for 8 * 2^60 triangles). Tests
/// use small bounds to exercise the depth fallback.
pub(super) fn build_bounded(triangles: &[[Vec3; 3]], max_depth: usize) -> Bvh {
    let (nodes, order) = build_tree(triangle_bounds(triangles), MAX_LEAF_SIZE, max_depth);
    Bvh {
        nodes: pack_all(&nodes, 0),
        order,
        instances: Vec::new(),
    }
}

/// The bounds of each triangle.
pub(super) fn triangle_bounds(triangles: &[[Vec3; 3]]) -> Vec<Aabb> {
    triangles.par_iter().map(Aabb::from_triangle).collect()
}

/// The flattened tree over primitives with these `bounds`, in full precision, and the leaf
/// order: leaves of at most `max_leaf` primitives, paths of at most `max_depth` nodes.
pub(super) fn build_tree(
    bounds: Vec<Aabb>,
    max_leaf: usize,
    max_depth: usize,
) -> (Vec<Node>, Vec<u32>) {
    let centroids = bounds.par_iter().map(Aabb::centroid).collect();
    let prims = Prims {
        bounds,
        centroids,
        max_depth,
        max_leaf,
    };
    let mut order: Vec<u32> = (0..prims.bounds.len() as u32).collect();
    let root = if order.is_empty() {
        None
    } else {
        Some(build_node(&prims, &mut order, 0, 0))
    };
    (flatten(root.as_ref()), order)
}

/// Packs flattened nodes that will sit at `first_position` onward in the node array.
pub(super) fn pack_all(nodes: &[Node], first_position: u32) -> Vec<PackedNode> {
    nodes
        .par_iter()
        .enumerate()
        .map(|(i, node)| PackedNode::pack(node, first_position + i as u32))
        .collect()
}

/// Builds the subtree over `idx`, which starts at `start` in the final leaf order. `depth` is the
/// number of interior nodes above this one.
fn build_node(prims: &Prims, idx: &mut [u32], start: u32, depth: usize) -> BuildNode {
    let (bounds, centroid_bounds) = scan(prims, idx);
    let n = idx.len();
    let Some(mid) = split(prims, idx, &bounds, &centroid_bounds, depth) else {
        return BuildNode::Leaf {
            bounds,
            start,
            count: n as u32,
        };
    };
    let (left_idx, right_idx) = idx.split_at_mut(mid);
    let right_start = start + mid as u32;
    let (left, right) = if n >= PARALLEL_MIN {
        rayon::join(
            || build_node(prims, left_idx, start, depth + 1),
            || build_node(prims, right_idx, right_start, depth + 1),
        )
    } else {
        (
            build_node(prims, left_idx, start, depth + 1),
            build_node(prims, right_idx, right_start, depth + 1),
        )
    };
    BuildNode::Interior {
        bounds,
        children: Box::new([left, right]),
    }
}

/// The union of the triangles' bounds and the bounds of their centroids.
fn scan(prims: &Prims, idx: &[u32]) -> (Aabb, Aabb) {
    let fold = |(b, c): (Aabb, Aabb), &i: &u32| {
        let i = i as usize;
        let mut c = c;
        c.grow(prims.centroids[i]);
        (b.union(&prims.bounds[i]), c)
    };
    let empty = (Aabb::empty(), Aabb::empty());
    if idx.len() >= PARALLEL_SCAN_MIN {
        idx.par_iter()
            .fold(|| empty, fold)
            .reduce(|| empty, |x, y| (x.0.union(&y.0), x.1.union(&y.1)))
    } else {
        idx.iter().fold(empty, fold)
    }
}

/// Levels of halving it takes to bring `n` triangles down to leaves: the depth a subtree needs
/// when split at medians.
fn median_levels(n: usize, max_leaf: usize) -> usize {
    let mut levels = 0;
    let mut m = n;
    while m > max_leaf {
        m = m.div_ceil(2);
        levels += 1;
    }
    levels
}

/// Decides how to split the node over `idx` and partitions `idx` accordingly: `Some(mid)` puts
/// `idx[..mid]` left and `idx[mid..]` right (both non-empty); `None` makes a leaf (only when
/// `idx.len() <= prims.max_leaf`).
///
/// Depth bound: every node keeps `depth + median_levels(n) <= max_depth`. The SAH may peel off
/// a single triangle, so it is used only while one more level still leaves that budget; below
/// that, median splits halve the count and spend exactly one level each.
fn split(
    prims: &Prims,
    idx: &mut [u32],
    bounds: &Aabb,
    centroid_bounds: &Aabb,
    depth: usize,
) -> Option<usize> {
    let n = idx.len();
    let can_leaf = n <= prims.max_leaf;
    let extent =
        |axis: usize| f64::from(centroid_bounds.max[axis]) - f64::from(centroid_bounds.min[axis]);
    if (0..3).all(|axis| extent(axis) <= 0.0) {
        // Coincident centroids: no plane separates them, so split the index range in the middle.
        return (!can_leaf).then_some(n / 2);
    }
    if depth + 1 + median_levels(n, prims.max_leaf) <= prims.max_depth {
        if let Some(best) = best_binned_split(prims, idx, bounds, centroid_bounds) {
            let leaf_cost = n as f64 * bounds.surface_area_f64();
            if can_leaf && leaf_cost <= best.cost {
                return None;
            }
            let (lo, scale) = (best.lo, best.scale);
            let mid = partition(idx, |i| {
                bin_index(prims.centroids[i as usize][best.axis], lo, scale) <= best.bin
            });
            if mid > 0 && mid < n {
                return Some(mid);
            }
        }
    }
    if can_leaf {
        return None;
    }
    Some(median_split(prims, idx, centroid_bounds))
}

/// A candidate split plane: after bin `bin` on `axis`, whose bins start at `lo` and have
/// `scale` bins per unit length.
struct BinSplit {
    axis: usize,
    bin: usize,
    lo: f64,
    scale: f64,
    /// The SAH cost times the node's area: `C_trav A + A_L N_L + A_R N_R`.
    cost: f64,
}

/// The bin a centroid coordinate falls in. f64 keeps `c - lo` and the scale finite for any f32
/// coordinates; the same function bins and partitions, so the two always agree.
fn bin_index(c: f32, lo: f64, scale: f64) -> usize {
    // `as` saturates, and a coordinate on the upper bound lands in the last bin.
    (((f64::from(c) - lo) * scale) as usize).min(BINS - 1)
}

/// The cheapest split at a bin boundary on any axis with extent, or `None` when every boundary
/// leaves one side empty. Ties keep the first axis and plane, so the choice is deterministic.
fn best_binned_split(
    prims: &Prims,
    idx: &[u32],
    bounds: &Aabb,
    centroid_bounds: &Aabb,
) -> Option<BinSplit> {
    let mut lo = [0.0f64; 3];
    let mut scale = [0.0f64; 3];
    let mut active = [false; 3];
    for axis in 0..3 {
        lo[axis] = f64::from(centroid_bounds.min[axis]);
        let extent = f64::from(centroid_bounds.max[axis]) - lo[axis];
        active[axis] = extent > 0.0;
        if active[axis] {
            scale[axis] = BINS as f64 / extent;
        }
    }

    let mut counts = [[0usize; BINS]; 3];
    let mut boxes = [[Aabb::empty(); BINS]; 3];
    for &i in idx {
        let c = prims.centroids[i as usize];
        let b = &prims.bounds[i as usize];
        for axis in 0..3 {
            if active[axis] {
                let bin = bin_index(c[axis], lo[axis], scale[axis]);
                counts[axis][bin] += 1;
                boxes[axis][bin] = boxes[axis][bin].union(b);
            }
        }
    }

    let node_term = TRAVERSAL_COST * bounds.surface_area_f64();
    let mut best: Option<BinSplit> = None;
    for axis in (0..3).filter(|&a| active[a]) {
        // Right side of each plane, swept from the top bin down.
        let mut right_area = [0.0f64; BINS - 1];
        let mut right_count = [0usize; BINS - 1];
        let mut acc = Aabb::empty();
        let mut count = 0;
        for plane in (0..BINS - 1).rev() {
            acc = acc.union(&boxes[axis][plane + 1]);
            count += counts[axis][plane + 1];
            right_area[plane] = acc.surface_area_f64();
            right_count[plane] = count;
        }
        let mut acc = Aabb::empty();
        let mut count = 0;
        for plane in 0..BINS - 1 {
            acc = acc.union(&boxes[axis][plane]);
            count += counts[axis][plane];
            if count == 0 || right_count[plane] == 0 {
                continue;
            }
            let cost = node_term
                + acc.surface_area_f64() * count as f64
                + right_area[plane] * right_count[plane] as f64;
            let better = match &best {
                Some(b) => cost < b.cost,
                None => true,
            };
            if better {
                best = Some(BinSplit {
                    axis,
                    bin: plane,
                    lo: lo[axis],
                    scale: scale[axis],
                    cost,
                });
            }
        }
    }
    best
}

/// Moves the entries for which `left` holds to the front and returns how many there are. The
/// result depends only on the input slice, which is what keeps parallel builds deterministic.
fn partition(idx: &mut [u32], mut left: impl FnMut(u32) -> bool) -> usize {
    let mut i = 0;
    let mut j = idx.len();
    while i < j {
        if left(idx[i]) {
            i += 1;
        } else {
            j -= 1;
            idx.swap(i, j);
        }
    }
    i
}

/// Splits at the median centroid along the axis of largest centroid extent, ordering ties by
/// triangle index so that the split is unique. Returns `n / 2`.
fn median_split(prims: &Prims, idx: &mut [u32], centroid_bounds: &Aabb) -> usize {
    let e = centroid_bounds.max.as_dvec3() - centroid_bounds.min.as_dvec3();
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = idx.len() / 2;
    idx.select_nth_unstable_by(mid, |&a, &b| {
        let ca = prims.centroids[a as usize][axis];
        let cb = prims.centroids[b as usize][axis];
        ca.total_cmp(&cb).then(a.cmp(&b))
    });
    mid
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_levels_halve_to_leaf_size() {
        assert_eq!(median_levels(1, 8), 0);
        assert_eq!(median_levels(8, 8), 0);
        assert_eq!(median_levels(9, 8), 1);
        assert_eq!(median_levels(16, 8), 1);
        assert_eq!(median_levels(17, 8), 2);
        assert_eq!(median_levels(1 << 20, 8), 17);
        assert_eq!(median_levels(2, 1), 1);
        assert_eq!(median_levels(1 << 20, 1), 20);
    }

    #[test]
    fn bins_cover_the_range() {
        let (lo, scale) = (-1.0, BINS as f64 / 2.0);
        assert_eq!(bin_index(-1.0, lo, scale), 0);
        assert_eq!(bin_index(1.0, lo, scale), BINS - 1);
        assert_eq!(bin_index(0.0, lo, scale), BINS / 2);
        // Extreme coordinates still bin within range.
        let (lo, scale) = (
            -f64::from(f32::MAX),
            BINS as f64 / (2.0 * f64::from(f32::MAX)),
        );
        assert_eq!(bin_index(f32::MAX, lo, scale), BINS - 1);
        assert_eq!(bin_index(-f32::MAX, lo, scale), 0);
    }

    #[test]
    fn partition_is_stable_for_equal_input() {
        let mut a: Vec<u32> = (0..100).collect();
        let mut b = a.clone();
        let ma = partition(&mut a, |i| i % 3 == 0);
        let mb = partition(&mut b, |i| i % 3 == 0);
        assert_eq!((ma, &a), (mb, &b));
        assert_eq!(ma, 34);
        assert!(a[..ma].iter().all(|i| i % 3 == 0));
        assert!(a[ma..].iter().all(|i| i % 3 != 0));
    }

    #[test]
    fn two_separated_clusters_split_between_them() {
        // SAH must put the plane in the gap: each child box holds one cluster only.
        let tri = |x: f32| {
            [
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 0.1, 0.0, 0.0),
                Vec3::new(x, 0.1, 0.0),
            ]
        };
        let tris: Vec<_> = (0..20)
            .map(|i| tri(if i % 2 == 0 { 0.0 } else { 100.0 } + i as f32 * 0.01))
            .collect();
        let bvh = build(&tris);
        let root = bvh.node(0).unwrap();
        let (a, b) = (root.children[0].bounds(), root.children[1].bounds());
        assert!(
            a.max.x < 1.0 && b.min.x > 99.0 || b.max.x < 1.0 && a.min.x > 99.0,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn small_clustered_input_becomes_one_leaf() {
        // Four overlapping triangles: splitting cannot save work, the SAH keeps one leaf.
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris: Vec<_> = (0..4)
            .map(|i| t.map(|p| p + Vec3::splat(i as f32 * 1e-3)))
            .collect();
        let bvh = build(&tris);
        assert_eq!(bvh.nodes.len(), 1);
        let root = bvh.node(0).unwrap();
        assert_eq!(root.children[0].count, 4);
        assert_eq!(root.children[1], super::super::Child::NONE);
    }

    mod structure {
        use super::super::super::test_meshes::{
            coincident, grid_plane, icosphere, nested_growing, soup, validate, Rng,
        };
        use super::*;

        #[test]
        fn meshes_build_valid_trees() {
            let mut rng = Rng::new(11);
            for tris in [
                soup(20_000, &mut rng),
                icosphere(5, Vec3::ZERO).triangles(),
                grid_plane(100).triangles(),
                soup(1, &mut rng),
                soup(9, &mut rng),
            ] {
                let bvh = build(&tris);
                validate(&bvh, &tris);
                let s = bvh.stats();
                assert!(s.max_leaf_size <= MAX_LEAF_SIZE);
                assert!(s.sah_cost.is_finite() && s.sah_cost >= 1.0);
            }
        }

        #[test]
        fn identical_triangles_stay_shallow() {
            let tris = coincident(100_000);
            let bvh = build(&tris);
            let depth = validate(&bvh, &tris);
            // Coincident centroids split the index range in halves: about log2(100k / 8) levels.
            assert!(depth <= 16, "depth {depth}");
        }

        #[test]
        fn collinear_and_zero_area_triangles() {
            // Centroids on a line, every triangle a segment or a point.
            let line: Vec<[Vec3; 3]> = (0..5000)
                .map(|i| {
                    let p = Vec3::new(i as f32 * 0.5, 0.0, 0.0);
                    if i % 2 == 0 {
                        [p; 3]
                    } else {
                        [p, p + Vec3::X, p + Vec3::X * 0.25]
                    }
                })
                .collect();
            validate(&build(&line), &line);
        }

        #[test]
        fn lopsided_splits_respect_the_depth_bound() {
            let tris = nested_growing(400);
            let natural = validate(&build(&tris), &tris);
            assert!(natural > 30, "input no longer deep: {natural}");
            // Tighter bounds force the median fallback at different depths; 6 is the least
            // that halving 400 triangles down to leaves of 8 needs, so it is all medians.
            for max_depth in [6, 10, 20, 30] {
                let bvh = build_bounded(&tris, max_depth);
                let depth = validate(&bvh, &tris);
                assert!(depth <= max_depth, "{depth} > {max_depth}");
                assert!(bvh.stats().max_leaf_size <= MAX_LEAF_SIZE);
                if max_depth == 6 {
                    assert_eq!(depth, 6);
                }
            }
        }

        #[test]
        fn huge_coordinates() {
            let mut rng = Rng::new(12);
            let mut tris = soup(5000, &mut rng);
            for (i, t) in tris.iter_mut().enumerate() {
                // Soup coordinates reach 1.2: this spans the whole range a scene may have.
                let scale = if i % 2 == 0 {
                    super::super::super::MAX_COORDINATE / 1.2
                } else {
                    1e-30
                };
                *t = t.map(|p| p * scale);
            }
            let bvh = build(&tris);
            validate(&bvh, &tris);
            assert!(bvh.stats().sah_cost.is_finite());
        }

        #[test]
        fn deterministic_across_runs_and_thread_counts() {
            let mut rng = Rng::new(13);
            let mut tris = soup(60_000, &mut rng);
            tris.extend(coincident(10_000));
            let a = build(&tris);
            let b = build(&tris);
            assert_eq!(a, b);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let c = pool.install(|| build(&tris));
            assert_eq!(a, c);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(3)
                .build()
                .unwrap();
            let d = pool.install(|| build(&tris));
            assert_eq!(a, d);
        }

        /// Build time for a million triangles; run with `--ignored --nocapture`.
        #[test]
        #[ignore]
        fn build_a_million_triangles() {
            let tris = soup(1_000_000, &mut Rng::new(14));
            let start = std::time::Instant::now();
            let bvh = build(&tris);
            let took = start.elapsed();
            println!("1M triangles: {took:?}, {:?}", bvh.stats());
            for threads in [1, 2, 1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let start = std::time::Instant::now();
                let again = pool.install(|| build(&tris));
                println!("{threads} threads: {:?}", start.elapsed());
                assert_eq!(again, bvh);
            }
            validate(&bvh, &tris);
        }
    }
}
