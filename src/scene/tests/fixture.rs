//! What the loader's unit tests share: the glTF writer (`harness::gltf_doc`, which the suite
//! uses too), error chains as the CLI prints them, and a unit cube.

use glam::Vec3;

pub use crate::harness::gltf_doc::{
    base64, glb, write, write_file, write_value, Container, Doc, FLOAT, UNSIGNED_BYTE,
    UNSIGNED_INT, UNSIGNED_SHORT,
};

/// The error and its causes, outermost first (what `{:#}` and the CLI print, joined).
pub fn chain(error: &dyn std::error::Error) -> Vec<String> {
    let mut texts = vec![error.to_string()];
    let mut cause = error.source();
    while let Some(c) = cause {
        texts.push(c.to_string());
        cause = c.source();
    }
    texts
}

/// The one-line message of an error with its causes, as the CLI prints it.
pub fn message(error: &dyn std::error::Error) -> String {
    chain(error).join(": ")
}

pub use crate::harness::temp_dir;

/// A unit cube centred on the origin: 24 vertices (4 per face, with the face normal) and
/// 12 counter-clockwise triangles seen from outside.
pub fn cube() -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    // (normal, u, v) with u × v = normal, so (v1 - v0) × (v2 - v0) points outwards.
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ];
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut indices = Vec::new();
    for (n, u, v) in faces {
        let base = positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            positions.push(0.5 * (n + su * u + sv * v));
            normals.push(n);
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (positions, normals, indices)
}

/// A document holding the cube with normals and indices of `component` (or none);
/// returns the primitive's JSON attributes+indices members.
pub fn cube_doc(doc: &mut Doc, component: Option<u32>) -> String {
    let (positions, normals, indices) = cube();
    let (positions, normals) = match component {
        Some(_) => (positions, normals),
        None => (
            indices.iter().map(|&i| positions[i as usize]).collect(),
            indices.iter().map(|&i| normals[i as usize]).collect(),
        ),
    };
    let p = doc.vec3(&positions);
    let n = doc.vec3(&normals);
    let indices = match component {
        Some(c) => format!(r#","indices":{}"#, doc.indices(&indices, c)),
        None => String::new(),
    };
    format!(r#""attributes":{{"POSITION":{p},"NORMAL":{n}}}{indices}"#)
}
