//! Morph targets and skins (glTF 2.0 §3.7.2.2 and §3.7.3): a primitive's local geometry
//! deformed on the CPU, once per node that draws it, before triangles are emitted.
//!
//! Morphing comes first: each target's POSITION, NORMAL and TANGENT displacements are added,
//! scaled by the node's weights. Skinning follows: each vertex is moved by the weighted sum
//! of its joints' matrices (joint world transform × inverse bind matrix), which places it in
//! world space, so the skinned node's own transform is not applied (§3.7.3.1). Every
//! JOINTS_n/WEIGHTS_n pair counts, four influences each. Normals move
//! by the inverse transpose of that blended matrix and tangents by the matrix itself; where
//! it mirrors (negative determinant) the tangent's handedness flips, and a triangle most of
//! whose corners are mirrored has its winding swapped, as a mirroring node transform would.

use glam::{Mat3, Mat4, Vec4};
use gltf::json;
use gltf::json::mesh::Semantic;
use gltf::json::validation::Checked;

use super::accessor::{AccessorReader, Role};
use super::primitive::{LocalGeometry, PrimitiveError};

/// How one node deforms its mesh.
#[derive(Clone, Debug, Default)]
pub(crate) struct Deformation {
    /// Morph target weights (empty: none).
    pub weights: Vec<f32>,
    /// World-space joint matrices of the node's skin, if it has one.
    pub joints: Option<Vec<Mat4>>,
}

impl Deformation {
    /// Whether it changes anything: a skin, or a morph.
    pub fn is_active(&self) -> bool {
        self.joints.is_some() || self.morphs()
    }

    /// Whether a morph weight is nonzero.
    pub fn morphs(&self) -> bool {
        self.weights.iter().any(|&w| w != 0.0)
    }

    /// `geometry` (primitive `primitive`'s, undeformed) morphed and skinned.
    pub fn apply(
        &self,
        reader: &AccessorReader<'_>,
        primitive: &json::mesh::Primitive,
        geometry: &LocalGeometry,
    ) -> Result<LocalGeometry, PrimitiveError> {
        let mut g = LocalGeometry {
            note: None,
            ..geometry.clone()
        };
        morph(reader, primitive, &self.weights, &mut g)?;
        if let Some(joints) = &self.joints {
            let matrices = vertex_matrices(reader, primitive, joints, g.positions.len())?;
            skin(&matrices, &mut g);
        }
        Ok(g)
    }
}

/// Adds each target's displacements, scaled by its weight, to `g`'s attributes.
fn morph(
    reader: &AccessorReader<'_>,
    primitive: &json::mesh::Primitive,
    weights: &[f32],
    g: &mut LocalGeometry,
) -> Result<(), PrimitiveError> {
    let Some(targets) = &primitive.targets else {
        return Ok(());
    };
    let count = g.positions.len();
    for (t, (target, &weight)) in targets.iter().zip(weights).enumerate() {
        if weight == 0.0 {
            continue;
        }
        let read = |index: Option<json::Index<json::Accessor>>, role: Role| {
            let Some(index) = index else {
                return Ok(None);
            };
            let deltas = reader.vec3(index.value(), role)?;
            if deltas.len() != count {
                return Err(PrimitiveError::Data(format!(
                    "morph target {t} (accessor {}) has {} elements but POSITION has {count}",
                    index.value(),
                    deltas.len()
                )));
            }
            if deltas.iter().any(|d| !d.is_finite()) {
                return Err(PrimitiveError::Data(format!(
                    "morph target {t} (accessor {}) has a value that is not finite",
                    index.value()
                )));
            }
            Ok(Some(deltas))
        };
        if let Some(d) = read(target.positions, Role::TargetPosition)? {
            for (p, d) in g.positions.iter_mut().zip(d) {
                *p += weight * d;
            }
        }
        if let (Some(d), Some(normals)) =
            (read(target.normals, Role::TargetNormal)?, &mut g.normals)
        {
            for (n, d) in normals.iter_mut().zip(d) {
                *n += weight * d;
            }
        }
        if let (Some(d), Some(tangents)) =
            (read(target.tangents, Role::TargetTangent)?, &mut g.tangents)
        {
            for (tangent, d) in tangents.iter_mut().zip(d) {
                *tangent += (weight * d).extend(0.0);
            }
        }
    }
    Ok(())
}

/// JOINTS_n/WEIGHTS_n pairs read (four influences each): more than any exporter writes.
const MAX_INFLUENCE_SETS: u8 = 16;

/// Each vertex's blended skin matrix: Σ weight × joint matrix over its JOINTS_n/WEIGHTS_n
/// sets, the weights divided by their sum (exporters round them; a vertex whose weights are
/// all zero keeps the first joint's matrix).
fn vertex_matrices(
    reader: &AccessorReader<'_>,
    primitive: &json::mesh::Primitive,
    joints: &[Mat4],
    count: usize,
) -> Result<Vec<Mat4>, PrimitiveError> {
    let attribute = |s: Semantic| {
        primitive
            .attributes
            .get(&Checked::Valid(s))
            .map(|i| i.value())
    };
    let mut sums = vec![Mat4::ZERO; count];
    let mut totals = vec![0.0f32; count];
    let mut any_set = false;
    for set in 0..MAX_INFLUENCE_SETS {
        let (Some(j), Some(w)) = (
            attribute(Semantic::Joints(u32::from(set))),
            attribute(Semantic::Weights(u32::from(set))),
        ) else {
            continue;
        };
        any_set = true;
        let indices = reader.joints(j, set)?;
        let weights = reader.vec4(w, Role::Weights(set))?;
        if indices.len() != count || weights.len() != count {
            return Err(PrimitiveError::Data(format!(
                "JOINTS_{set} and WEIGHTS_{set} have {} and {} elements but POSITION has {count}",
                indices.len(),
                weights.len()
            )));
        }
        for (v, (ids, ws)) in indices.iter().zip(&weights).enumerate() {
            for (&joint, weight) in ids.iter().zip(ws.to_array()) {
                if weight == 0.0 {
                    continue;
                }
                if !(weight.is_finite() && weight > 0.0) {
                    return Err(PrimitiveError::Data(format!(
                        "WEIGHTS_{set} element {v} has weight {weight}, not a finite positive number"
                    )));
                }
                let Some(m) = joints.get(joint as usize) else {
                    return Err(PrimitiveError::Data(format!(
                        "JOINTS_{set} element {v} names joint {joint}, but the skin has {}",
                        joints.len()
                    )));
                };
                sums[v] += *m * weight;
                totals[v] += weight;
            }
        }
    }
    if !any_set {
        return Err(PrimitiveError::Data(
            "is drawn by a skinned node but has no JOINTS_0 and WEIGHTS_0".into(),
        ));
    }
    let first = joints.first().copied().unwrap_or(Mat4::IDENTITY);
    Ok(sums
        .into_iter()
        .zip(totals)
        .map(|(m, total)| {
            if total > 0.0 {
                m * (1.0 / total)
            } else {
                first
            }
        })
        .collect())
}

/// Moves `g`'s vertices by their matrices (see the module header).
fn skin(matrices: &[Mat4], g: &mut LocalGeometry) {
    let linear: Vec<Mat3> = matrices.iter().map(|m| Mat3::from_mat4(*m)).collect();
    let mirrored: Vec<bool> = linear.iter().map(|l| l.determinant() < 0.0).collect();
    for (p, m) in g.positions.iter_mut().zip(matrices) {
        *p = m.transform_point3(*p);
    }
    if let Some(normals) = &mut g.normals {
        for ((n, l), &mirror) in normals.iter_mut().zip(&linear).zip(&mirrored) {
            // The cofactor matrix is det × the inverse transpose, so it is that up to a
            // positive scale once the determinant's sign is taken out; unlike the inverse it
            // stays defined for singular matrices.
            let sign = if mirror { -1.0 } else { 1.0 };
            *n = (sign * (cofactor(l) * *n)).normalize_or_zero();
        }
    }
    let move_tangent = |t: Vec4, l: &Mat3, mirror: bool| {
        let w = if mirror { -t.w } else { t.w };
        (*l * t.truncate()).normalize_or_zero().extend(w)
    };
    if let Some(tangents) = &mut g.tangents {
        for ((t, l), &mirror) in tangents.iter_mut().zip(&linear).zip(&mirrored) {
            *t = move_tangent(*t, l, mirror);
        }
    }
    if let Some(per_corner) = &mut g.generated_tangents {
        for (corners, tri) in per_corner.iter_mut().zip(&g.triangles) {
            for (t, &v) in corners.iter_mut().zip(tri) {
                let v = v as usize;
                if let (Some(l), Some(&mirror)) = (linear.get(v), mirrored.get(v)) {
                    *t = move_tangent(*t, l, mirror);
                }
            }
        }
    }
    for (t, tri) in g.triangles.iter_mut().enumerate() {
        let flips = tri
            .iter()
            .filter(|&&v| mirrored.get(v as usize) == Some(&true))
            .count();
        if flips >= 2 {
            tri.swap(1, 2);
            if let Some(corners) = g.generated_tangents.as_mut().and_then(|c| c.get_mut(t)) {
                corners.swap(1, 2);
            }
        }
    }
}

/// The cofactor matrix of `m` (det(m) × inverse transpose).
fn cofactor(m: &Mat3) -> Mat3 {
    Mat3::from_cols(
        m.y_axis.cross(m.z_axis),
        m.z_axis.cross(m.x_axis),
        m.x_axis.cross(m.y_axis),
    )
}

/// The joint matrices of `skin` given its joints' world transforms (in joint order):
/// joint world × inverse bind matrix (identity where the skin has none, §3.7.3.1).
pub(crate) fn joint_matrices(
    reader: &AccessorReader<'_>,
    skin: &json::Skin,
    joint_worlds: &[Mat4],
) -> Result<Vec<Mat4>, String> {
    let inverse_bind = match skin.inverse_bind_matrices {
        Some(index) => {
            let m = reader
                .mat4(index.value(), Role::InverseBindMatrices)
                .map_err(|e| e.to_string())?;
            if m.len() < skin.joints.len() {
                return Err(format!(
                    "inverseBindMatrices (accessor {}) has {} matrices for {} joints",
                    index.value(),
                    m.len(),
                    skin.joints.len()
                ));
            }
            if !m.iter().all(Mat4::is_finite) {
                return Err("an inverse bind matrix is not finite".into());
            }
            m
        }
        None => vec![Mat4::IDENTITY; skin.joints.len()],
    };
    Ok(joint_worlds
        .iter()
        .zip(inverse_bind)
        .map(|(world, ibm)| *world * ibm)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn quad() -> LocalGeometry {
        LocalGeometry {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: Some(vec![Vec3::Z; 3]),
            texcoords: [None, None],
            colors: None,
            tangents: Some(vec![Vec4::new(1.0, 0.0, 0.0, 1.0); 3]),
            generated_tangents: None,
            triangles: vec![[0, 1, 2]],
            note: None,
        }
    }

    #[test]
    fn skinning_moves_normals_by_the_inverse_transpose() {
        let mut g = quad();
        // x' = x + z: the triangle (in z = 0) does not move, so its normal must not either,
        // though the matrix itself would tilt it to (1, 0, 1).
        let shear = Mat4::from_cols(Vec4::X, Vec4::Y, Vec4::new(1.0, 0.0, 1.0, 0.0), Vec4::W);
        skin(&[shear * Mat4::from_translation(Vec3::Z); 3], &mut g);
        assert_eq!(g.positions[2], Vec3::new(1.0, 1.0, 1.0));
        // The normal stays perpendicular to the skinned triangle.
        let p = &g.positions;
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        for n in g.normals.as_ref().unwrap() {
            assert!((n.dot(face) - 1.0).abs() < 1e-6, "{n} vs {face}");
        }
        assert_eq!(g.triangles, [[0, 1, 2]]);
    }

    #[test]
    fn mirroring_joints_swap_the_winding_and_the_handedness() {
        let mut g = quad();
        let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        skin(&[mirror; 3], &mut g);
        assert_eq!(g.triangles, [[0, 2, 1]]);
        assert_eq!(
            g.tangents.as_ref().unwrap()[0],
            Vec4::new(-1.0, 0.0, 0.0, -1.0)
        );
        // The swapped winding keeps the face normal on the shading normal's side.
        let p = &g.positions;
        let face = (p[2] - p[0]).cross(p[1] - p[0]);
        assert!(face.dot(g.normals.as_ref().unwrap()[0]) > 0.0);
    }
}
