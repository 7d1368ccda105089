//! The binned SAH builder: splits primitives top down, in parallel below the top levels, into
//! a tree whose shape does not depend on thread count or scheduling.
//!
//! Each node bins its primitives' centroids and sweeps the SAH over the bin boundaries
//! (`bins.rs`); nodes of a few primitives try every split in centroid order instead
//! (`exact.rs`). Depth is bounded by switching to median splits when the remaining depth budget
//! would not survive a run of lopsided SAH splits. Subtrees small enough for one thread are
//! built straight into their own depth-first node arrays, which flattening only copies.

use glam::Vec3;
use rayon::prelude::*;

use super::bins::{best_split, partition, select_smallest, Binning, BoxA, Extent, Split};
use super::exact::{self, best_exact_split, EXACT_MAX};
use super::flatten::{flatten, interior_slot, leaf_slot, BuildNode};
use super::{Bvh, Child, Node, PackedNode, MAX_DEPTH, MAX_LEAF_SIZE};

/// Subtrees with at least this many primitives build their two halves with `rayon::join`, at
/// every level, not only at the root: a root split often peels off a small part, leaving one
/// big half that must itself be split in parallel. Smaller ones are one thread's work.
const PARALLEL_MIN: usize = 4096;

/// The limits of a build.
struct Limits {
    /// The most nodes allowed on a path ([`MAX_DEPTH`] outside tests).
    max_depth: usize,
    /// The most primitives in one leaf.
    max_leaf: usize,
}

/// The primitives of one subtree: their boxes and original indices (moved together), where
/// they start in the final leaf order, and their extent.
struct Span<'a> {
    boxes: &'a mut [BoxA],
    ids: &'a mut [u32],
    start: u32,
    extent: Extent,
}

impl Span<'_> {
    fn len(&self) -> usize {
        self.boxes.len()
    }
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
    let (nodes, order) = build_tree(triangle_boxes(triangles), MAX_LEAF_SIZE, max_depth);
    Bvh {
        nodes: pack_all(&nodes, 0),
        order,
        instances: Vec::new(),
    }
}

/// The bounds of each triangle.
pub(super) fn triangle_boxes(triangles: &[[Vec3; 3]]) -> Vec<BoxA> {
    triangles.par_iter().map(BoxA::from_triangle).collect()
}

/// The flattened tree over primitives with these `boxes`, in full precision, and the leaf
/// order: leaves of at most `max_leaf` primitives, paths of at most `max_depth` nodes.
pub(super) fn build_tree(
    mut boxes: Vec<BoxA>,
    max_leaf: usize,
    max_depth: usize,
) -> (Vec<Node>, Vec<u32>) {
    let limits = Limits {
        max_depth,
        max_leaf,
    };
    let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
    let root = if boxes.is_empty() {
        None
    } else {
        let extent = Extent::of(&boxes);
        let span = Span {
            boxes: &mut boxes,
            ids: &mut order,
            start: 0,
            extent,
        };
        Some(build_node(&limits, span, 0))
    };
    (flatten(root), order)
}

/// Packs flattened nodes that will sit at `first_position` onward in the node array.
pub(super) fn pack_all(nodes: &[Node], first_position: u32) -> Vec<PackedNode> {
    nodes
        .par_iter()
        .enumerate()
        .map(|(i, node)| PackedNode::pack(node, first_position + i as u32))
        .collect()
}

/// Builds the subtree over `span`. `depth` is the number of interior nodes above it.
fn build_node(limits: &Limits, span: Span, depth: usize) -> BuildNode {
    let bounds = span.extent.bounds.to_aabb();
    if span.len() < PARALLEL_MIN {
        let mut nodes = Vec::new();
        let root = build_serial(limits, span, depth, &mut nodes);
        return if root.is_leaf() {
            BuildNode::Leaf(root)
        } else {
            BuildNode::Flat { bounds, nodes }
        };
    }
    match split(limits, span, depth) {
        Err(leaf) => BuildNode::Leaf(leaf),
        Ok([left, right]) => {
            let (left, right) = rayon::join(
                || build_node(limits, left, depth + 1),
                || build_node(limits, right, depth + 1),
            );
            BuildNode::Interior {
                bounds,
                children: Box::new([left, right]),
            }
        }
    }
}

/// Appends the subtree over `span` to `nodes`, depth first (each node's first interior child
/// right after it, indices counted from the start of `nodes`), and returns its slot.
fn build_serial(limits: &Limits, span: Span, depth: usize, nodes: &mut Vec<Node>) -> Child {
    let bounds = span.extent.bounds.to_aabb();
    match split(limits, span, depth) {
        Err(leaf) => leaf,
        Ok([left, right]) => {
            let me = nodes.len();
            nodes.push(Node {
                children: [Child::NONE; 2],
            });
            let left = build_serial(limits, left, depth + 1, nodes);
            let right = build_serial(limits, right, depth + 1, nodes);
            nodes[me].children = [left, right];
            interior_slot(&bounds, me as u32)
        }
    }
}

/// Levels of halving it takes to bring `n` primitives down to leaves: the depth a subtree needs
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

/// Decides how to split `span` and partitions it accordingly into two non-empty spans, or
/// makes it a leaf (only when it holds at most `limits.max_leaf` primitives).
///
/// Depth bound: every node keeps `depth + median_levels(n) <= max_depth`. The SAH may peel off
/// a single primitive, so it is used only while one more level still leaves that budget; below
/// that, median splits halve the count and spend exactly one level each.
fn split<'a>(limits: &Limits, span: Span<'a>, depth: usize) -> Result<[Span<'a>; 2], Child> {
    let n = span.len();
    let can_leaf = n <= limits.max_leaf;
    let leaf = |span: &Span| leaf_slot(&span.extent.bounds.to_aabb(), span.start, n as u32);
    let binning = Binning::new(&span.extent.centroids, n);
    if !binning.any_active() {
        // Coincident centroids: no plane separates them, so split the range in the middle.
        return if can_leaf {
            Err(leaf(&span))
        } else {
            Ok(split_at(span, n / 2))
        };
    }
    if depth + 1 + median_levels(n, limits.max_leaf) <= limits.max_depth {
        if n <= EXACT_MAX {
            let best = best_exact_split(span.boxes, span.ids, &span.extent.bounds);
            if can_leaf && best.leaf_cost <= best.cost {
                return Err(leaf(&span));
            }
            exact::apply(span.boxes, span.ids, &best);
            return Ok(split_at(span, best.mid));
        }
        if let Some(best) = best_split(span.boxes, &span.extent.bounds, &binning) {
            if can_leaf && best.leaf_cost <= best.cost {
                return Err(leaf(&span));
            }
            return Ok(split_by_plane(span, &binning, &best));
        }
    }
    if can_leaf {
        return Err(leaf(&span));
    }
    Ok(median_split(span))
}

/// Partitions `span` at the plane `best`, whose sides the bins have already bounded.
fn split_by_plane<'a>(span: Span<'a>, binning: &Binning, best: &Split) -> [Span<'a>; 2] {
    let (mid, centroids) = partition(span.boxes, span.ids, binning, best);
    // A plane with primitives on both sides, and the same function bins and partitions.
    debug_assert!(mid > 0 && mid < span.boxes.len());
    let extents = [0, 1].map(|side| Extent {
        bounds: best.sides[side],
        centroids: centroids[side],
    });
    halves(span, mid, extents)
}

/// Splits `span` after its first `mid` primitives as they lie, bounding each side anew.
fn split_at(span: Span, mid: usize) -> [Span; 2] {
    let extents = [
        Extent::of(&span.boxes[..mid]),
        Extent::of(&span.boxes[mid..]),
    ];
    halves(span, mid, extents)
}

/// `span`'s first `mid` primitives and the rest, whose extents are `extents`.
fn halves(span: Span, mid: usize, extents: [Extent; 2]) -> [Span; 2] {
    let (left_boxes, right_boxes) = span.boxes.split_at_mut(mid);
    let (left_ids, right_ids) = span.ids.split_at_mut(mid);
    let [left, right] = extents;
    [
        Span {
            boxes: left_boxes,
            ids: left_ids,
            start: span.start,
            extent: left,
        },
        Span {
            boxes: right_boxes,
            ids: right_ids,
            start: span.start + mid as u32,
            extent: right,
        },
    ]
}

/// Splits at the median centroid along the axis of largest centroid extent, ordering ties by
/// original index so that the split is unique: `n / 2` primitives go left.
fn median_split(span: Span) -> [Span; 2] {
    let c = &span.extent.centroids;
    let e = c.max - c.min;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = span.len() / 2;
    select_smallest(span.boxes, span.ids, axis, mid);
    split_at(span, mid)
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
