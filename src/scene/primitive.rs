//! One glTF mesh primitive to local-space triangles: attributes, indices and topology.

use glam::{Vec2, Vec3, Vec4};
use gltf::json;
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;

use super::accessor::{AccessorError, AccessorReader, Role};

/// A primitive's triangles in mesh (local) space, as vertex-index triples.
#[derive(Clone, Debug)]
pub(crate) struct LocalGeometry {
    pub positions: Vec<Vec3>,
    /// Present when the primitive has a NORMAL attribute; same length as `positions`.
    pub normals: Option<Vec<Vec3>>,
    /// TEXCOORD_0 and TEXCOORD_1 where present (the sets bounce reads); same length as `positions`.
    pub texcoords: [Option<Vec<Vec2>>; 2],
    /// COLOR_0 as linear RGBA in [0, 1] (alpha 1 for VEC3 data), where present.
    pub colors: Option<Vec<Vec4>>,
    /// TANGENT where present: unit xyz, w = ±1 (the bitangent's sign).
    pub tangents: Option<Vec<Vec4>>,
    /// MikkTSpace tangents per triangle corner, generated when a normal-mapped primitive has
    /// no TANGENT (see `super::tangents`).
    pub generated_tangents: Option<Vec<[Vec4; 3]>>,
    /// Counter-clockwise front faces in local space (glTF 2.0 §3.7.2.1).
    pub triangles: Vec<[u32; 3]>,
    /// Something tolerated while reading, for a warning.
    pub note: Option<String>,
}

/// What reading a primitive gave.
#[derive(Debug)]
pub(crate) enum Outcome {
    Triangles(LocalGeometry),
    /// Not triangle geometry; the string says why (for a warning).
    Skipped(String),
}

/// Why a primitive could not be read; the caller adds the file and the mesh/primitive name.
#[derive(Debug)]
pub(crate) enum PrimitiveError {
    Accessor(AccessorError),
    Data(String),
}

impl From<AccessorError> for PrimitiveError {
    fn from(e: AccessorError) -> Self {
        PrimitiveError::Accessor(e)
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// Reads a primitive's POSITION, its optional NORMAL, TEXCOORD_0/1, COLOR_0 and TANGENT, and
/// its optional indices, and assembles triangles.
pub(crate) fn read(
    reader: &AccessorReader<'_>,
    primitive: &json::mesh::Primitive,
) -> Result<Outcome, PrimitiveError> {
    let Checked::Valid(mode) = primitive.mode else {
        return Err(PrimitiveError::Data("has an invalid mode".into()));
    };
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(Outcome::Skipped(format!(
            "mode {} is not triangles; skipped",
            mode_name(mode)
        )));
    }
    let attribute = |s: Semantic| {
        primitive
            .attributes
            .get(&Checked::Valid(s))
            .map(|i| i.value())
    };
    // glTF 2.0 §3.7.2.1: without POSITION, client implementations should skip the primitive.
    let Some(position_index) = attribute(Semantic::Positions) else {
        return Ok(Outcome::Skipped(
            "has no POSITION attribute; skipped".into(),
        ));
    };

    let positions = reader.vec3(position_index, Role::Position)?;
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(PrimitiveError::Data(format!(
            "POSITION (accessor {position_index}) element {i} is {p}, not finite"
        )));
    }
    let count = positions.len();
    let normals = match attribute(Semantic::Normals) {
        Some(index) => Some(matching(
            "NORMAL",
            index,
            count,
            reader.vec3(index, Role::Normal)?,
        )?),
        None => None,
    };
    let mut texcoords = [None, None];
    for (set, slot) in texcoords.iter_mut().enumerate() {
        if let Some(index) = attribute(Semantic::TexCoords(set as u32)) {
            let name = if set == 0 { "TEXCOORD_0" } else { "TEXCOORD_1" };
            let uvs = reader.vec2(index, Role::Texcoord(set as u8))?;
            finite(name, index, uvs.iter().map(|v| v.is_finite()))?;
            *slot = Some(matching(name, index, count, uvs)?);
        }
    }
    let colors = match attribute(Semantic::Colors(0)) {
        Some(index) => {
            let colors = reader.color(index)?;
            finite("COLOR_0", index, colors.iter().map(|c| c.is_finite()))?;
            // Float colours are specified in [0, 1]; the device stores them as unorm16.
            let colors = colors
                .into_iter()
                .map(|c| c.clamp(Vec4::ZERO, Vec4::ONE))
                .collect();
            Some(matching("COLOR_0", index, count, colors)?)
        }
        None => None,
    };
    let tangents = match attribute(Semantic::Tangents) {
        Some(index) => {
            let tangents = reader.vec4(index, Role::Tangent)?;
            finite("TANGENT", index, tangents.iter().map(|t| t.is_finite()))?;
            // w is specified as ±1; the sign is all that matters.
            let tangents = tangents
                .into_iter()
                .map(|t| {
                    let w = if t.w < 0.0 { -1.0 } else { 1.0 };
                    t.truncate().normalize_or_zero().extend(w)
                })
                .collect();
            Some(matching("TANGENT", index, count, tangents)?)
        }
        None => None,
    };

    let vertex_count = count;
    if u32::try_from(vertex_count).is_err() {
        return Err(PrimitiveError::Data(format!(
            "has {vertex_count} vertices, more than 32-bit indices address"
        )));
    }
    let indices = match primitive.indices {
        Some(index) => {
            let index = index.value();
            let indices = reader.indices(index)?;
            if let Some((at, bad)) = indices
                .iter()
                .enumerate()
                .find(|(_, &v)| v as usize >= vertex_count)
            {
                return Err(PrimitiveError::Data(format!(
                    "index {bad} at position {at} of accessor {index} is out of range of the {vertex_count} vertices"
                )));
            }
            indices
        }
        // Fits: vertex_count was checked against u32 above.
        None => (0..vertex_count as u32).collect(),
    };

    let triangles = assemble(mode, &indices);
    // The validator only warns about a list that is not a whole number of triangles
    // (MESH_PRIMITIVE_INCOMPATIBLE_MODE); the complete ones still render.
    let leftover = match mode {
        Mode::Triangles => indices.len() % 3,
        _ => 0,
    };
    let note = (leftover > 0).then(|| {
        format!(
            "TRIANGLES primitive has {} vertices (or indices), not a multiple of 3; the last {leftover} ignored",
            indices.len()
        )
    });
    Ok(Outcome::Triangles(LocalGeometry {
        positions,
        normals,
        texcoords,
        colors,
        tangents,
        generated_tangents: None,
        triangles,
        note,
    }))
}

/// `values` when it has one element per vertex, else an error naming the attribute.
fn matching<T>(
    name: &str,
    index: usize,
    vertex_count: usize,
    values: Vec<T>,
) -> Result<Vec<T>, PrimitiveError> {
    if values.len() != vertex_count {
        return Err(PrimitiveError::Data(format!(
            "{name} (accessor {index}) has {} elements but POSITION has {vertex_count}",
            values.len()
        )));
    }
    Ok(values)
}

/// An error naming the first element of attribute `name` that is not finite.
fn finite(
    name: &str,
    index: usize,
    mut is_finite: impl Iterator<Item = bool>,
) -> Result<(), PrimitiveError> {
    match is_finite.position(|ok| !ok) {
        Some(i) => Err(PrimitiveError::Data(format!(
            "{name} (accessor {index}) element {i} is not finite"
        ))),
        None => Ok(()),
    }
}

/// Vertex triples for each topology, as glTF 2.0 §3.7.2.1 defines them for triangle `i`:
/// list {v3i, v3i+1, v3i+2}; strip {vi, vi+(1+i%2), vi+(2-i%2)}; fan {vi+1, vi+2, v0}.
/// An incomplete trailing list triangle is dropped.
fn assemble(mode: Mode, v: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => v
            .windows(3)
            .enumerate()
            .filter_map(|(i, w)| match *w {
                [a, b, c] if i % 2 == 0 => Some([a, b, c]),
                [a, b, c] => Some([a, c, b]),
                _ => None,
            })
            .collect(),
        Mode::TriangleFan => match v.split_first() {
            Some((&first, rest)) => rest
                .windows(2)
                .filter_map(|w| match *w {
                    [b, c] => Some([b, c, first]),
                    _ => None,
                })
                .collect(),
            None => Vec::new(),
        },
        _ => v
            .chunks_exact(3)
            .filter_map(|t| match *t {
                [a, b, c] => Some([a, b, c]),
                _ => None,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_and_fan_follow_the_spec_formulas() {
        let v = [10, 11, 12, 13, 14];
        // Strip: i=0 {v0,v1,v2}; i=1 {v1,v3,v2}; i=2 {v2,v3,v4}.
        assert_eq!(
            assemble(Mode::TriangleStrip, &v),
            vec![[10, 11, 12], [11, 13, 12], [12, 13, 14]]
        );
        // Fan: {v1,v2,v0}, {v2,v3,v0}, {v3,v4,v0}.
        assert_eq!(
            assemble(Mode::TriangleFan, &v),
            vec![[11, 12, 10], [12, 13, 10], [13, 14, 10]]
        );
        assert!(assemble(Mode::TriangleStrip, &v[..2]).is_empty());
        assert!(assemble(Mode::TriangleFan, &[]).is_empty());
    }

    #[test]
    fn triangle_lists_drop_an_incomplete_tail() {
        assert_eq!(
            assemble(Mode::Triangles, &[0, 1, 2, 2, 1, 3]),
            vec![[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(assemble(Mode::Triangles, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
    }
}
