//! The GPU traversal against the CPU BVH and brute force: on random rays over several meshes
//! they hit the same triangle at the same distance, and rays aimed at the shared edges and
//! vertices of a closed mesh, flattened or instanced, never pass through it (two-level
//! traversal against the CPU's is in tests/suite/instancing.rs).

use bounce::bvh::{self, Ray};
use bounce::harness::{trace_rays, Rng};
use bounce::render::PreparedScene;
use bounce::scene::{self, Instancing, LoadOptions};
use glam::Vec3;

use crate::common;

fn random_rays(prepared: &PreparedScene, count: usize, seed: u64) -> Vec<Ray> {
    let b = prepared.scene.bounds;
    let pad = (b.max - b.min) * 0.25;
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|i| {
            let origin = rng.in_box(b.min - pad, b.max + pad);
            // Half the rays aim at a point inside the bounds, so most of them hit.
            let dir = if i % 2 == 0 {
                (rng.in_box(b.min, b.max) - origin).normalize_or(Vec3::Z)
            } else {
                rng.unit()
            };
            let tmax = if i % 7 == 0 {
                0.3 * (b.max - b.min).length()
            } else {
                f32::MAX
            };
            Ray { origin, dir, tmax }
        })
        .collect()
}

fn random_soup(count: usize) -> PreparedScene {
    let mut rng = Rng::new(99);
    let mut scene = common::scene_of_triangles(
        (0..count)
            .map(|_| {
                let c = rng.in_box(Vec3::splat(-1.0), Vec3::splat(1.0));
                let s = 0.2;
                [c + rng.unit() * s, c + rng.unit() * s, c + rng.unit() * s]
            })
            .collect(),
    );
    scene.warnings.clear();
    PreparedScene::from_scene(scene, Default::default())
}

/// Three stacked copies of one big triangle: splitting them cannot save work, so the tree is
/// one node whose first slot is a leaf and whose second is empty.
fn one_leaf() -> PreparedScene {
    let t = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let tris = (0..3)
        .map(|i| t.map(|p| p + Vec3::Z * (0.1 * i as f32)))
        .collect();
    let mut scene = common::scene_of_triangles(tris);
    scene.warnings.clear();
    let prepared = PreparedScene::from_scene(scene, Default::default());
    let root = prepared.bvh.node(0).unwrap();
    assert_eq!(prepared.bvh.nodes.len(), 1);
    assert_eq!(root.children.map(|c| c.count), [3, 0]);
    assert_eq!(root.children[1], bvh::Child::NONE);
    prepared
}

/// Compares GPU, CPU BVH and (for the first `brute` rays) brute force.
fn compare(prepared: &PreparedScene, rays: &[Ray], brute: usize) {
    let context = common::gpu();
    let gpu_scene = prepared.upload(&context).unwrap();
    let gpu = trace_rays(&context, &gpu_scene, rays).unwrap();
    let tris = &prepared.scene.positions;
    let mut hits = 0;
    let mut ties = 0;
    for (i, (ray, g)) in rays.iter().zip(&gpu).enumerate() {
        let cpu = prepared.bvh.intersect(tris, ray);
        assert_eq!(
            g.any != 0,
            prepared.bvh.intersect_any(tris, ray),
            "ray {i}: any hit"
        );
        assert_eq!(g.any != 0, cpu.is_some(), "ray {i}: any hit vs closest hit");
        if i < brute {
            let reference = bvh::intersect_brute_force(tris, ray);
            assert_eq!(cpu, reference, "ray {i}: CPU BVH vs brute force");
        }
        match cpu {
            None => assert_eq!(g.prim, u32::MAX, "ray {i}: GPU hit, CPU missed"),
            Some(c) => {
                assert_ne!(g.prim, u32::MAX, "ray {i}: GPU missed, CPU hit {c:?}");
                hits += 1;
                let t_tol = 1e-5 * c.t.abs().max(1.0);
                assert!((g.t - c.t).abs() <= t_tol, "ray {i}: t {} vs {}", g.t, c.t);
                let original = prepared.bvh.order[g.prim as usize];
                if original != c.triangle {
                    // Two triangles at the same distance (a shared edge): either is right.
                    ties += 1;
                }
            }
        }
    }
    assert!(
        hits > rays.len() / 4,
        "only {hits} of {} rays hit",
        rays.len()
    );
    assert!(ties * 1000 <= hits, "{ties} ties among {hits} hits");
}

#[test]
fn gpu_cpu_and_brute_force_agree_on_random_rays() {
    let scenes = [
        (
            "cornell-box",
            PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap(),
        ),
        (
            "furnace",
            PreparedScene::load(&common::scene_path("furnace.gltf")).unwrap(),
        ),
        ("soup", random_soup(3000)),
        ("one leaf", one_leaf()),
    ];
    for (k, (_, prepared)) in scenes.iter().enumerate() {
        let rays = random_rays(prepared, 20_000, 1 + k as u64);
        compare(prepared, &rays, 2_000);
    }
}

#[test]
fn gpu_agrees_with_cpu_on_the_large_scene() {
    let prepared = PreparedScene::load(&common::scene_path("blob-field.glb")).unwrap();
    assert!(prepared.scene.positions.len() > 200_000);
    let rays = random_rays(&prepared, 20_000, 5);
    compare(&prepared, &rays, 20);
}

#[test]
fn rays_at_shared_edges_and_vertices_of_a_closed_mesh_never_pass_through() {
    // Flattened, and kept once as an instance (the rays then meet the mesh in its own space).
    for instancing in [Instancing::Never, Instancing::Always] {
        let options = LoadOptions {
            instancing,
            ..LoadOptions::default()
        };
        let scene = scene::load_with_options(&common::scene_path("furnace.gltf"), &options);
        let prepared = PreparedScene::from_scene(scene.unwrap(), Default::default());
        let placed = prepared.scene.instances.first().map(|i| i.world_from_mesh);
        assert_eq!(placed.is_some(), instancing == Instancing::Always);
        let to_world = placed.unwrap_or(glam::Mat4::IDENTITY);
        let b = prepared.scene.bounds;
        let center = (b.min + b.max) * 0.5;
        let far = (b.max - b.min).length() * 2.0;
        let mut rays = Vec::new();
        for tri in &prepared.scene.positions {
            let tri = tri.map(|p| to_world.transform_point3(p));
            for (j, &p) in tri.iter().enumerate() {
                let q = tri[(j + 1) % 3];
                for target in [p, (p + q) * 0.5] {
                    let dir = (target - center).normalize();
                    // From outside, straight at the vertex or edge midpoint.
                    let origin = center + dir * far;
                    rays.push(Ray {
                        origin,
                        dir: -dir,
                        tmax: f32::MAX,
                    });
                }
            }
        }
        let tris = &prepared.scene.positions;
        for (i, ray) in rays.iter().enumerate() {
            assert!(
                prepared.bvh.intersect(tris, ray).is_some(),
                "CPU, {instancing:?}: ray {i} passed through"
            );
        }
        let context = common::gpu();
        let gpu_scene = prepared.upload(&context).unwrap();
        let hits = trace_rays(&context, &gpu_scene, &rays).unwrap();
        let through = hits.iter().filter(|h| h.prim == u32::MAX).count();
        assert_eq!(
            through,
            0,
            "{instancing:?}: {through} of {} GPU rays passed through",
            rays.len()
        );
    }
}
