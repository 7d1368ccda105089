//! The 32-byte node the GPU reads: both children's boxes quantised to 8 bits per plane on a
//! grid local to the node, and one index from which both children's are derived.
//!
//! Why: traversal on a CPU device spends most of its time fetching nodes (lavapipe makes each
//! 16-byte texel fetch a function call with one load per lane), and a full-precision node
//! is four such rows. This one is two, and half the bytes in cache.
//!
//! Layout (`shaders/lib/scene.wgsl`, `bvh_node`, decodes the same words the same way):
//!
//! - `origin`: the lowest corner of the two children's boxes;
//! - `info`: bits 0-7, 8-15, 16-23: the biased exponents `e + 127` of the grid step `2^e` on
//!   x, y and z; bits 24-27 and 28-31: the counts of child a and b (0: an interior node,
//!   1..=[`MAX_COUNT`]: a leaf of that many triangles, [`COUNT_EMPTY`]: no child);
//! - `planes[axis]`: the quantised planes on that axis, bits 0-7 a's low, 8-15 b's low,
//!   16-23 a's high, 24-31 b's high;
//! - `index`: the one index that is not implied by the depth-first layout (see
//!   [`PackedNode::unpack`]).
//!
//! A plane decodes to `origin + q * 2^e`, evaluated in f32. The product is exact (q has 8
//! bits and the step is a normal power of two below 2^121), so the decoded value is one
//! rounding of the exact sum, whether or not a device fuses the multiply and add, and the CPU
//! and the GPU decode bit for bit the same box. Low planes are rounded down and high planes up
//! (checked in that same arithmetic), so every decoded box contains the one it encodes and
//! traversal finds the same hits as with exact boxes.

use bytemuck::{Pod, Zeroable};
use glam::Vec3A;

use super::{Child, Node, EMPTY};

/// The largest leaf the layout can say; the builder's leaves are smaller.
pub const MAX_COUNT: u32 = 14;

/// The count that marks an empty child slot.
pub const COUNT_EMPTY: u32 = 15;

// Every leaf the builder makes has a count the layout can say.
const _: () = assert!(super::MAX_LEAF_SIZE as u32 <= MAX_COUNT);

/// The largest magnitude of a coordinate the quantised boxes can bound: a node's extent
/// (at most twice this) must fit in 255 steps of at most 2^120. Scenes are refused beyond it.
pub const MAX_COORDINATE: f32 = 1.0e37;

/// The smallest and the largest grid exponent: steps stay normal, and 255 steps stay below
/// 2^128, so no product overflows.
const MIN_EXPONENT: i32 = -126;
const MAX_EXPONENT: i32 = 120;

/// One node as the GPU reads it: two 16-byte rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct PackedNode {
    pub origin: [f32; 3],
    pub info: u32,
    pub planes: [u32; 3],
    pub index: u32,
}

/// The grid step `2^e` as an f32 (e within [MIN_EXPONENT, MAX_EXPONENT]).
fn step(exponent: i32) -> f32 {
    f32::from_bits(((exponent + 127) as u32) << 23)
}

/// A quantised plane's value, as both the CPU and the GPU compute it.
fn plane(origin: f32, q: u32, step: f32) -> f32 {
    origin + q as f32 * step
}

/// `1 / step(exponent)`, exactly (a power of two too): a product with it is the quotient by
/// the step without a division.
fn inverse_step(exponent: i32) -> f32 {
    f32::from_bits(((127 - exponent) as u32) << 23)
}

/// The smallest e with `2^e >= x` for a positive normal `x`, read from its bits (and -127 or
/// -126 for zero and subnormals): the packer's first guess at a grid exponent.
fn ceil_log2(x: f32) -> i32 {
    let bits = x.to_bits();
    let exponent = ((bits >> 23) & 0xff) as i32 - 127;
    exponent + i32::from(bits & 0x7f_ffff != 0)
}

// Every search below starts from an estimate rounded in f32 and walks to its answer, which is
// unique because planes grow with q (or e). The estimate is almost always the answer, so each
// loop's test is one predictable branch; the walks matter only where steps are finer than the
// f32 spacing of the coordinates (tiny boxes far from the origin). The quantisers take all
// three axes at once, and each lane walks on its own.

/// Each axis's quantised planes, `origin + q step` in f32, as [`plane`] computes them.
fn planes(origin: Vec3A, q: Vec3A, step: Vec3A) -> Vec3A {
    origin + q * step
}

/// Per axis, the highest q whose plane lies at or below `lo` (0 when none above the origin
/// does), as an integer-valued float.
fn quantise_low(origin: Vec3A, step: Vec3A, inverse: Vec3A, lo: Vec3A) -> Vec3A {
    let top = Vec3A::splat(255.0);
    let mut q = ((lo - origin) * inverse).floor().clamp(Vec3A::ZERO, top);
    loop {
        let down = q.cmpgt(Vec3A::ZERO) & planes(origin, q, step).cmpgt(lo);
        if !down.any() {
            break;
        }
        q = Vec3A::select(down, q - Vec3A::ONE, q);
    }
    loop {
        let up = q.cmplt(top) & planes(origin, q + Vec3A::ONE, step).cmple(lo);
        if !up.any() {
            break;
        }
        q = Vec3A::select(up, q + Vec3A::ONE, q);
    }
    q
}

/// Per axis, the lowest q whose plane lies at or above `hi` (255 when none does: see
/// [`MAX_COORDINATE`]), as an integer-valued float.
fn quantise_high(origin: Vec3A, step: Vec3A, inverse: Vec3A, hi: Vec3A) -> Vec3A {
    let top = Vec3A::splat(255.0);
    let mut q = ((hi - origin) * inverse).ceil().clamp(Vec3A::ZERO, top);
    loop {
        let up = q.cmplt(top) & planes(origin, q, step).cmplt(hi);
        if !up.any() {
            break;
        }
        q = Vec3A::select(up, q + Vec3A::ONE, q);
    }
    loop {
        let down = q.cmpgt(Vec3A::ZERO) & planes(origin, q - Vec3A::ONE, step).cmpge(hi);
        if !down.any() {
            break;
        }
        q = Vec3A::select(down, q - Vec3A::ONE, q);
    }
    q
}

/// The smallest exponent whose 255 steps from `origin` reach `hi`.
fn grid_exponent(origin: f32, hi: f32) -> i32 {
    let mut e = ceil_log2((hi - origin) * (1.0 / 255.0)).clamp(MIN_EXPONENT, MAX_EXPONENT);
    while e < MAX_EXPONENT && plane(origin, 255, step(e)) < hi {
        e += 1;
    }
    while e > MIN_EXPONENT && plane(origin, 255, step(e - 1)) >= hi {
        e -= 1;
    }
    e
}

/// The count field of a child slot.
fn count_of(c: &Child) -> u32 {
    if c.index == EMPTY {
        COUNT_EMPTY
    } else {
        debug_assert!(c.count <= MAX_COUNT, "leaf of {} triangles", c.count);
        c.count.min(MAX_COUNT)
    }
}

fn is_leaf_count(count: u32) -> bool {
    (1..=MAX_COUNT).contains(&count)
}

impl PackedNode {
    /// Packs the node stored at `position` of a depth-first array (node 0 the root, a node's
    /// first interior child right after it, and the triangles of a node's two leaf children
    /// adjacent in leaf order, as [`super::build`] lays them out). The boxes grow outward to
    /// the grid; indices come back exactly from [`PackedNode::unpack`].
    pub fn pack(node: &Node, position: u32) -> PackedNode {
        let [a, b] = node.children;
        let present = node.children.map(|c| c.index != EMPTY);
        let mut packed = PackedNode::default();
        let mut exponents = [MIN_EXPONENT; 3];
        if present[0] || present[1] {
            let corners = node
                .children
                .map(|c| (Vec3A::from(c.min), Vec3A::from(c.max)));
            // An absent child stands in as the present one, so that every lane holds a real
            // box; its planes are not stored.
            let corners = [0, 1].map(|slot| corners[if present[slot] { slot } else { 1 - slot }]);
            let origin = corners[0].0.min(corners[1].0);
            let hi = corners[0].1.max(corners[1].1);
            for axis in 0..3 {
                exponents[axis] = grid_exponent(origin[axis], hi[axis]);
            }
            let step = Vec3A::from_array(exponents.map(step));
            let inverse = Vec3A::from_array(exponents.map(inverse_step));
            for (slot, (lo, hi)) in corners.iter().enumerate() {
                if !present[slot] {
                    continue;
                }
                let low = quantise_low(origin, step, inverse, *lo).to_array();
                let high = quantise_high(origin, step, inverse, *hi).to_array();
                for axis in 0..3 {
                    packed.planes[axis] |=
                        (low[axis] as u32) << (8 * slot) | (high[axis] as u32) << (16 + 8 * slot);
                }
            }
            packed.origin = origin.to_array();
        }
        let info = (0..3).fold(0, |info, axis| {
            info | ((exponents[axis] + 127) as u32) << (8 * axis)
        });
        let (ca, cb) = (count_of(&a), count_of(&b));
        packed.info = info | ca << 24 | cb << 28;
        packed.index = if is_leaf_count(ca) {
            a.index
        } else if cb != COUNT_EMPTY && !(ca == COUNT_EMPTY && cb == 0) {
            b.index
        } else {
            0
        };
        debug_assert_eq!(
            packed.unpack(position).children.map(|c| (c.index, c.count)),
            [a, b].map(|c| (c.index, c.count)),
            "node {position} is not laid out depth first"
        );
        packed
    }

    /// The node at `position`, its boxes as decoded from the grid. Child a, when interior, is
    /// the next node; when a leaf, its triangles start at `index`. Child b is then: `index`
    /// when a is interior (whatever b is); the next node when b is interior behind a leaf;
    /// the triangles right after a's when both are leaves.
    pub fn unpack(&self, position: u32) -> Node {
        let ca = (self.info >> 24) & 15;
        let cb = self.info >> 28;
        let a_index = if ca == 0 { position + 1 } else { self.index };
        let b_index = if cb == 0 && ca != 0 {
            position + 1
        } else if is_leaf_count(ca) && is_leaf_count(cb) {
            self.index + ca
        } else {
            self.index
        };
        let mut children = [Child::NONE; 2];
        for (slot, (count, index)) in [(ca, a_index), (cb, b_index)].into_iter().enumerate() {
            if count == COUNT_EMPTY {
                continue;
            }
            let mut c = Child {
                min: [0.0; 3],
                index,
                max: [0.0; 3],
                count,
            };
            for axis in 0..3 {
                let s = step(((self.info >> (8 * axis)) & 255) as i32 - 127);
                let q = |shift: usize| (self.planes[axis] >> shift) & 255;
                c.min[axis] = plane(self.origin[axis], q(8 * slot), s);
                c.max[axis] = plane(self.origin[axis], q(16 + 8 * slot), s);
            }
            children[slot] = c;
        }
        Node { children }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Aabb;
    use glam::Vec3;

    fn child(min: [f32; 3], max: [f32; 3], index: u32, count: u32) -> Child {
        Child {
            min,
            index,
            max,
            count,
        }
    }

    fn contains(outer: &Child, inner: &Child) -> bool {
        outer.bounds().contains(&inner.bounds())
    }

    #[test]
    fn boxes_grow_outward_by_less_than_a_step() {
        let a = child([0.1, -3.0, 5.0], [0.7, -2.5, 5.0], 3, 2);
        let b = child([0.4, -2.9, 4.0], [1.3, -1.0, 4.5], 5, 4);
        let node = Node { children: [a, b] };
        let unpacked = PackedNode::pack(&node, 7).unpack(7);
        for (exact, decoded) in node.children.iter().zip(&unpacked.children) {
            assert!(contains(decoded, exact), "{decoded:?} misses {exact:?}");
            let union = a.bounds().union(&b.bounds());
            let steps = union.extent() / 255.0 * 2.0;
            let grown = (Vec3::from(exact.min) - Vec3::from(decoded.min))
                .max(Vec3::from(decoded.max) - Vec3::from(exact.max));
            assert!(grown.cmple(steps).all(), "grew by {grown} (steps {steps})");
        }
        // The flat axis (z of a) stays flat.
        assert_eq!(unpacked.children[0].min[2], unpacked.children[0].max[2]);
    }

    #[test]
    fn indices_come_back_for_every_arrangement() {
        let bx = |i: u32, n: u32| child([0.0; 3], [1.0; 3], i, n);
        let cases = [
            // Both interior: a is the next node, b stored.
            [bx(11, 0), bx(40, 0)],
            // a interior, b a leaf.
            [bx(11, 0), bx(90, 3)],
            // a a leaf, b interior (the next node).
            [bx(90, 3), bx(11, 0)],
            // Both leaves, adjacent in leaf order.
            [bx(90, 3), bx(93, MAX_COUNT)],
            // The root of a one-leaf scene and of an empty one.
            [bx(0, 5), Child::NONE],
            [Child::NONE, Child::NONE],
        ];
        for children in cases {
            let node = Node { children };
            let unpacked = PackedNode::pack(&node, 10).unpack(10);
            assert_eq!(
                unpacked.children.map(|c| (c.index, c.count)),
                children.map(|c| (c.index, c.count)),
                "{children:?}"
            );
            for (exact, decoded) in children.iter().zip(&unpacked.children) {
                if exact.index == EMPTY {
                    assert_eq!(*decoded, Child::NONE);
                } else {
                    assert!(contains(decoded, exact));
                }
            }
        }
    }

    #[test]
    fn extreme_extents_stay_conservative() {
        let cases = [
            // Tiny boxes far from the origin, where f32 steps are coarse.
            (
                [1.0e6, 1.0e6, -1.0e6],
                [1.0e6 + 0.25, 1.0e6, -1.0e6 + 0.0625],
            ),
            // Subnormal-scale boxes around zero.
            ([-1.0e-40, 0.0, 1.0e-44], [1.0e-40, 1.0e-39, 1.0e-43]),
            // The largest extents the scene may have.
            ([-MAX_COORDINATE; 3], [MAX_COORDINATE; 3]),
            (
                [-MAX_COORDINATE, 0.0, 1.0],
                [-MAX_COORDINATE * 0.5, 1.0e-30, MAX_COORDINATE],
            ),
        ];
        for (min, max) in cases {
            let a = child(min, max, 4, 1);
            let mid = Aabb {
                min: Vec3::from(min),
                max: Vec3::from(max),
            }
            .centroid()
            .to_array();
            let b = child(mid, max, 5, 2);
            let node = Node { children: [a, b] };
            let unpacked = PackedNode::pack(&node, 0).unpack(0);
            for (exact, decoded) in node.children.iter().zip(&unpacked.children) {
                assert!(contains(decoded, exact), "{decoded:?} misses {exact:?}");
                assert!(decoded.bounds().min.is_finite() && decoded.bounds().max.is_finite());
            }
        }
    }

    #[test]
    fn exponent_shortcuts_equal_their_definitions() {
        for e in MIN_EXPONENT..=MAX_EXPONENT {
            assert_eq!(inverse_step(e), 1.0 / step(e), "2^{e}");
        }
        let mut x = f32::MIN_POSITIVE;
        while x < 1.0e37 {
            for y in [
                x,
                x.next_up(),
                x.next_down().max(f32::MIN_POSITIVE),
                x * 1.5,
            ] {
                let e = ceil_log2(y);
                assert!(2f64.powi(e) >= f64::from(y) && 2f64.powi(e - 1) < f64::from(y));
            }
            x *= 2.0;
        }
    }

    #[test]
    fn quantisers_find_what_a_search_of_every_plane_finds() {
        // Boxes at many scales and offsets, including steps finer than the f32 spacing of the
        // coordinates, where the first estimate is far from the answer.
        let mut rng = crate::bvh::test_meshes::Rng::new(5);
        for case in 0..3000 {
            let scale = 10f32.powi(case % 13 - 6);
            let offset = [0.0, 1.0e3, -1.0e6, 3.0e7][case as usize % 4];
            let v = |rng: &mut crate::bvh::test_meshes::Rng| {
                Vec3A::from(rng.vec3(-1.0, 1.0) * scale) + Vec3A::splat(offset)
            };
            let (p, q) = (v(&mut rng), v(&mut rng));
            let (origin, hi) = (p.min(q), p.max(q));
            let mid = (origin + hi) * 0.5;
            let (lo, top) = (mid.min(hi), hi);
            for axis in 0..3 {
                let e = grid_exponent(origin[axis], hi[axis]);
                let reaches = |e: i32| plane(origin[axis], 255, step(e)) >= hi[axis];
                let smallest = (MIN_EXPONENT..=MAX_EXPONENT).find(|&e| reaches(e)).unwrap();
                assert_eq!(e, smallest, "{origin} {hi}");
            }
            let exponents = [0, 1, 2].map(|a| grid_exponent(origin[a], hi[a]));
            let step_v = Vec3A::from_array(exponents.map(step));
            let inverse = Vec3A::from_array(exponents.map(inverse_step));
            let low = quantise_low(origin, step_v, inverse, lo);
            let high = quantise_high(origin, step_v, inverse, top);
            for axis in 0..3 {
                let at = |q: u32| plane(origin[axis], q, step(exponents[axis]));
                let want_low = (0..=255).rev().find(|&q| at(q) <= lo[axis]).unwrap_or(0);
                let want_high = (0..=255).find(|&q| at(q) >= top[axis]).unwrap_or(255);
                assert_eq!(low[axis] as u32, want_low, "{origin} {lo}");
                assert_eq!(high[axis] as u32, want_high, "{origin} {top}");
            }
        }
    }

    #[test]
    fn every_plane_value_of_a_grid_is_kept_exactly() {
        // A box already on the grid packs to itself: quantising rounds only what lies between.
        let a = child([0.0, 0.0, 0.0], [1.0, 2.0, 4.0], 1, 1);
        let b = child([0.5, 1.0, 3.0], [0.75, 1.5, 3.5], 2, 1);
        let node = Node { children: [a, b] };
        assert_eq!(PackedNode::pack(&node, 0).unpack(0), node);
    }
}
