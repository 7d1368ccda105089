//! Two-level BVHs: one bottom-level tree per mesh, built once in the mesh's own space, and a
//! top-level tree over the meshes' placements (instances) in world space. Memory grows with
//! unique triangles plus instances, not with the triangles placed.
//!
//! Layout in one node array: node 0 marks the tree as two-level (its first child is node 1,
//! its second is empty, which no one-level tree's root is, and its free index field holds
//! [`Bvh::instance_row`], where the GPU finds the instance records); then the top-level tree
//! (node 1 its root; its leaves hold one instance each, indexing [`Bvh::instances`]), then
//! each mesh's tree, its node and leaf indices offset to where it sits. `Bvh::order`
//! concatenates the meshes' leaf orders, so the GPU's triangle tables hold each unique
//! triangle once.
//!
//! Traversal depth: the top level is built with paths of at most [`TOP_MAX_DEPTH`] nodes and
//! the bottom levels with at most [`BOTTOM_MAX_DEPTH`], so that both together (and the two
//! entries an instance leaf may push) stay within the 64-entry stack.

use glam::{DMat4, DVec3, Mat4, Vec3};
use rayon::prelude::*;

use super::bins::BoxA;
use super::build::{build_tree, pack_all};
use super::flatten::rebase;
use super::{Aabb, Bvh, Child, Node, Ray, EMPTY, MAX_LEAF_SIZE, STACK_SIZE};

/// The most nodes on a path of the top-level tree: enough for 2^26 instances (one per leaf).
pub const TOP_MAX_DEPTH: usize = 26;

/// The most nodes on a path of a bottom-level tree: enough for 8 * 2^32 triangles.
pub const BOTTOM_MAX_DEPTH: usize = 32;

/// The most instances a two-level tree holds.
pub const MAX_INSTANCES: usize = 1 << TOP_MAX_DEPTH;

// Nearest-first traversal defers at most one child per level, and entering an instance leaf
// defers at most two more entries (the other instance and the node it displaced).
const _: () = assert!(TOP_MAX_DEPTH + BOTTOM_MAX_DEPTH + 2 <= STACK_SIZE);

/// Where a mesh is placed: `meshes[mesh]` of [`build_two_level`], moved to world space by
/// `world_from_mesh` (invertible).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub mesh: u32,
    pub world_from_mesh: Mat4,
}

/// One instance as traversal reads it, in top-level leaf order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhInstance {
    /// The node index of its mesh's tree's root.
    pub root: u32,
    /// The index of its placement in the list given to [`build_two_level`].
    pub placement: u32,
    /// Rows of the affine map from world to mesh space (row `i`: `x_i = r.xyz · p + r.w`),
    /// rounded to f32 from the exact inverse of the placement's matrix.
    pub mesh_from_world: [[f32; 4]; 3],
}

impl BvhInstance {
    /// The ray in the instance's mesh space: the same `t` names the same point, so hits in
    /// different instances compare by `t`. Each component is summed in the order
    /// `shaders/lib/bvh.wgsl` (`bvh_to_mesh`) sums it.
    pub fn to_mesh_space(&self, ray: &Ray) -> Ray {
        let m = &self.mesh_from_world;
        let linear = |r: &[f32; 4], v: Vec3| r[0] * v.x + r[1] * v.y + r[2] * v.z;
        let origin = Vec3::new(
            linear(&m[0], ray.origin) + m[0][3],
            linear(&m[1], ray.origin) + m[1][3],
            linear(&m[2], ray.origin) + m[2][3],
        );
        let dir = Vec3::new(
            linear(&m[0], ray.dir),
            linear(&m[1], ray.dir),
            linear(&m[2], ray.dir),
        );
        Ray {
            origin,
            dir,
            tmax: ray.tmax,
        }
    }
}

/// The world-space box of `local` placed by `world_from_mesh`, grown outward by a margin that
/// covers the rounding of moving a ray into mesh space, so that every hit traversal finds in
/// the mesh lies inside the instance's box.
pub fn placed_bounds(local: &Aabb, world_from_mesh: &Mat4) -> Aabb {
    let m = world_from_mesh.as_dmat4();
    let (lo, hi) = (local.min.as_dvec3(), local.max.as_dvec3());
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for corner in 0..8 {
        let pick = |bit: usize, a: f64, b: f64| if corner & bit == 0 { a } else { b };
        let p = DVec3::new(
            pick(1, lo.x, hi.x),
            pick(2, lo.y, hi.y),
            pick(4, lo.z, hi.z),
        );
        let w = m.transform_point3(p);
        min = min.min(w);
        max = max.max(w);
    }
    // A few thousand ulps of the largest magnitude involved: far more than the transform's
    // rounding, far less than any box a ray would care about.
    let scale = min
        .abs()
        .max(max.abs())
        .max_element()
        .max(m.w_axis.truncate().abs().max_element());
    let margin = scale * f64::from(f32::EPSILON) * 64.0 + f64::from(f32::MIN_POSITIVE);
    // Rounding to f32 moves each plane by at most half an ulp, well inside the margin.
    Aabb {
        min: (min - DVec3::splat(margin)).as_vec3(),
        max: (max + DVec3::splat(margin)).as_vec3(),
    }
}

/// The rows of `world_from_mesh`'s exact inverse, rounded to f32.
fn inverse_rows(world_from_mesh: &Mat4) -> [[f32; 4]; 3] {
    let inv: DMat4 = world_from_mesh.as_dmat4().inverse();
    let row = |i: usize| {
        let r = inv.row(i);
        [r.x as f32, r.y as f32, r.z as f32, r.w as f32]
    };
    [row(0), row(1), row(2)]
}

/// Builds the two-level tree: `meshes[m]` lists the original indices (into `triangles`, in
/// mesh space) of mesh `m`'s triangles, and `placements` place meshes in the world (at least
/// one, at most [`MAX_INSTANCES`]). The meshes' trees are built in parallel.
pub fn build_two_level(
    triangles: &[[Vec3; 3]],
    meshes: &[Vec<u32>],
    placements: &[Placement],
) -> Bvh {
    assert!(!placements.is_empty() && placements.len() <= MAX_INSTANCES);
    let trees: Vec<(Vec<Node>, Vec<u32>)> = meshes
        .par_iter()
        .map(|members| {
            let boxes = members
                .iter()
                .map(|&i| BoxA::from_triangle(&triangles[i as usize]))
                .collect();
            let (nodes, order) = build_tree(boxes, MAX_LEAF_SIZE, BOTTOM_MAX_DEPTH);
            // Leaf order in the mesh's numbering, back to indices into `triangles`.
            (nodes, order.iter().map(|&k| members[k as usize]).collect())
        })
        .collect();
    let mesh_bounds: Vec<Aabb> = trees
        .iter()
        .map(|(nodes, _)| {
            let [a, b] = nodes[0].children;
            a.bounds().union(&b.bounds())
        })
        .collect();

    let boxes: Vec<Aabb> = placements
        .iter()
        .map(|p| placed_bounds(&mesh_bounds[p.mesh as usize], &p.world_from_mesh))
        .collect();
    let top_bounds = boxes.iter().fold(Aabb::empty(), |b, x| b.union(x));
    let (top, top_order) = build_tree(
        boxes.iter().map(BoxA::from_aabb).collect(),
        1,
        TOP_MAX_DEPTH,
    );

    // The marker node, then the top level, then the mesh trees in mesh order.
    let marker = Node {
        children: [
            Child {
                min: top_bounds.min.to_array(),
                index: 1,
                max: top_bounds.max.to_array(),
                count: 0,
            },
            Child::NONE,
        ],
    };
    let top: Vec<Node> = std::iter::once(marker)
        .chain(top.iter().map(|n| rebase(n, 1, 0)))
        .collect();
    let mut node_base = top.len() as u32;
    let mut triangle_base = 0u32;
    let mut roots = Vec::with_capacity(trees.len());
    let mut nodes = pack_all(&top, 0);
    let mut order = Vec::new();
    for (tree, tree_order) in &trees {
        roots.push(node_base);
        let rebased: Vec<Node> = tree
            .iter()
            .map(|n| rebase(n, node_base, triangle_base))
            .collect();
        nodes.extend(pack_all(&rebased, node_base));
        order.extend_from_slice(tree_order);
        node_base += tree.len() as u32;
        triangle_base += tree_order.len() as u32;
    }
    let instances = top_order
        .iter()
        .map(|&p| {
            let placement = &placements[p as usize];
            BvhInstance {
                root: roots[placement.mesh as usize],
                placement: p,
                mesh_from_world: inverse_rows(&placement.world_from_mesh),
            }
        })
        .collect();
    debug_assert!(nodes.len() < EMPTY as usize / 2);
    // The instance records follow the nodes' rows (two each) in the GPU's node table.
    nodes[0].index = 2 * nodes.len() as u32;
    Bvh {
        nodes,
        order,
        instances,
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_meshes::{icosphere, random_rays, Rng};
    use super::super::{intersect_brute_force, Hit};
    use super::*;
    use glam::{Quat, Vec3};

    /// Every instance's triangles in world space, and which (placement, triangle) each is.
    fn flattened(
        triangles: &[[Vec3; 3]],
        meshes: &[Vec<u32>],
        placements: &[Placement],
    ) -> (Vec<[Vec3; 3]>, Vec<(u32, u32)>) {
        let mut world = Vec::new();
        let mut names = Vec::new();
        for (p, placement) in placements.iter().enumerate() {
            for &i in &meshes[placement.mesh as usize] {
                world.push(
                    triangles[i as usize].map(|v| placement.world_from_mesh.transform_point3(v)),
                );
                names.push((p as u32, i));
            }
        }
        (world, names)
    }

    /// Placements by axis permutations, mirrors and power-of-two scales, with translations.
    fn axis_placements(count: usize, meshes: u32, rng: &mut Rng) -> Vec<Placement> {
        (0..count)
            .map(|i| {
                let perm = [
                    Mat4::IDENTITY,
                    Mat4::from_cols(glam::Vec4::Y, glam::Vec4::Z, glam::Vec4::X, glam::Vec4::W),
                ][i % 2];
                let mirror = if i % 3 == 0 { -1.0 } else { 1.0 };
                let scale = Vec3::new(mirror * [1.0, 2.0, 0.5][i % 3], 1.0, [1.0, 0.25][i % 2]);
                let offset = rng.vec3(-8.0, 8.0);
                Placement {
                    mesh: i as u32 % meshes,
                    world_from_mesh: Mat4::from_translation(offset)
                        * perm
                        * Mat4::from_scale(scale),
                }
            })
            .collect()
    }

    /// Casts rays at the placed meshes two ways, through the two-level tree and by brute force
    /// over the triangles moved to world space, and demands the same answers up to rounding:
    /// the same (placement, triangle) for all but grazing rays, at nearly the same t. Returns
    /// the number of hits.
    fn agree_with_flattened(placements: &[Placement], rng: &mut Rng) -> usize {
        let (triangles, meshes) = setup(rng);
        let bvh = build_two_level(&triangles, &meshes, placements);
        assert_eq!(bvh.instances.len(), placements.len());
        let (world, names) = flattened(&triangles, &meshes, placements);
        let rays = random_rays(&world, 4000, rng);
        let (mut hits, mut same) = (0, 0);
        for (r, ray) in rays.iter().enumerate() {
            let two = bvh.intersect(&triangles, ray);
            let flat = intersect_brute_force(&world, ray);
            match (two, flat) {
                (Some(h), Some(f)) => {
                    hits += 1;
                    let placement = bvh.instances[h.instance as usize].placement;
                    if (placement, h.triangle) == names[f.triangle as usize] {
                        same += 1;
                        assert!(
                            (h.t - f.t).abs() <= 1e-4 * f.t.max(1.0),
                            "ray {r}: {h:?} {f:?}"
                        );
                    }
                    assert!(bvh.intersect_any(&triangles, ray), "ray {r}");
                }
                (None, None) => assert!(!bvh.intersect_any(&triangles, ray), "ray {r}"),
                // A hit on one side only is a ray grazing an edge.
                (h, f) => assert!(is_grazing(h.or(f).unwrap()), "ray {r}: {h:?} {f:?}"),
            }
        }
        assert!(same as f64 >= 0.99 * hits as f64, "{same} of {hits}");
        hits
    }

    fn setup(rng: &mut Rng) -> (Vec<[Vec3; 3]>, Vec<Vec<u32>>) {
        let a = icosphere(3, Vec3::ZERO).triangles();
        let b = icosphere(2, Vec3::new(1.0, 0.5, 0.0)).triangles();
        let mut triangles = a.clone();
        triangles.extend(&b);
        // A few loose triangles of their own, as a scene's non-instanced geometry would be.
        let loose = super::super::test_meshes::soup(50, rng);
        triangles.extend(&loose);
        let n = |r: std::ops::Range<usize>| r.map(|i| i as u32).collect::<Vec<_>>();
        let meshes = vec![
            n(0..a.len()),
            n(a.len()..a.len() + b.len()),
            n(a.len() + b.len()..triangles.len()),
        ];
        (triangles, meshes)
    }

    #[test]
    fn two_levels_find_what_the_flattened_scene_finds() {
        let mut rng = Rng::new(21);
        let mut placements = axis_placements(40, 2, &mut rng);
        placements.push(Placement {
            mesh: 2,
            world_from_mesh: Mat4::IDENTITY,
        });
        assert!(agree_with_flattened(&placements, &mut rng) > 1000);
    }

    #[test]
    fn rotated_instances_agree_with_the_flattened_scene() {
        let mut rng = Rng::new(22);
        let placements: Vec<Placement> = (0..30)
            .map(|i| Placement {
                mesh: i % 2,
                world_from_mesh: Mat4::from_scale_rotation_translation(
                    Vec3::new(
                        1.0 + i as f32 * 0.1,
                        0.7,
                        if i % 4 == 0 { -1.3 } else { 1.3 },
                    ),
                    Quat::from_euler(glam::EulerRot::XYZ, i as f32, 0.3 * i as f32, 1.0),
                    rng.vec3(-10.0, 10.0),
                ),
            })
            .collect();
        assert!(agree_with_flattened(&placements, &mut rng) > 400);
    }

    fn is_grazing(h: Hit) -> bool {
        let w = 1.0 - h.u - h.v;
        h.u.min(h.v).min(w) < 1e-4
    }

    #[test]
    fn instance_boxes_contain_their_meshes() {
        let local = Aabb {
            min: Vec3::new(-1.0, -2.0, 0.5),
            max: Vec3::new(3.0, 0.0, 0.75),
        };
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, -1.0, 0.5),
            Quat::from_rotation_y(0.7),
            Vec3::new(1e4, 0.0, -3.0),
        );
        let b = placed_bounds(&local, &m);
        for corner in 0..8 {
            let p = Vec3::new(
                if corner & 1 == 0 {
                    local.min.x
                } else {
                    local.max.x
                },
                if corner & 2 == 0 {
                    local.min.y
                } else {
                    local.max.y
                },
                if corner & 4 == 0 {
                    local.min.z
                } else {
                    local.max.z
                },
            );
            let w = m.transform_point3(p);
            assert!(w.cmpge(b.min).all() && w.cmple(b.max).all(), "{w} {b:?}");
        }
    }

    #[test]
    fn paths_fit_the_stack() {
        let mut rng = Rng::new(23);
        let (triangles, meshes) = setup(&mut rng);
        let placements = axis_placements(3000, 3, &mut rng);
        let bvh = build_two_level(&triangles, &meshes, &placements);
        assert_eq!(bvh.order.len(), triangles.len());
        let mut sorted = bvh.order.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().enumerate().all(|(i, &k)| i as u32 == k));
        // Every instance index appears once in the top level's leaves, one per leaf.
        let mut seen = vec![false; placements.len()];
        for inst in &bvh.instances {
            assert!(!std::mem::replace(&mut seen[inst.placement as usize], true));
        }
        // The stats walk the top level only: its leaves are the instances.
        let top = bvh.stats();
        assert_eq!(top.leaf_count, placements.len());
        assert!(top.depth <= TOP_MAX_DEPTH, "{}", top.depth);
    }
}
