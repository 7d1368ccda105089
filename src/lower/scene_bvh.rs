//! The scene's BVH: one tree over world-space triangles for a scene without instances, else
//! two levels ([`crate::bvh::build_two_level`]): a tree per shared mesh, one more for the
//! flattened triangles, and a top level over their placements. Also the instance records the
//! kernels read after the nodes.

use glam::{DMat3, Mat4};

use crate::bvh::{self, Bvh, Placement};
use crate::gpu_types as g;
use crate::scene::Scene;

/// Builds the scene's BVH.
pub fn scene_bvh(scene: &Scene) -> Bvh {
    if scene.instances.is_empty() {
        return bvh::build(&scene.positions);
    }
    let mut meshes: Vec<Vec<u32>> = scene
        .shared_meshes
        .iter()
        .map(|m| (m.first_triangle..m.first_triangle + m.triangle_count).collect())
        .collect();
    let mut placements: Vec<Placement> = scene
        .instances
        .iter()
        .map(|i| Placement {
            mesh: i.mesh,
            world_from_mesh: i.world_from_mesh,
        })
        .collect();
    let flattened = scene.flattened_triangles();
    if !flattened.is_empty() {
        placements.push(Placement {
            mesh: meshes.len() as u32,
            world_from_mesh: Mat4::IDENTITY,
        });
        meshes.push(flattened);
    }
    bvh::build_two_level(&scene.positions, &meshes, &placements)
}

/// The instance records of shaders/lib/scene.wgsl for `bvh`'s instances (placements of
/// [`scene_bvh`]: the scene's instances, then the flattened triangles' identity placement), in
/// top-level leaf order; they follow the nodes in the node table (`Bvh::instance_row`).
pub fn instance_records(scene: &Scene, bvh: &Bvh) -> Vec<g::InstanceRecord> {
    bvh.instances
        .iter()
        .map(|instance| {
            let world_from_mesh = scene
                .instances
                .get(instance.placement as usize)
                .map_or(Mat4::IDENTITY, |i| i.world_from_mesh);
            instance_record(instance, &world_from_mesh)
        })
        .collect()
}

fn instance_record(instance: &bvh::BvhInstance, world_from_mesh: &Mat4) -> g::InstanceRecord {
    let rows = |m: &Mat4| {
        let r = |i: usize| m.row(i).to_array();
        [r(0), r(1), r(2)]
    };
    let linear = DMat3::from_mat4(world_from_mesh.as_dmat4());
    let normal = linear.inverse().transpose();
    let normal_row = |i: usize| {
        let r = normal.row(i);
        [r.x as f32, r.y as f32, r.z as f32, 0.0]
    };
    g::InstanceRecord {
        mesh_from_world: instance.mesh_from_world,
        root: instance.root,
        flags: if linear.determinant() < 0.0 {
            g::INSTANCE_MIRRORED
        } else {
            0
        },
        _pad: [0; 2],
        world_from_mesh: rows(world_from_mesh),
        normal_from_mesh: [normal_row(0), normal_row(1), normal_row(2)],
    }
}
