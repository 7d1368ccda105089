//! The bounding volume hierarchy over the scene's triangles: a binned-SAH builder, the flat
//! packed node layout the GPU reads, and the CPU traversal that GPU results are tested against.
//!
//! `shaders/lib/bvh.wgsl` is this module's twin: it traverses the same nodes with the same
//! arithmetic, operation for operation, so that both agree on which triangle a ray hits.

mod aabb;
mod bins;
mod build;
mod exact;
mod flatten;
mod instances;
mod packed;
mod ray;
mod stats;
mod traverse;
mod triangle;

#[cfg(test)]
mod test_meshes;
#[cfg(test)]
mod wgsl_tests;

pub use aabb::Aabb;
pub use build::build;
pub use glam::Vec3;
pub use instances::{
    build_two_level, placed_bounds, BvhInstance, Placement, BOTTOM_MAX_DEPTH, MAX_INSTANCES,
    TOP_MAX_DEPTH,
};
pub use packed::{PackedNode, MAX_COORDINATE};
pub use ray::{Hit, Ray};
pub use stats::BvhStats;
pub use triangle::{intersect_brute_force, intersect_triangle};

/// "No index": the `index` of a child slot that holds nothing.
pub const EMPTY: u32 = u32::MAX;

/// The most nodes on any root-to-leaf path. Nearest-first traversal keeps at most one deferred
/// child per level on its stack, so the GPU's 64-entry stack can never overflow.
pub const MAX_DEPTH: usize = 60;

/// The most triangles the builder puts in one leaf.
pub const MAX_LEAF_SIZE: usize = 8;

/// Entries in the traversal stack, on the CPU and in `bvh.wgsl`.
pub const STACK_SIZE: usize = 64;

/// One child slot, in full precision: what the builder makes and what a packed node decodes to
/// (`BvhChild` in `shaders/lib/scene.wgsl` is its twin; a test checks the offsets against
/// naga's layout, so the two stay one struct).
///
/// - `count > 0`: a leaf holding the triangles `order[index .. index + count]`;
/// - `count == 0 && index != EMPTY`: the interior node `nodes[index]`;
/// - `index == EMPTY`: no child. Only the root of a scene that fits in one leaf has one (its
///   second slot); its box is empty (`min = +inf`, `max = -inf`), which every ray misses.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Child {
    pub min: [f32; 3],
    pub index: u32,
    pub max: [f32; 3],
    pub count: u32,
}

impl Child {
    /// The slot that holds nothing.
    pub const NONE: Child = Child {
        min: [f32::INFINITY; 3],
        index: EMPTY,
        max: [f32::NEG_INFINITY; 3],
        count: 0,
    };

    /// The slot's bounds.
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: Vec3::from(self.min),
            max: Vec3::from(self.max),
        }
    }

    /// True for a leaf slot.
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// True for a slot pointing at an interior node.
    pub fn is_interior(&self) -> bool {
        self.count == 0 && self.index != EMPTY
    }
}

/// A two-wide node: both children's boxes, so that one fetch decides which children a ray visits.
/// The builder's full-precision form, and what [`PackedNode::unpack`] decodes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Node {
    pub children: [Child; 2],
}

/// A flattened BVH. `nodes[0]` is the root; nodes are stored depth first (a node's first
/// interior child directly follows it), packed as the GPU reads them; [`Bvh::node`] decodes
/// one. `order[k]` is the original index of the k-th triangle in leaf order, so leaves address
/// `order` and the GPU's triangle array is `order` applied to the scene's triangles.
///
/// With `instances` (a two-level tree, [`build_two_level`]), node 0 marks the tree as such and
/// leads to the top level, whose leaves index `instances`; each instance names the root of
/// its mesh's tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    pub nodes: Vec<PackedNode>,
    pub order: Vec<u32>,
    pub instances: Vec<BvhInstance>,
}

impl Bvh {
    /// Where the GPU's node table holds the instance records of a two-level tree: the row
    /// after the nodes' (the marker node's free index field says so too).
    pub fn instance_row(&self) -> u32 {
        2 * self.nodes.len() as u32
    }

    /// Node `index` with its boxes as the GPU decodes them (every box contains what the
    /// builder bounded), or None past the end.
    pub fn node(&self, index: u32) -> Option<Node> {
        self.nodes
            .get(index as usize)
            .map(|packed| packed.unpack(index))
    }
}
