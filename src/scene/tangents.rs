//! MikkTSpace tangents for normal-mapped primitives that have no TANGENT attribute: glTF 2.0
//! §3.7.2.1 asks for "default MikkTSpace algorithms with the specified vertex positions,
//! normals, and texture coordinates associated with the normal texture". The algorithm itself
//! (Mikkelsen 2008, "Simulation of wrinkled surfaces revisited") comes from `bevy_mikktspace`,
//! which reproduces the reference implementation that normal-map bakers use.
//!
//! Bakers run MikkTSpace with v pointing up the image; glTF's v points down (§3.7.2.1: UV
//! (0, 0) is the top-left corner) while its normal maps keep "+Y is up" (§3.9.3). So the
//! algorithm is fed v' = 1 - v: the tangent (along +u) is unchanged and the bitangent points
//! up the image, as in TANGENT data exported from those tools.

use bevy_mikktspace::{generate_tangents, Geometry, TangentSpace};
use glam::{Vec2, Vec3, Vec4};

use super::primitive::LocalGeometry;

/// One primitive's triangles as MikkTSpace reads them, and the tangents it writes back.
struct Faces<'a> {
    geometry: &'a LocalGeometry,
    texcoords: &'a [Vec2],
    tangents: Vec<[Vec4; 3]>,
}

impl Faces<'_> {
    fn vertex(&self, face: usize, corner: usize) -> usize {
        self.geometry
            .triangles
            .get(face)
            .and_then(|t| t.get(corner))
            .map_or(0, |&i| i as usize)
    }

    fn face_normal(&self, face: usize) -> Vec3 {
        let p = |corner| self.position(face, corner).into();
        let (a, b, c): (Vec3, Vec3, Vec3) = (p(0), p(1), p(2));
        (b - a).cross(c - a).normalize_or(Vec3::Z)
    }
}

impl Geometry for Faces<'_> {
    fn num_faces(&self) -> usize {
        self.geometry.triangles.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        let v = self.vertex(face, vert);
        self.geometry
            .positions
            .get(v)
            .copied()
            .unwrap_or_default()
            .to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        // Without NORMAL (or where it vanishes) the surface is flat-shaded (§3.7.2.1).
        let v = self.vertex(face, vert);
        let given = self
            .geometry
            .normals
            .as_ref()
            .and_then(|n| n.get(v))
            .map(|n| n.normalize_or_zero())
            .filter(|n| *n != Vec3::ZERO);
        given.unwrap_or_else(|| self.face_normal(face)).to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let v = self.vertex(face, vert);
        let uv = self.texcoords.get(v).copied().unwrap_or_default();
        [uv.x, 1.0 - uv.y]
    }

    fn set_tangent(&mut self, tangent: Option<TangentSpace>, face: usize, vert: usize) {
        // A corner MikkTSpace could not give a frame (an isolated degenerate triangle) gets a
        // zero tangent, which the kernel reads as "no normal mapping here".
        let value = tangent.map_or(Vec4::ZERO, |t| Vec4::from_array(t.tangent_encoded()));
        if let Some(slot) = self
            .tangents
            .get_mut(face)
            .and_then(|corners| corners.get_mut(vert))
        {
            *slot = value;
        }
    }
}

/// MikkTSpace tangents of `geometry` for the UV set `texcoords` (one per vertex), per triangle
/// corner: xyz unit, w = ±1 with bitangent = cross(normal, tangent) * w.
pub(crate) fn generate(geometry: &LocalGeometry, texcoords: &[Vec2]) -> Vec<[Vec4; 3]> {
    let mut faces = Faces {
        geometry,
        texcoords,
        tangents: vec![[Vec4::ZERO; 3]; geometry.triangles.len()],
    };
    // The error type is uninhabited: generation cannot fail.
    let _ = generate_tangents(&mut faces);
    faces.tangents
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(uvs: [Vec2; 4]) -> (LocalGeometry, Vec<Vec2>) {
        let geometry = LocalGeometry {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            normals: Some(vec![Vec3::Z; 4]),
            texcoords: [None, None],
            colors: None,
            tangents: None,
            generated_tangents: None,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            note: None,
        };
        (geometry, uvs.to_vec())
    }

    fn assert_close(a: Vec4, b: Vec4) {
        assert!((a - b).abs().max_element() < 1e-5, "{a} vs {b}");
    }

    #[test]
    fn a_quad_gets_the_uv_gradient_as_tangent() {
        // The image upright on the quad: u grows with +x, glTF's v with -y (v = 1 - y). The
        // tangent follows +u (+x); the bitangent points up the image (+y) = cross(n, t), so
        // w = +1.
        let (geometry, uvs) = quad([
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]);
        for corner in generate(&geometry, &uvs).iter().flatten() {
            assert_close(*corner, Vec4::new(1.0, 0.0, 0.0, 1.0));
        }
    }

    #[test]
    fn mirrored_and_rotated_uvs_flip_and_turn_the_frame() {
        // Mirrored left-right: u along -x, so tangent -x; the image's up is still +y, which
        // is cross(z, -x) * (-1).
        let (geometry, uvs) = quad([
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
        ]);
        for corner in generate(&geometry, &uvs).iter().flatten() {
            assert_close(*corner, Vec4::new(-1.0, 0.0, 0.0, -1.0));
        }
        // Turned a quarter: u along +y (tangent +y) and glTF's v along +x, so the image's up
        // is -x = cross(z, y) * (+1).
        let (geometry, uvs) = quad([
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
        ]);
        for corner in generate(&geometry, &uvs).iter().flatten() {
            assert_close(*corner, Vec4::new(0.0, 1.0, 0.0, 1.0));
        }
    }
}
