//! The inner loops of the SAH builder: primitive boxes held in SIMD registers, their centroids
//! binned into equal intervals per axis (Wald 2007, "On fast Construction of SAH-based Bounding
//! Volume Hierarchies", IEEE RT'07), the SAH swept over the bin boundaries, and the in-place
//! partition.
//!
//! Each level touches every primitive twice, both times in memory order: binning, then the
//! partition, which also bounds each side's centroids. The sides' boxes come from the bins, so
//! no level scans its primitives a third time. Boxes move with the primitives (32 bytes each)
//! instead of being looked up through an index, so deep levels read memory in order too.
//!
//! Centroids are kept doubled (`min + max`), a multiply saved per primitive and level;
//! coordinates are at most `MAX_COORDINATE` (1e37), so the sum stays finite. Binning is mins,
//! maxes and integer counts, so the bins, and the costs computed from them in f32, do not
//! depend on how the work is split between threads.

use glam::{Vec3, Vec3A, Vec3Swizzles};
use rayon::prelude::*;

use super::Aabb;

/// The most bins per axis; nodes of few primitives use [`SMALL_BINS`] (see [`Binning::new`]).
pub(super) const BINS: usize = 16;

/// The bins per axis of a node of at most [`SMALL_NODE`] primitives.
const SMALL_BINS: usize = 8;

/// The most primitives a node may have and still use [`SMALL_BINS`].
const SMALL_NODE: usize = 64;

/// 2^23, the float whose unit in the last place is 1.
const MANTISSA_ONE: f32 = 8_388_608.0;

/// Nodes with at least this many primitives bin (and scan) them in parallel chunks.
const PARALLEL_BIN_MIN: usize = 1 << 16;

/// Primitives per chunk of a parallel binning or scan.
const CHUNK: usize = 1 << 14;

/// The SAH cost of visiting a node, relative to intersecting one primitive.
pub(super) const TRAVERSAL_COST: f32 = 1.0;

/// A box in SIMD registers: a primitive's bounds, a bin's, a side's. `min > max` on any axis
/// means empty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BoxA {
    pub min: Vec3A,
    pub max: Vec3A,
}

impl BoxA {
    /// The identity of [`BoxA::union`].
    pub const EMPTY: BoxA = BoxA {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    pub fn from_aabb(b: &Aabb) -> Self {
        Self {
            min: b.min.into(),
            max: b.max.into(),
        }
    }

    pub fn from_triangle(tri: &[Vec3; 3]) -> Self {
        Self::from_aabb(&Aabb::from_triangle(tri))
    }

    pub fn to_aabb(self) -> Aabb {
        Aabb {
            min: self.min.into(),
            max: self.max.into(),
        }
    }

    pub fn union(self, other: BoxA) -> BoxA {
        BoxA {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn grow(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Twice the box's centre.
    pub fn doubled_centroid(&self) -> Vec3A {
        self.min + self.max
    }
}

/// A node's primitives as the builder sees them: their union and the bounds of their doubled
/// centroids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Extent {
    pub bounds: BoxA,
    pub centroids: BoxA,
}

impl Extent {
    const EMPTY: Extent = Extent {
        bounds: BoxA::EMPTY,
        centroids: BoxA::EMPTY,
    };

    fn add(mut self, b: &BoxA) -> Extent {
        self.bounds = self.bounds.union(*b);
        self.centroids.grow(b.doubled_centroid());
        self
    }

    fn merge(self, other: Extent) -> Extent {
        Extent {
            bounds: self.bounds.union(other.bounds),
            centroids: self.centroids.union(other.centroids),
        }
    }

    /// The extent of `boxes`, in parallel chunks for large sets.
    pub fn of(boxes: &[BoxA]) -> Extent {
        if boxes.len() >= PARALLEL_BIN_MIN {
            boxes
                .par_chunks(CHUNK)
                .map(|c| c.iter().fold(Extent::EMPTY, Extent::add))
                .reduce(|| Extent::EMPTY, Extent::merge)
        } else {
            boxes.iter().fold(Extent::EMPTY, Extent::add)
        }
    }
}

/// Where a node's doubled centroids fall: `count` equal intervals per axis over their bounds.
/// The same function bins and partitions, so the two always agree.
#[derive(Clone, Copy, Debug)]
pub(super) struct Binning {
    lo: Vec3A,
    scale: Vec3A,
    count: usize,
    /// Axes along which the centroids differ; the others have one bin.
    active: [bool; 3],
}

impl Binning {
    /// Bins for `n` primitives whose doubled centroids span `centroids`. Small nodes use 8 bins:
    /// a sweep costs as much as binning a few dozen primitives, and with few primitives 16 bins
    /// rarely find a better plane than 8.
    pub fn new(centroids: &BoxA, n: usize) -> Self {
        let count = if n <= SMALL_NODE { SMALL_BINS } else { BINS };
        let extent = centroids.max - centroids.min;
        let active = extent.cmpgt(Vec3A::ZERO);
        // The cap keeps a denormal extent from making the scale infinite (0 * inf is NaN).
        let scale = (Vec3A::splat(count as f32) / extent).min(Vec3A::splat(f32::MAX));
        Self {
            lo: centroids.min,
            scale: Vec3A::select(active, scale, Vec3A::ZERO),
            count,
            active: [active.test(0), active.test(1), active.test(2)],
        }
    }

    pub fn any_active(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// The bin of a doubled centroid on each axis: its position in bin widths, less a half,
    /// clamped to the bins and rounded to the nearest integer. That is the floor except on bin
    /// boundaries, which only move the boundaries' points to a neighbour: bins stay intervals
    /// in order, and binning and partitioning agree because both call this.
    ///
    /// Adding 2^23 to a float in [0, 2^23) leaves it rounded to an integer in the low bits of
    /// its mantissa. That is a few SIMD instructions for all three axes, where three saturating
    /// float-to-integer conversions took a third of the build.
    #[inline(always)]
    fn bins(&self, c: Vec3A) -> [usize; 3] {
        let position = (c - self.lo) * self.scale - Vec3A::splat(0.5);
        let clamped = position.clamp(Vec3A::ZERO, Vec3A::splat((self.count - 1) as f32));
        let rounded = clamped + Vec3A::splat(MANTISSA_ONE);
        rounded.to_array().map(|x| (x.to_bits() & 0xff) as usize)
    }
}

/// Every bin of every axis, `N` per axis (the bounds and the counts apart, so that an empty set
/// is small to write: small nodes, which are most nodes, use [`SMALL_BINS`]).
struct Bins<const N: usize> {
    bounds: [[BoxA; N]; 3],
    counts: [[u32; N]; 3],
}

impl<const N: usize> Bins<N> {
    fn empty() -> Self {
        Bins {
            bounds: [[BoxA::EMPTY; N]; 3],
            counts: [[0; N]; 3],
        }
    }

    #[inline(always)]
    fn add(&mut self, binning: &Binning, b: &BoxA) {
        let index = binning.bins(b.doubled_centroid());
        for (axis, &i) in index.iter().enumerate() {
            // `bins` is below `binning.count`, which is N: the `min` only spares the bounds check.
            let i = i.min(N - 1);
            self.bounds[axis][i] = self.bounds[axis][i].union(*b);
            self.counts[axis][i] += 1;
        }
    }

    fn merge(mut self, other: Bins<N>) -> Bins<N> {
        for axis in 0..3 {
            for i in 0..N {
                self.bounds[axis][i] = self.bounds[axis][i].union(other.bounds[axis][i]);
                self.counts[axis][i] += other.counts[axis][i];
            }
        }
        self
    }

    /// Adds `boxes` to the bins.
    fn fill(&mut self, boxes: &[BoxA], binning: &Binning) {
        for b in boxes {
            self.add(binning, b);
        }
    }

    /// The bins of `boxes`, in parallel chunks for large sets. Small sets are binned in place:
    /// most nodes are small, and returning the bins by value copied them.
    fn of(boxes: &[BoxA], binning: &Binning) -> Bins<N> {
        debug_assert_eq!(binning.count, N);
        let mut bins = Bins::empty();
        if boxes.len() >= PARALLEL_BIN_MIN {
            bins = boxes
                .par_chunks(CHUNK)
                .map(|chunk| {
                    let mut bins = Bins::empty();
                    bins.fill(chunk, binning);
                    bins
                })
                .reduce(Bins::empty, Bins::merge);
        } else {
            bins.fill(boxes, binning);
        }
        bins
    }
}

/// A split plane after bin `plane` on `axis`, and what it makes of the node.
#[derive(Clone, Copy, Debug)]
pub(super) struct Split {
    pub axis: usize,
    pub plane: usize,
    /// The SAH cost, `C_trav A + A_L N_L + A_R N_R`, with the node's areas in the unit of
    /// [`area_scale`].
    pub cost: f32,
    /// What making the node a leaf would cost instead, `A N`, in the same unit.
    pub leaf_cost: f32,
    /// The union of each side's primitives.
    pub sides: [BoxA; 2],
}

/// A power of two that brings the largest extent of `bounds` to [1, 2) (or as near as f32
/// allows), so that the node's areas times their counts are far from overflow at any scene
/// scale (coordinates reach 1e37) and keep f32's precision near zero. Scaling by a power of
/// two is exact, so it changes no comparison between costs.
pub(super) fn area_scale(bounds: &BoxA) -> f32 {
    let largest = (bounds.max - bounds.min).max_element();
    if largest.is_nan() || largest <= 0.0 {
        return 1.0;
    }
    let biased = ((largest.to_bits() >> 23) & 0xff) as i32;
    // 2^-(e) for largest = m 2^e; subnormal extents (biased 0) get the largest normal scale.
    let exponent = (127 - biased).clamp(-126, 127);
    f32::from_bits(((exponent + 127) as u32) << 23)
}

/// Half the surface area of `b` with its sides multiplied by `scale`.
#[inline(always)]
pub(super) fn half_area(b: &BoxA, scale: f32) -> f32 {
    let e = (b.max - b.min) * scale;
    e.dot(e.yzx())
}

/// The cheapest split of `boxes` (whose union is `bounds`) at a bin boundary on any axis, or
/// `None` when every boundary leaves one side empty. Ties keep the first axis and plane, so the
/// choice is deterministic.
pub(super) fn best_split(boxes: &[BoxA], bounds: &BoxA, binning: &Binning) -> Option<Split> {
    if binning.count == BINS {
        sweep(&Bins::<BINS>::of(boxes, binning), bounds, binning)
    } else {
        sweep(&Bins::<SMALL_BINS>::of(boxes, binning), bounds, binning)
    }
}

/// Sweeps the SAH over the bin boundaries of every active axis. Only a boundary between two
/// non-empty bins splits differently from its neighbours, so the sweep visits those alone:
/// in small nodes, which are most nodes, most bins are empty.
fn sweep<const N: usize>(bins: &Bins<N>, bounds: &BoxA, binning: &Binning) -> Option<Split> {
    let scale = area_scale(bounds);
    let node_area = half_area(bounds, scale);
    let n: u32 = bins.counts[0].iter().sum();
    let node_term = TRAVERSAL_COST * node_area;
    // (cost, axis, the last bin on the left)
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in (0..3).filter(|&a| binning.active[a]) {
        let (boxes, counts) = (&bins.bounds[axis], &bins.counts[axis]);
        let mut used = [0usize; N];
        let mut k = 0;
        for (i, &count) in counts.iter().enumerate() {
            used[k] = i;
            k += usize::from(count != 0);
        }
        // The cost of the right side after each used bin but the last, swept from the top.
        let mut right_cost = [0.0f32; N];
        let (mut acc, mut count) = (BoxA::EMPTY, 0);
        for u in (1..k).rev() {
            acc = acc.union(boxes[used[u]]);
            count += counts[used[u]];
            right_cost[u - 1] = half_area(&acc, scale) * count as f32;
        }
        let (mut acc, mut count) = (BoxA::EMPTY, 0);
        for u in 0..k.saturating_sub(1) {
            acc = acc.union(boxes[used[u]]);
            count += counts[used[u]];
            let cost = node_term + half_area(&acc, scale) * count as f32 + right_cost[u];
            if best.is_none_or(|b| cost < b.0) {
                best = Some((cost, axis, used[u]));
            }
        }
    }
    let (cost, axis, plane) = best?;
    // Each side's box, from the bins of the chosen axis.
    let mut sides = [BoxA::EMPTY; 2];
    for (i, b) in bins.bounds[axis].iter().enumerate() {
        let side = usize::from(i > plane);
        sides[side] = sides[side].union(*b);
    }
    Some(Split {
        axis,
        plane,
        cost,
        leaf_cost: node_area * n as f32,
        sides,
    })
}

/// Moves the primitives (`boxes` and their `ids` alike) left of `split` to the front. Returns
/// how many there are and the bounds of each side's doubled centroids. The result depends only
/// on the input, which is what keeps parallel builds deterministic.
pub(super) fn partition(
    boxes: &mut [BoxA],
    ids: &mut [u32],
    binning: &Binning,
    split: &Split,
) -> (usize, [BoxA; 2]) {
    let goes_left = |b: &BoxA| binning.bins(b.doubled_centroid())[split.axis] <= split.plane;
    let mut centroids = [BoxA::EMPTY; 2];
    let (mut i, mut j) = (0, boxes.len());
    loop {
        while i < j && goes_left(&boxes[i]) {
            centroids[0].grow(boxes[i].doubled_centroid());
            i += 1;
        }
        while i < j && !goes_left(&boxes[j - 1]) {
            centroids[1].grow(boxes[j - 1].doubled_centroid());
            j -= 1;
        }
        if i >= j {
            return (i, centroids);
        }
        // boxes[i] belongs right and boxes[j - 1] left: swap them into place.
        centroids[1].grow(boxes[i].doubled_centroid());
        centroids[0].grow(boxes[j - 1].doubled_centroid());
        boxes.swap(i, j - 1);
        ids.swap(i, j - 1);
        i += 1;
        j -= 1;
    }
}

/// Reorders `boxes` and `ids` so that the first `mid` are the primitives with the smallest
/// doubled centroids on `axis`, ties broken by id so that the split is unique.
pub(super) fn select_smallest(boxes: &mut [BoxA], ids: &mut [u32], axis: usize, mid: usize) {
    let mut keyed: Vec<(f32, u32, BoxA)> = boxes
        .iter()
        .zip(ids.iter())
        .map(|(b, &id)| (b.doubled_centroid()[axis], id, *b))
        .collect();
    keyed.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for ((b, id), k) in boxes.iter_mut().zip(ids.iter_mut()).zip(keyed) {
        (*b, *id) = (k.2, k.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f32) -> BoxA {
        BoxA {
            min: Vec3A::new(x, 0.0, 0.0),
            max: Vec3A::new(x, 0.0, 0.0),
        }
    }

    #[test]
    fn bins_cover_the_range() {
        let centroids = BoxA {
            min: Vec3A::splat(-1.0),
            max: Vec3A::splat(1.0),
        };
        let b = Binning::new(&centroids, 1000);
        assert_eq!(b.bins(Vec3A::splat(-1.0)), [0; 3]);
        assert_eq!(b.bins(Vec3A::splat(1.0)), [BINS - 1; 3]);
        assert_eq!(b.bins(Vec3A::splat(0.0)), [BINS / 2; 3]);
        // Small nodes use half the bins.
        let b = Binning::new(&centroids, 10);
        assert_eq!(b.bins(Vec3A::splat(1.0)), [SMALL_BINS - 1; 3]);
        // Extreme and degenerate extents still bin within range.
        let huge = BoxA {
            min: Vec3A::splat(-2.0e37),
            max: Vec3A::new(2.0e37, 1.0e-45, 0.0),
        };
        let b = Binning::new(&huge, 1000);
        assert_eq!(b.active, [true, true, true]);
        assert_eq!(b.bins(huge.max)[0], BINS - 1);
        assert_eq!(b.bins(huge.min), [0; 3]);
        let flat = BoxA {
            min: Vec3A::ZERO,
            max: Vec3A::new(1.0, 0.0, 0.0),
        };
        let b = Binning::new(&flat, 1000);
        assert_eq!(b.active, [true, false, false]);
        assert_eq!(b.bins(Vec3A::new(0.5, 0.0, 0.0)), [BINS / 2, 0, 0]);
    }

    #[test]
    fn area_scale_brings_any_node_near_unit_size() {
        for largest in [1.0e-45f32, 1.0e-40, 3.0e-8, 0.75, 1.0, 1.5, 7.0e5, 2.0e37] {
            let b = BoxA {
                min: Vec3A::ZERO,
                max: Vec3A::new(largest, largest * 0.5, 0.0),
            };
            let scaled = largest * area_scale(&b);
            let floor = if largest < f32::MIN_POSITIVE {
                0.0
            } else {
                1.0
            };
            assert!(scaled >= floor && scaled < 2.0, "{largest}: {scaled}");
            // Costs of the largest nodes stay finite.
            assert!((half_area(&b, area_scale(&b)) * u32::MAX as f32).is_finite());
        }
        assert_eq!(area_scale(&BoxA::EMPTY), 1.0);
        assert_eq!(area_scale(&point(3.0)), 1.0);
    }

    fn unit_cube(x: f32) -> BoxA {
        BoxA {
            min: Vec3A::new(x, 0.0, 0.0),
            max: Vec3A::new(x + 1.0, 1.0, 1.0),
        }
    }

    #[test]
    fn partition_agrees_with_the_bins_and_bounds_each_side() {
        let mut boxes: Vec<BoxA> = (0..100)
            .map(|i| unit_cube(((i * 37) % 100) as f32))
            .collect();
        let mut ids: Vec<u32> = (0..100).collect();
        let extent = Extent::of(&boxes);
        let binning = Binning::new(&extent.centroids, boxes.len());
        let split = best_split(&boxes, &extent.bounds, &binning).unwrap();
        let before = boxes.clone();
        let (mid, centroids) = partition(&mut boxes, &mut ids, &binning, &split);
        // Evenly spread points split in the middle, and each side is bounded exactly.
        assert_eq!(mid, 50);
        for (side, range) in [(0, 0..mid), (1, mid..100)] {
            let e = Extent::of(&boxes[range]);
            assert_eq!(e.bounds, split.sides[side]);
            assert_eq!(e.centroids, centroids[side]);
        }
        // Ids moved with their boxes, and nothing was lost.
        for (b, &id) in boxes.iter().zip(&ids) {
            assert_eq!(*b, before[id as usize]);
        }
        let mut sorted = ids.clone();
        sorted.sort();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn parallel_binning_and_scans_equal_sequential_ones() {
        let n = PARALLEL_BIN_MIN * 2 + 123;
        let boxes: Vec<BoxA> = (0..n)
            .map(|i| {
                let x = ((i * 7919) % 1000) as f32 * 0.01;
                BoxA {
                    min: Vec3A::new(x, -x, x * 0.5),
                    max: Vec3A::new(x + 0.3, 1.0 - x, x * 0.5 + 0.1),
                }
            })
            .collect();
        let extent = Extent::of(&boxes);
        let sequential = boxes.iter().fold(Extent::EMPTY, Extent::add);
        assert_eq!(extent, sequential);
        let binning = Binning::new(&extent.centroids, n);
        let parallel = Bins::<BINS>::of(&boxes, &binning);
        let mut serial = Bins::<BINS>::empty();
        for b in &boxes {
            serial.add(&binning, b);
        }
        assert_eq!(parallel.counts, serial.counts);
        assert_eq!(parallel.bounds, serial.bounds);
    }

    #[test]
    fn select_smallest_splits_at_the_median_with_ties_by_id() {
        let xs = [3.0, 1.0, 2.0, 1.0, 5.0, 1.0];
        let mut boxes: Vec<BoxA> = xs.iter().map(|&x| point(x)).collect();
        let mut ids: Vec<u32> = (0..6).collect();
        select_smallest(&mut boxes, &mut ids, 0, 2);
        let mut low = ids[..2].to_vec();
        low.sort();
        // Three centroids tie at 1: the two smallest ids among them go first.
        assert_eq!(low, [1, 3]);
        for (b, &id) in boxes.iter().zip(&ids) {
            assert_eq!(b.min.x, xs[id as usize]);
        }
    }
}
