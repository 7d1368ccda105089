//! Shape statistics of a flattened BVH: counts, depth and the expected SAH cost.

use super::{Aabb, Bvh, Child};

/// What a built tree looks like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhStats {
    /// Entries in `nodes`.
    pub node_count: usize,
    /// Leaf slots.
    pub leaf_count: usize,
    /// The most nodes on a root-to-leaf path (1 for a single-node tree).
    pub depth: usize,
    /// Expected cost of a ray that hits the root box, with `C_trav = C_isect = 1`: each node
    /// costs 1 and each leaf its triangle count, weighted by the probability `A(box) / A(root)`
    /// that a random ray through the root box enters its box (MacDonald & Booth 1990, "Heuristics
    /// for ray tracing using space subdivision"). A root of zero area weighs everything by 1.
    pub sah_cost: f32,
    /// The most triangles in one leaf.
    pub max_leaf_size: usize,
}

impl Bvh {
    /// Walks the tree from the root. A malformed tree (a cycle, an index past the end) is walked
    /// only as far as it is valid.
    pub fn stats(&self) -> BvhStats {
        let mut leaf_count = 0;
        let mut depth = 0;
        let mut max_leaf_size = 0;
        let mut cost = 0.0f64;
        let root_area = self.node(0).map_or(0.0, |n| node_area(n.children));
        let weight = |area: f64| {
            if root_area > 0.0 {
                area / root_area
            } else {
                1.0
            }
        };
        let mut stack = vec![(0u32, 1usize)];
        let mut visited = 0;
        while let Some((index, level)) = stack.pop() {
            let Some(node) = self.node(index) else {
                continue;
            };
            visited += 1;
            if visited > self.nodes.len() {
                break;
            }
            depth = depth.max(level);
            cost += weight(node_area(node.children));
            for c in node.children {
                if c.is_leaf() {
                    leaf_count += 1;
                    max_leaf_size = max_leaf_size.max(c.count as usize);
                    cost += weight(c.bounds().surface_area_f64()) * f64::from(c.count);
                } else if c.is_interior() {
                    stack.push((c.index, level + 1));
                }
            }
        }
        BvhStats {
            node_count: self.nodes.len(),
            leaf_count,
            depth,
            sah_cost: cost as f32,
            max_leaf_size,
        }
    }
}

/// The area of the box around both child slots (empty slots add nothing).
fn node_area(children: [Child; 2]) -> f64 {
    let b: Aabb = children[0].bounds().union(&children[1].bounds());
    b.surface_area_f64()
}

#[cfg(test)]
mod tests {
    use super::super::{build, Vec3};

    #[test]
    fn single_triangle() {
        let s = build(&[[Vec3::ZERO, Vec3::X, Vec3::Y]]).stats();
        assert_eq!(s.node_count, 1);
        assert_eq!(s.leaf_count, 1);
        assert_eq!(s.depth, 1);
        assert_eq!(s.max_leaf_size, 1);
        // One node visit plus one triangle, both with probability 1.
        assert_eq!(s.sah_cost, 2.0);
    }

    #[test]
    fn two_far_apart_triangles() {
        // Unit right triangles in z = 0 at x = 0 and x = 9: the root box is 10 x 1 x 0 (area 20),
        // each leaf box 1 x 1 x 0 (area 2): cost = 1 + 2 * (2 / 20) * 1 = 1.2.
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = [t, t.map(|p| p + Vec3::X * 9.0)];
        let s = build(&tris).stats();
        assert_eq!((s.node_count, s.leaf_count, s.depth), (1, 2, 1));
        assert!((s.sah_cost - 1.2).abs() < 1e-6, "{}", s.sah_cost);
    }
}
