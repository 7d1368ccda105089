//! Node transforms (glTF 2.0 §3.5.3): a node's local matrix, with what an animation pose
//! sets in place of its own TRS, and world matrices of the nodes skins use as joints.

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

/// World transforms of nodes under a pose, computed on demand along each node's chain of
/// parents and remembered (skins need their joints', wherever those sit in the hierarchy;
/// nodes no skin needs are never evaluated, so their faults cost nothing). A chain deeper
/// than `max_depth` is an error (it is how a cycle shows here; the scene walk reports the
/// hierarchy's own faults).
pub(crate) struct NodeWorlds {
    parent: Vec<Option<usize>>,
    known: Vec<Option<Mat4>>,
    max_depth: usize,
}

impl NodeWorlds {
    pub fn new(root: &json::Root, max_depth: usize) -> Self {
        let count = root.nodes.len();
        let mut parent = vec![None; count];
        for (p, node) in root.nodes.iter().enumerate() {
            for child in node.children.iter().flatten() {
                if let Some(slot) = parent.get_mut(child.value()) {
                    slot.get_or_insert(p);
                }
            }
        }
        NodeWorlds {
            parent,
            known: vec![None; count],
            max_depth,
        }
    }

    /// Node `index`'s world transform under `pose`.
    pub fn world(&mut self, root: &json::Root, pose: &Pose, index: usize) -> Result<Mat4, String> {
        if index >= self.known.len() {
            return Err(format!("node {index} does not exist"));
        }
        // Climb to the nearest node whose world is known (or past a root), then come back down.
        let mut chain = Vec::new();
        let mut at = Some(index);
        while let Some(i) = at {
            if self.known[i].is_some() {
                break;
            }
            chain.push(i);
            if chain.len() > self.max_depth {
                return Err(format!(
                    "node {index} has more than {} ancestors (or the hierarchy has a cycle)",
                    self.max_depth
                ));
            }
            at = self.parent[i];
        }
        let mut world = at.and_then(|i| self.known[i]).unwrap_or(Mat4::IDENTITY);
        while let Some(i) = chain.pop() {
            let local = local_transform(&root.nodes[i], i, pose)
                .map_err(|cause| format!("node {i}: {cause}"))?;
            world *= local;
            self.known[i] = Some(world);
        }
        Ok(world)
    }
}
