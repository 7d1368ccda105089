//! Turns the builder's tree into the flat, depth-first node array the traversal and the GPU read.

use super::{Aabb, Child, Node};

/// The builder's tree. Leaves address the final leaf order.
pub(super) enum BuildNode {
    /// A leaf slot (see [`leaf_slot`]).
    Leaf(Child),
    Interior {
        bounds: Aabb,
        children: Box<[BuildNode; 2]>,
    },
    /// A subtree one thread built straight into depth-first order: `nodes[0]` is its root, and
    /// interior slots count from it.
    Flat { bounds: Aabb, nodes: Vec<Node> },
}

/// The slot of a leaf holding the primitives `start .. start + count` of the leaf order.
pub(super) fn leaf_slot(bounds: &Aabb, start: u32, count: u32) -> Child {
    Child {
        min: bounds.min.to_array(),
        index: start,
        max: bounds.max.to_array(),
        count,
    }
}

/// Flattens depth first, node 0 the root, each node's first interior child right after it.
/// A root that is a leaf becomes one node with the leaf in its first slot and nothing in its
/// second; no root (no primitives) becomes one node with two empty slots.
pub(super) fn flatten(root: Option<BuildNode>) -> Vec<Node> {
    match root {
        None => vec![Node {
            children: [Child::NONE; 2],
        }],
        Some(BuildNode::Leaf(leaf)) => vec![Node {
            children: [leaf, Child::NONE],
        }],
        Some(BuildNode::Flat { nodes, .. }) => nodes,
        Some(BuildNode::Interior { children, .. }) => {
            let mut nodes = Vec::new();
            emit(&children, &mut nodes);
            nodes
        }
    }
}

/// Appends the node with these children and its subtrees; returns its index.
fn emit(children: &[BuildNode; 2], nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len();
    nodes.push(Node {
        children: [Child::NONE; 2],
    });
    let mut slots = [Child::NONE; 2];
    for (s, child) in slots.iter_mut().zip(children.iter()) {
        *s = match child {
            BuildNode::Leaf(leaf) => *leaf,
            BuildNode::Interior { bounds, children } => {
                interior_slot(bounds, emit(children, nodes))
            }
            BuildNode::Flat {
                bounds,
                nodes: subtree,
            } => {
                let base = nodes.len() as u32;
                nodes.extend(subtree.iter().map(|n| rebase(n, base, 0)));
                interior_slot(bounds, base)
            }
        };
    }
    nodes[me].children = slots;
    me as u32
}

/// Offsets a tree's indices to where it sits: interior children by `node_base`, leaves by
/// `triangle_base` (a flat subtree's by its first node's position; a mesh tree's also by its
/// first triangle's, `instances.rs`).
pub(super) fn rebase(node: &Node, node_base: u32, triangle_base: u32) -> Node {
    let mut node = *node;
    for c in &mut node.children {
        if c.is_leaf() {
            c.index += triangle_base;
        } else if c.is_interior() {
            c.index += node_base;
        }
    }
    node
}

/// The slot of an interior child whose node sits at `index`.
pub(super) fn interior_slot(bounds: &Aabb, index: u32) -> Child {
    Child {
        min: bounds.min.to_array(),
        index,
        max: bounds.max.to_array(),
        count: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::EMPTY;
    use super::*;
    use glam::Vec3;

    fn unit_box(x: f32) -> Aabb {
        Aabb {
            min: Vec3::splat(x),
            max: Vec3::splat(x + 1.0),
        }
    }

    fn leaf(start: u32, count: u32, x: f32) -> BuildNode {
        BuildNode::Leaf(leaf_slot(&unit_box(x), start, count))
    }

    fn slot(node: BuildNode) -> Child {
        match node {
            BuildNode::Leaf(c) => c,
            _ => unreachable!(),
        }
    }

    fn interior(a: BuildNode, b: BuildNode) -> BuildNode {
        BuildNode::Interior {
            bounds: Aabb::empty(),
            children: Box::new([a, b]),
        }
    }

    #[test]
    fn depth_first_layout() {
        // root(interior(l0, l1), interior(l2, interior(l3, l4)))
        let tree = interior(
            interior(leaf(0, 1, 0.0), leaf(1, 2, 1.0)),
            interior(leaf(3, 1, 2.0), interior(leaf(4, 1, 3.0), leaf(5, 3, 4.0))),
        );
        let nodes = flatten(Some(tree));
        assert_eq!(nodes.len(), 4);
        assert_eq!(
            nodes[0].children.map(|c| (c.index, c.count)),
            [(1, 0), (2, 0)]
        );
        assert_eq!(
            nodes[1].children.map(|c| (c.index, c.count)),
            [(0, 1), (1, 2)]
        );
        assert_eq!(
            nodes[2].children.map(|c| (c.index, c.count)),
            [(3, 1), (3, 0)]
        );
        assert_eq!(
            nodes[3].children.map(|c| (c.index, c.count)),
            [(4, 1), (5, 3)]
        );
        assert_eq!(nodes[3].children[1].min, [4.0; 3]);
    }

    #[test]
    fn leaf_root_and_no_root() {
        let nodes = flatten(Some(leaf(0, 3, 0.0)));
        assert_eq!(nodes.len(), 1);
        assert_eq!(nodes[0].children[0].count, 3);
        assert_eq!(nodes[0].children[1].index, EMPTY);
        let nodes = flatten(None);
        assert_eq!(nodes[0].children, [Child::NONE; 2]);
    }

    #[test]
    fn flat_subtrees_are_rebased_where_they_land() {
        // root(interior(l0, l1), flat(l2, flat-interior(l3, l4))): the flat subtree's own
        // indices count from its root.
        let flat = BuildNode::Flat {
            bounds: unit_box(2.0),
            nodes: vec![
                Node {
                    children: [slot(leaf(2, 1, 2.0)), interior_slot(&unit_box(3.0), 1)],
                },
                Node {
                    children: [slot(leaf(3, 1, 3.0)), slot(leaf(4, 2, 4.0))],
                },
            ],
        };
        let tree = interior(interior(leaf(0, 1, 0.0), leaf(1, 1, 1.0)), flat);
        let nodes = flatten(Some(tree));
        assert_eq!(nodes.len(), 4);
        assert_eq!(nodes[0].children.map(|c| c.index), [1, 2]);
        assert_eq!(
            nodes[2].children.map(|c| (c.index, c.count)),
            [(2, 1), (3, 0)]
        );
        assert_eq!(
            nodes[3].children.map(|c| (c.index, c.count)),
            [(3, 1), (4, 2)]
        );
        assert_eq!(nodes[0].children[1].min, [2.0; 3]);
    }
}
