//! CPU traversal of the flattened BVH, one level or two: closest hit and any hit. It is the
//! oracle for the GPU: `bvh_traverse` in `shaders/lib/bvh.wgsl` follows it step for step.

use super::ray::RayPre;
use super::triangle::triangle;
use super::{Bvh, Child, Hit, Ray, EMPTY, STACK_SIZE};
use glam::Vec3;

impl Bvh {
    /// The closest hit with `0 < t < ray.tmax`. `triangles` are in the original order (the one
    /// given to [`super::build`]); the hit names the original index. Of hits at exactly the same
    /// `t`, the one earliest in (instance, leaf) order wins, as on the GPU, whatever order the
    /// nodes were visited in. A two-level tree (`instances` not empty) reads `triangles` in
    /// their meshes' own spaces and moves the ray into each instance's.
    pub fn intersect(&self, triangles: &[[Vec3; 3]], ray: &Ray) -> Option<Hit> {
        self.search(triangles, ray, false)
    }

    /// True when anything is hit with `0 < t < ray.tmax`; stops at the first hit found.
    pub fn intersect_any(&self, triangles: &[[Vec3; 3]], ray: &Ray) -> bool {
        self.search(triangles, ray, true).is_some()
    }

    fn search(&self, triangles: &[[Vec3; 3]], ray: &Ray, any_hit: bool) -> Option<Hit> {
        let pre = RayPre::new(ray)?;
        let mut best = Best {
            t: ray.tmax,
            instance: EMPTY,
            k: EMPTY,
            uv: (0.0, 0.0),
        };
        let mut visits = 0usize;
        let walk = Walk {
            bvh: self,
            triangles,
            any_hit,
            max_visits: self.nodes.len().saturating_mul(self.instances.len() + 1),
        };
        if self.instances.is_empty() {
            walk.walk_world(ray, &pre, &mut best, &mut visits);
        } else {
            walk.walk_instances(ray, &pre, &mut best, &mut visits);
        }
        if best.k == EMPTY {
            return None;
        }
        let triangle = *self.order.get(best.k as usize)?;
        Some(Hit {
            triangle,
            instance: best.instance,
            t: best.t,
            u: best.uv.0,
            v: best.uv.1,
        })
    }
}

/// The closest hit so far: its t, instance (in top-level leaf order, EMPTY for a one-level
/// tree), leaf-order triangle and barycentrics.
struct Best {
    t: f32,
    instance: u32,
    k: u32,
    uv: (f32, f32),
}

impl Best {
    /// Whether a hit at `t` on triangle `k` of `instance` replaces this one: it is closer, or
    /// as close and earlier in (instance, leaf) order.
    fn loses_to(&self, t: f32, instance: u32, k: u32) -> bool {
        t < self.t || (t == self.t && (instance, k) < (self.instance, self.k))
    }
}

/// One traversal's fixed inputs.
struct Walk<'a> {
    bvh: &'a Bvh,
    triangles: &'a [[Vec3; 3]],
    any_hit: bool,
    /// Node visits after which a malformed tree's cycle is cut: each node once, in each tree
    /// a ray may enter (a mesh's tree once per instance).
    max_visits: usize,
}

impl Walk<'_> {
    /// Nearest-child-first traversal with a fixed stack from node `root`, with the ray
    /// precomputed as `pre` in the tree's space. Both child boxes of a node are tested;
    /// leaf children are handed to `leaf` at once (nearer first), the farther of two interior
    /// children is pushed and the nearer visited next. Boxes are tested against the closest
    /// hit so far. Returns true when `leaf` says the search is done.
    ///
    /// Malformed trees never panic: out-of-range indices are skipped, a full stack drops the
    /// push, and a cycle ends after `max_visits` node visits.
    fn walk(
        &self,
        root: u32,
        pre: &RayPre,
        best: &mut Best,
        visits: &mut usize,
        mut leaf: impl FnMut(&Child, &mut Best, &mut usize) -> bool,
    ) -> bool {
        let mut stack = [0u32; STACK_SIZE];
        let mut sp = 0usize;
        let mut node = root;
        while let Some(n) = self.bvh.node(node) {
            *visits += 1;
            if *visits > self.max_visits {
                break;
            }
            let [a, b] = n.children;
            let (near_a, far_a) = pre.slab(&a, best.t);
            let (near_b, far_b) = pre.slab(&b, best.t);
            let hit_a = near_a <= far_a && a.index != EMPTY;
            let hit_b = near_b <= far_b && b.index != EMPTY;
            let swap = hit_b && (!hit_a || near_b < near_a);
            let ordered = if swap {
                [(b, hit_b), (a, hit_a)]
            } else {
                [(a, hit_a), (b, hit_b)]
            };

            let mut next = EMPTY;
            for (c, hit) in ordered {
                if !hit {
                    continue;
                }
                if c.count > 0 {
                    if leaf(&c, best, visits) {
                        return true;
                    }
                } else if next == EMPTY {
                    next = c.index;
                } else if sp < STACK_SIZE {
                    stack[sp] = c.index;
                    sp += 1;
                }
            }
            if next == EMPTY {
                if sp == 0 {
                    break;
                }
                sp -= 1;
                next = stack[sp];
            }
            node = next;
        }
        false
    }

    /// Tests the triangles of leaf `c` with `pre` (the ray in their space), naming hits as on
    /// `instance`. Returns true when an any-hit search is done.
    fn triangles(
        &self,
        c: &Child,
        pre: &RayPre,
        tmax: f32,
        instance: u32,
        best: &mut Best,
    ) -> bool {
        for k in c.index..c.index.saturating_add(c.count) {
            let Some(tri) = self
                .bvh
                .order
                .get(k as usize)
                .and_then(|&i| self.triangles.get(i as usize))
            else {
                continue;
            };
            let Some((t, u, v)) = triangle(pre, tri, tmax) else {
                continue;
            };
            if best.loses_to(t, instance, k) {
                *best = Best {
                    t,
                    instance,
                    k,
                    uv: (u, v),
                };
                if self.any_hit {
                    return true;
                }
            }
        }
        false
    }

    /// A one-level tree: its triangles are in world space.
    fn walk_world(&self, ray: &Ray, pre: &RayPre, best: &mut Best, visits: &mut usize) {
        self.walk(0, pre, best, visits, |c, best, _| {
            self.triangles(c, pre, ray.tmax, EMPTY, best)
        });
    }

    /// A two-level tree: the same traversal over instance boxes in world space, each instance
    /// leaf entered (nearer first) with the ray moved into its mesh's space, as `bvh_traverse`
    /// in shaders/lib/bvh.wgsl does.
    fn walk_instances(&self, ray: &Ray, pre: &RayPre, best: &mut Best, visits: &mut usize) {
        self.walk(0, pre, best, visits, |c, best, visits| {
            for i in c.index..c.index.saturating_add(c.count) {
                let Some(instance) = self.bvh.instances.get(i as usize) else {
                    continue;
                };
                let Some(local) = RayPre::new(&instance.to_mesh_space(ray)) else {
                    continue;
                };
                let done = self.walk(instance.root, &local, best, visits, |c, best, _| {
                    self.triangles(c, &local, ray.tmax, i, best)
                });
                if done {
                    return true;
                }
            }
            false
        });
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_meshes::{
        coincident, grid_cube, grid_plane, icosphere, random_rays, soup, Rng,
    };
    use super::super::{
        build, intersect_brute_force, intersect_triangle, Child, Hit, Node, PackedNode,
    };
    use super::*;

    /// Casts `rays` with the BVH and brute force and demands the same answer: the same triangle
    /// and bit-identical t, u, v (both run the same triangle test on the same ray), or, where two
    /// triangles are hit at exactly the same t, the same t and a tie the other side also sees.
    /// Returns the number of hits, so callers can check the rays were not all misses.
    fn agree(tris: &[[Vec3; 3]], rays: &[Ray]) -> usize {
        let bvh = build(tris);
        let mut hits = 0;
        for (i, ray) in rays.iter().enumerate() {
            let fast = bvh.intersect(tris, ray);
            let slow = intersect_brute_force(tris, ray);
            assert_eq!(
                bvh.intersect_any(tris, ray),
                slow.is_some(),
                "ray {i}: any-hit"
            );
            match (fast, slow) {
                (None, None) => {}
                (Some(f), Some(s)) if f.triangle == s.triangle => {
                    assert_eq!(f, s, "ray {i}");
                    hits += 1;
                }
                (Some(f), Some(s)) => {
                    assert_eq!(f.t, s.t, "ray {i}: different triangles at different t");
                    let (t, _, _) = intersect_triangle(ray, &tris[s.triangle as usize]).unwrap();
                    assert_eq!(t, f.t, "ray {i}");
                    hits += 1;
                }
                (f, s) => panic!("ray {i} {ray:?}: bvh {f:?}, brute force {s:?}"),
            }
        }
        println!("{hits} of {} rays hit", rays.len());
        hits
    }

    #[test]
    fn closest_hit_matches_brute_force_on_a_soup() {
        let mut rng = Rng::new(1);
        let tris = soup(3000, &mut rng);
        let rays = random_rays(&tris, 6000, &mut rng);
        assert!(agree(&tris, &rays) > 2000);
    }

    #[test]
    fn closest_hit_matches_brute_force_on_a_sphere() {
        let mut rng = Rng::new(2);
        let tris = icosphere(4, Vec3::new(0.5, -2.0, 3.0)).triangles();
        let rays = random_rays(&tris, 6000, &mut rng);
        assert!(agree(&tris, &rays) > 3000);
    }

    #[test]
    fn closest_hit_matches_brute_force_on_a_plane() {
        let mut rng = Rng::new(3);
        let tris = grid_plane(40).triangles();
        let mut rays = random_rays(&tris, 4000, &mut rng);
        // Rays starting on grid lines (the slab planes of many leaf boxes) with zero direction
        // components: the case where (bound - origin) * inv_dir would be 0 * inf.
        for i in 0..2000 {
            let x = (i % 41) as f32;
            let y = rng.range(0.0, 40.0);
            let dir = match i % 3 {
                0 => Vec3::new(0.0, rng.range(-1.0, 1.0), -1.0),
                1 => Vec3::new(0.0, 0.0, -1.0),
                _ => Vec3::new(rng.range(-1.0, 1.0), 0.0, -1.0),
            };
            rays.push(Ray {
                origin: Vec3::new(x, y, 1.0),
                dir,
                tmax: f32::INFINITY,
            });
        }
        assert!(agree(&tris, &rays) > 3000);
    }

    #[test]
    fn closest_hit_matches_brute_force_on_coincident_triangles() {
        let mut rng = Rng::new(4);
        let tris = coincident(2000);
        let mut rays = random_rays(&tris, 4000, &mut rng);
        // And rays into the stack of 2000 identical triangles, where every hit is a tie.
        for _ in 0..2000 {
            let (a, b) = (rng.f32(), rng.f32());
            let target = Vec3::new(a.min(b), 1.0 - a.max(b), 0.0);
            let origin = target + rng.unit() * 2.0;
            rays.push(Ray {
                origin,
                dir: target - origin,
                tmax: f32::INFINITY,
            });
        }
        assert!(agree(&tris, &rays) > 2000);
    }

    #[test]
    fn ties_go_to_the_earliest_leaf_position() {
        let tris = coincident(300);
        let bvh = build(&tris);
        let ray = Ray {
            origin: Vec3::new(0.2, 0.2, 1.0),
            dir: -Vec3::Z,
            tmax: f32::INFINITY,
        };
        let hit = bvh.intersect(&tris, &ray).unwrap();
        let first = bvh.order.iter().position(|&o| (o as usize) < 300).unwrap();
        assert_eq!(hit.triangle, bvh.order[first]);
    }

    #[test]
    fn single_triangle_and_empty_scenes() {
        let tris = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let bvh = build(&tris);
        let ray = Ray {
            origin: Vec3::new(0.25, 0.25, 2.0),
            dir: Vec3::new(0.0, 0.0, -2.0),
            tmax: 10.0,
        };
        assert_eq!(
            bvh.intersect(&tris, &ray),
            Some(Hit {
                triangle: 0,
                instance: EMPTY,
                t: 1.0,
                u: 0.25,
                v: 0.25
            })
        );
        assert!(bvh.intersect_any(&tris, &ray));
        let miss = Ray {
            dir: Vec3::Z,
            ..ray
        };
        assert_eq!(bvh.intersect(&tris, &miss), None);

        let empty = build(&[]);
        assert_eq!(empty.intersect(&[], &ray), None);
        assert!(!empty.intersect_any(&[], &ray));
    }

    /// Rays from outside a closed convex mesh aimed exactly at its vertices and at its edges'
    /// f32 midpoints: each must hit (never slip through between triangles), at the target.
    fn watertight_from_outside(mesh: &super::super::test_meshes::Mesh, centre: Vec3, seed: u64) {
        let tris = mesh.triangles();
        let bvh = build(&tris);
        let mut rng = Rng::new(seed);
        let mut targets: Vec<Vec3> = mesh.positions.clone();
        for [a, b] in mesh.edges() {
            targets.push((mesh.positions[a as usize] + mesh.positions[b as usize]) * 0.5);
        }
        for (i, &target) in targets.iter().enumerate() {
            // Origins in a cone around the outward direction, well away from grazing.
            let out = (target - centre).normalize();
            let jitter = rng.unit() * 0.5;
            let origin = target + (out + jitter - out * jitter.dot(out).min(0.0)) * 3.0;
            let ray = Ray {
                origin,
                dir: target - origin,
                tmax: f32::INFINITY,
            };
            let slow = intersect_brute_force(&tris, &ray)
                .unwrap_or_else(|| panic!("target {i}: brute force slipped through"));
            let fast = bvh
                .intersect(&tris, &ray)
                .unwrap_or_else(|| panic!("target {i}: bvh slipped through"));
            assert_eq!(fast.t, slow.t, "target {i}");
            // The ray enters the convex mesh at its target (t = 1); the f32 midpoint may sit a
            // rounding step off the edge, moving the entry by about that much.
            assert!((slow.t - 1.0).abs() < 1e-5, "target {i}: t {}", slow.t);
        }
    }

    #[test]
    fn watertight_at_vertices_and_edges_of_a_sphere() {
        let c = Vec3::new(0.3, 0.1, -0.7);
        watertight_from_outside(&icosphere(3, c), c, 5);
    }

    #[test]
    fn watertight_at_vertices_and_edges_of_a_cube() {
        watertight_from_outside(&grid_cube(6), Vec3::ZERO, 6);
    }

    #[test]
    fn watertight_from_inside_through_random_edge_points() {
        // From inside a closed mesh every ray hits. Aim at random points on the edges (f32
        // lerps, so on or within rounding of the edge) and at vertices.
        let c = Vec3::new(0.3, 0.1, -0.7);
        for mesh in [icosphere(3, c), grid_cube(5)] {
            let tris = mesh.triangles();
            let bvh = build(&tris);
            let mut rng = Rng::new(7);
            let origin = if mesh.positions.len() == grid_cube(5).positions.len() {
                Vec3::new(0.1, -0.2, 0.05)
            } else {
                c
            };
            let edges = mesh.edges();
            for i in 0..5000 {
                let [a, b] = edges[i % edges.len()];
                let (pa, pb) = (mesh.positions[a as usize], mesh.positions[b as usize]);
                let target = if i % 5 == 0 {
                    pa
                } else {
                    pa.lerp(pb, rng.f32())
                };
                let ray = Ray {
                    origin,
                    dir: target - origin,
                    tmax: f32::INFINITY,
                };
                assert!(intersect_brute_force(&tris, &ray).is_some(), "ray {i}");
                assert!(bvh.intersect(&tris, &ray).is_some(), "ray {i}");
                assert!(bvh.intersect_any(&tris, &ray), "ray {i}");
            }
        }
    }

    #[test]
    fn malformed_trees_do_not_panic_or_hang() {
        let tris = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let ray = Ray {
            origin: Vec3::new(0.25, 0.25, 1.0),
            dir: -Vec3::Z,
            tmax: f32::INFINITY,
        };
        let mut bvh = build(&soup(100, &mut Rng::new(8)));
        // Indices past the triangle array: skipped.
        assert_eq!(bvh.intersect(&tris, &ray), None);
        // Cycles: every node's second child is the root (its first is the next node, as the
        // layout implies).
        for (i, n) in bvh.nodes.iter_mut().enumerate() {
            let everything = |index| Child {
                min: [-10.0; 3],
                index,
                max: [10.0; 3],
                count: 0,
            };
            let node = Node {
                children: [everything(i as u32 + 1), everything(0)],
            };
            *n = PackedNode::pack(&node, i as u32);
        }
        assert_eq!(bvh.intersect(&tris, &ray), None);
        let _ = bvh.stats();
        // No nodes at all.
        let none = Bvh {
            nodes: Vec::new(),
            order: Vec::new(),
            instances: Vec::new(),
        };
        assert_eq!(none.intersect(&tris, &ray), None);
        assert_eq!(none.stats().depth, 0);
    }
}
