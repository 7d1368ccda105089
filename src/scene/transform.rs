//! Node transforms (glTF 2.0 §3.5.3): a node's local matrix, with what an animation pose
//! sets in place of its own TRS, and every node's world matrix (which skins need for their
//! joints, wherever those sit in the hierarchy).

use glam::{Mat4, Quat, Vec3};
use gltf::json;

use super::animation::Pose;

/// Node `index`'s local transform: `matrix` (column-major) or T * R * S, with the pose's
/// translation, rotation and scale replacing the node's own where it sets them. (glTF
/// forbids animating a node that has a `matrix`; such a matrix is decomposed first.)
pub(crate) fn local_transform(
    node: &json::Node,
    index: usize,
    pose: &Pose,
) -> Result<Mat4, String> {
    if let Some(m) = node.matrix {
        let matrix = Mat4::from_cols_array(&m);
        if !pose.moves(index) {
            return Ok(matrix);
        }
        let (s, r, t) = matrix.to_scale_rotation_translation();
        return Ok(Mat4::from_scale_rotation_translation(
            pose.scale.get(&index).copied().unwrap_or(s),
            pose.rotation.get(&index).copied().unwrap_or(r),
            pose.translation.get(&index).copied().unwrap_or(t),
        ));
    }
    let t = pose
        .translation
        .get(&index)
        .copied()
        .unwrap_or_else(|| Vec3::from_array(node.translation.unwrap_or([0.0; 3])));
    let s = pose
        .scale
        .get(&index)
        .copied()
        .unwrap_or_else(|| Vec3::from_array(node.scale.unwrap_or([1.0; 3])));
    let q = match pose.rotation.get(&index) {
        Some(&q) => q,
        None => {
            let [x, y, z, w] = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |r| r.0);
            Quat::from_xyzw(x, y, z, w)
        }
    };
    // The spec requires unit quaternions; renormalising absorbs exporters' rounding.
    let length = q.length();
    if !(length > 0.0 && length.is_finite()) {
        return Err(format!(
            "rotation [{}, {}, {}, {}] is not a unit quaternion",
            q.x, q.y, q.z, q.w
        ));
    }
    Ok(Mat4::from_scale_rotation_translation(s, q / length, t))
}

/// Every node's world transform under `pose`, in node order. A node with no parent is a
/// root; the hierarchy's own faults (cycles, several parents) are reported by the scene
/// walk, so here a chain deeper than `max_depth` is simply an error.
pub(crate) fn node_worlds(
    root: &json::Root,
    pose: &Pose,
    max_depth: usize,
) -> Result<Vec<Mat4>, String> {
    let count = root.nodes.len();
    let mut parent = vec![None; count];
    for (p, node) in root.nodes.iter().enumerate() {
        for child in node.children.iter().flatten() {
            if let Some(slot) = parent.get_mut(child.value()) {
                slot.get_or_insert(p);
            }
        }
    }
    let mut worlds: Vec<Option<Mat4>> = vec![None; count];
    let mut chain = Vec::new();
    for start in 0..count {
        // Climb to the nearest node whose world is known (or a root), then come back down.
        let mut at = Some(start);
        while let Some(i) = at {
            if worlds[i].is_some() {
                break;
            }
            chain.push(i);
            if chain.len() > max_depth {
                return Err(format!(
                    "node {start} has more than {max_depth} ancestors (or the hierarchy has a cycle)"
                ));
            }
            at = parent[i];
        }
        let mut world = at.and_then(|i| worlds[i]).unwrap_or(Mat4::IDENTITY);
        while let Some(i) = chain.pop() {
            let local = local_transform(&root.nodes[i], i, pose)
                .map_err(|cause| format!("node {i}: {cause}"))?;
            world *= local;
            worlds[i] = Some(world);
        }
    }
    Ok(worlds
        .into_iter()
        .map(|w| w.unwrap_or(Mat4::IDENTITY))
        .collect())
}
