//! Which meshes are kept once in their own space and placed by instances (the renderer then
//! traces a two-level BVH) rather than copied into world space at every placement, and the
//! per-instance transforms of `EXT_mesh_gpu_instancing`.
//!
//! Why a choice at all: a flattened mesh costs memory at every placement, an instanced one
//! costs traversal time (each ray entering an instance is moved into its space). So by default
//! a mesh is instanced only where copying it would add many triangles, and never where it
//! emits light: each placement of an emissive mesh must be its own light, with its own area,
//! and the light table samples world-space triangles.

use glam::{Mat4, Quat, Vec3, Vec4};
use gltf::json::{self, Value};

use super::accessor::{AccessorReader, Role};

/// The glTF extension that places one mesh many times from one node.
pub const GPU_INSTANCING: &str = "EXT_mesh_gpu_instancing";

/// How meshes that are placed several times are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Instancing {
    /// Instanced where the copies beyond the first would add at least
    /// [`AUTO_MIN_COPIED_TRIANGLES`] triangles; flattened otherwise.
    #[default]
    Auto,
    /// Every non-emissive mesh is instanced, even one placed once (tests compare the two
    /// ways of rendering the same file).
    Always,
    /// Every mesh is copied into world space at each placement.
    Never,
}

/// The copies (triangles beyond one placement's) from which [`Instancing::Auto`] instances a
/// mesh: 64 Ki triangles are about 16 MB of host and device memory.
pub const AUTO_MIN_COPIED_TRIANGLES: u64 = 1 << 16;

/// The number of times each mesh is placed by the document's nodes, counting each of a node's
/// `EXT_mesh_gpu_instancing` instances (an unreadable count counts one).
pub(super) fn placements_per_mesh(root: &json::Root) -> Vec<u64> {
    let mut counts = vec![0u64; root.meshes.len()];
    for node in &root.nodes {
        let Some(mesh) = node.mesh else { continue };
        let instances = instancing_attributes(node)
            .and_then(|attributes| {
                attributes
                    .values()
                    .filter_map(Value::as_u64)
                    .find_map(|a| root.accessors.get(a as usize))
                    .map(|a| a.count.0)
            })
            .unwrap_or(1);
        if let Some(c) = counts.get_mut(mesh.value()) {
            *c = c.saturating_add(instances.max(1));
        }
    }
    counts
}

/// The triangles mesh `mesh` has, estimated from its accessors' counts without reading them.
pub(super) fn estimated_triangles(root: &json::Root, mesh: &json::Mesh) -> u64 {
    use json::mesh::Mode;
    mesh.primitives
        .iter()
        .map(|p| {
            let count = |a: usize| root.accessors.get(a).map_or(0, |a| a.count.0);
            let vertices = match &p.indices {
                Some(i) => count(i.value()),
                None => p
                    .attributes
                    .iter()
                    .find(|(semantic, _)| {
                        **semantic
                            == json::validation::Checked::Valid(json::mesh::Semantic::Positions)
                    })
                    .map_or(0, |(_, a)| count(a.value())),
            };
            match p.mode {
                json::validation::Checked::Valid(Mode::Triangles) => vertices / 3,
                json::validation::Checked::Valid(Mode::TriangleStrip | Mode::TriangleFan) => {
                    vertices.saturating_sub(2)
                }
                _ => 0,
            }
        })
        .sum()
}

/// Whether a mesh placed `placements` times with about `triangles` triangles is instanced.
pub(super) fn is_instanced(
    mode: Instancing,
    placements: u64,
    triangles: u64,
    emissive: bool,
) -> bool {
    if emissive {
        return false;
    }
    match mode {
        Instancing::Never => false,
        Instancing::Always => true,
        Instancing::Auto => {
            placements >= 2 && triangles.saturating_mul(placements - 1) >= AUTO_MIN_COPIED_TRIANGLES
        }
    }
}

/// The node's `EXT_mesh_gpu_instancing` object, if it has one.
fn extension(node: &json::Node) -> Option<&Value> {
    node.extensions
        .as_ref()
        .and_then(|e| e.others.get(GPU_INSTANCING))
}

fn instancing_attributes(node: &json::Node) -> Option<&serde_json::Map<String, Value>> {
    extension(node)?.get("attributes")?.as_object()
}

/// The node's `EXT_mesh_gpu_instancing` transforms (each T * R * S, relative to the node), or
/// `None` when it has none. Errors name the attribute and the cause.
pub(super) fn gpu_instances(
    reader: &AccessorReader<'_>,
    node: &json::Node,
) -> Result<Option<Vec<Mat4>>, String> {
    if extension(node).is_none() {
        return Ok(None);
    }
    let Some(attributes) = instancing_attributes(node) else {
        return Err(format!("{GPU_INSTANCING} has no attributes object"));
    };
    let accessor = |name: &str| -> Result<Option<usize>, String> {
        match attributes.get(name) {
            None => Ok(None),
            Some(v) => v.as_u64().map(|a| Some(a as usize)).ok_or_else(|| {
                format!("{GPU_INSTANCING} attribute {name} is not an accessor index")
            }),
        }
    };
    let read_vec3 = |name: &str, role: Role| -> Result<Option<Vec<Vec3>>, String> {
        accessor(name)?
            .map(|a| {
                reader
                    .vec3(a, role)
                    .map_err(|e| format!("{GPU_INSTANCING} {name}: {e}"))
            })
            .transpose()
    };
    let translations = read_vec3("TRANSLATION", Role::InstanceTranslation)?;
    let scales = read_vec3("SCALE", Role::InstanceScale)?;
    let rotations: Option<Vec<Vec4>> = accessor("ROTATION")?
        .map(|a| {
            reader
                .vec4(a, Role::InstanceRotation)
                .map_err(|e| format!("{GPU_INSTANCING} ROTATION: {e}"))
        })
        .transpose()?;
    let counts: Vec<(&str, usize)> = [
        translations.as_ref().map(|v| ("TRANSLATION", v.len())),
        rotations.as_ref().map(|v| ("ROTATION", v.len())),
        scales.as_ref().map(|v| ("SCALE", v.len())),
    ]
    .into_iter()
    .flatten()
    .collect();
    let Some(&(_, count)) = counts.first() else {
        return Err(format!(
            "{GPU_INSTANCING} has none of TRANSLATION, ROTATION and SCALE"
        ));
    };
    if let Some((name, n)) = counts.iter().find(|(_, n)| *n != count) {
        return Err(format!(
            "{GPU_INSTANCING} attributes differ in count: {} has {count}, {name} has {n}",
            counts[0].0
        ));
    }
    (0..count)
        .map(|i| {
            let t = translations.as_ref().map_or(Vec3::ZERO, |v| v[i]);
            let s = scales.as_ref().map_or(Vec3::ONE, |v| v[i]);
            let r = rotations.as_ref().map_or(Vec4::W, |v| v[i]);
            let q = Quat::from_vec4(r);
            let length = q.length();
            if !(length > 0.0 && length.is_finite()) {
                return Err(format!(
                    "{GPU_INSTANCING} instance {i}: rotation {r} is not a unit quaternion"
                ));
            }
            let m = Mat4::from_scale_rotation_translation(s, q / length, t);
            if !m.is_finite() {
                return Err(format!(
                    "{GPU_INSTANCING} instance {i}: transform is not finite"
                ));
            }
            Ok(m)
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_instances_only_where_copies_would_be_many() {
        let many = AUTO_MIN_COPIED_TRIANGLES;
        assert!(!is_instanced(Instancing::Auto, 1, many * 10, false));
        assert!(!is_instanced(Instancing::Auto, 2, many - 1, false));
        assert!(is_instanced(Instancing::Auto, 2, many, false));
        assert!(is_instanced(Instancing::Auto, 1001, many / 1000 + 1, false));
        assert!(!is_instanced(Instancing::Auto, 1000, many, true));
        assert!(is_instanced(Instancing::Always, 1, 1, false));
        assert!(!is_instanced(Instancing::Always, 1, 1, true));
        assert!(!is_instanced(Instancing::Never, 100, many, false));
    }
}
