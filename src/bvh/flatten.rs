//! Turns the builder's tree into the flat, depth-first node array the traversal and the GPU read.

use super::{Aabb, Child, Node};

/// The builder's tree. Leaves address the final leaf order: triangles `start .. start + count`.
pub(super) enum BuildNode {
    Leaf {
        bounds: Aabb,
        start: u32,
        count: u32,
    },
    Interior {
        bounds: Aabb,
        children: Box<[BuildNode; 2]>,
    },
}

/// Flattens depth first, node 0 the root, each node's first interior child right after it.
/// A root that is a leaf becomes one node with the leaf in its first slot and nothing in its
/// second; no root (no triangles) becomes one node with two empty slots.
pub(super) fn flatten(root: Option<&BuildNode>) -> Vec<Node> {
    let mut nodes = Vec::new();
    match root {
        None => nodes.push(Node {
            children: [Child::NONE; 2],
        }),
        Some(leaf @ BuildNode::Leaf { .. }) => nodes.push(Node {
            children: [slot(leaf, 0), Child::NONE],
        }),
        Some(BuildNode::Interior { children, .. }) => {
            emit(children, &mut nodes);
        }
    }
    nodes
}

/// Appends the node with these children and its subtrees; returns its index.
fn emit(children: &[BuildNode; 2], nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len();
    nodes.push(Node {
        children: [Child::NONE; 2],
    });
    let mut slots = [Child::NONE; 2];
    for (s, child) in slots.iter_mut().zip(children.iter()) {
        let index = match child {
            BuildNode::Leaf { .. } => 0,
            BuildNode::Interior { children, .. } => emit(children, nodes),
        };
        *s = slot(child, index);
    }
    nodes[me].children = slots;
    me as u32
}

/// The child slot for `node`; `index` is the interior node's position (ignored for leaves).
fn slot(node: &BuildNode, index: u32) -> Child {
    match node {
        BuildNode::Leaf {
            bounds,
            start,
            count,
        } => Child {
            min: bounds.min.to_array(),
            index: *start,
            max: bounds.max.to_array(),
            count: *count,
        },
        BuildNode::Interior { bounds, .. } => Child {
            min: bounds.min.to_array(),
            index,
            max: bounds.max.to_array(),
            count: 0,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::super::EMPTY;
    use super::*;
    use glam::Vec3;

    fn leaf(start: u32, count: u32, x: f32) -> BuildNode {
        BuildNode::Leaf {
            bounds: Aabb {
                min: Vec3::splat(x),
                max: Vec3::splat(x + 1.0),
            },
            start,
            count,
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
        let nodes = flatten(Some(&tree));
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
        let nodes = flatten(Some(&leaf(0, 3, 0.0)));
        assert_eq!(nodes.len(), 1);
        assert_eq!(nodes[0].children[0].count, 3);
        assert_eq!(nodes[0].children[1].index, EMPTY);
        let nodes = flatten(None);
        assert_eq!(nodes[0].children, [Child::NONE; 2]);
    }
}
