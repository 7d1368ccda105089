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
    /// Walks the tree from the root (of a two-level tree: its top level, whose leaves are the
    /// instances). A malformed tree (a cycle, an index past the end) is walked only as far as
    /// it is valid.
    pub fn stats(&self) -> BvhStats {
        if self.instances.is_empty() {
            return self.stats_from(0);
        }
        // The top level starts after the marker node; the mesh trees follow it.
        let mut stats = self.stats_from(1);
        if let Some(first_mesh) = self.instances.iter().map(|i| i.root).min() {
            stats.node_count = first_mesh as usize - 1;
        }
        stats
    }

    /// The bottom level of a two-level tree, each mesh's tree once: nodes and leaves summed,
    /// the deepest path, the largest leaf, and the SAH costs averaged weighted by triangles.
    /// `None` for a one-level tree.
    pub fn mesh_stats(&self) -> Option<BvhStats> {
        if self.instances.is_empty() {
            return None;
        }
        let mut roots: Vec<u32> = self.instances.iter().map(|i| i.root).collect();
        roots.sort_unstable();
        roots.dedup();
        let mut total = BvhStats {
            node_count: 0,
            leaf_count: 0,
            depth: 0,
            sah_cost: 0.0,
            max_leaf_size: 0,
        };
        let mut weighted = 0.0f64;
        for (k, &root) in roots.iter().enumerate() {
            let end = roots.get(k + 1).map_or(self.nodes.len(), |&r| r as usize);
            let s = self.stats_from(root);
            let triangles = self.triangles_below(root) as f64;
            total.node_count += end - root as usize;
            total.leaf_count += s.leaf_count;
            total.depth = total.depth.max(s.depth);
            total.max_leaf_size = total.max_leaf_size.max(s.max_leaf_size);
            weighted += f64::from(s.sah_cost) * triangles;
        }
        total.sah_cost = (weighted / self.order.len().max(1) as f64) as f32;
        Some(total)
    }

    /// The triangles in the leaves below node `root`.
    fn triangles_below(&self, root: u32) -> usize {
        let mut stack = vec![root];
        let mut count = 0;
        while let Some(index) = stack.pop() {
            let Some(node) = self.node(index) else {
                continue;
            };
            for c in node.children {
                if c.is_leaf() {
                    count += c.count as usize;
                } else if c.is_interior() && c.index > index {
                    stack.push(c.index);
                }
            }
        }
        count
    }

    fn stats_from(&self, root: u32) -> BvhStats {
        let mut leaf_count = 0;
        let mut depth = 0;
        let mut max_leaf_size = 0;
        let mut cost = 0.0f64;
        let root_area = self.node(root).map_or(0.0, |n| node_area(n.children));
        let weight = |area: f64| {
            if root_area > 0.0 {
                area / root_area
            } else {
                1.0
            }
        };
        let mut stack = vec![(root, 1usize)];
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
