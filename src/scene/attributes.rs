//! Per-triangle vertex attributes beyond position and normal: UV sets, vertex colours and
//! tangents. An attribute is stored for every triangle as soon as one primitive has it, with
//! its default for the others, and not at all when none has it.

use glam::{Vec2, Vec4};

/// What a triangle corner has where its primitive lacks an attribute.
pub const DEFAULT_TEXCOORD: Vec2 = Vec2::ZERO;
/// COLOR_0 multiplies the base colour: white leaves it as is.
pub const DEFAULT_COLOR: Vec4 = Vec4::ONE;
/// A zero tangent means "no tangent frame": the kernel does not apply normal maps there.
pub const DEFAULT_TANGENT: Vec4 = Vec4::ZERO;

/// The attributes, in the order of `Scene::positions` (three corners per triangle).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleAttributes {
    /// TEXCOORD_0 and TEXCOORD_1.
    pub texcoords: [Option<Vec<[Vec2; 3]>>; 2],
    /// COLOR_0, linear RGBA in [0, 1].
    pub colors: Option<Vec<[Vec4; 3]>>,
    /// World-space unit tangents, w = ±1: bitangent = cross(normal, tangent) * w.
    pub tangents: Option<Vec<[Vec4; 3]>>,
}

/// Appends one triangle's `value` (or `default` when the primitive lacks the attribute) to
/// `column`, which holds `triangles` entries so far; the column appears with defaults for
/// all earlier triangles when the first value arrives.
pub(crate) fn push<T: Copy>(
    column: &mut Option<Vec<[T; 3]>>,
    triangles: usize,
    value: Option<[T; 3]>,
    default: T,
) {
    match (column.as_mut(), value) {
        (Some(values), value) => values.push(value.unwrap_or([default; 3])),
        (None, Some(value)) => {
            let mut values = vec![[default; 3]; triangles];
            values.push(value);
            *column = Some(values);
        }
        (None, None) => {}
    }
}

impl TriangleAttributes {
    /// Which attributes the scene has, for messages: e.g. "TEXCOORD_0, COLOR_0".
    pub fn present(&self) -> Vec<&'static str> {
        let mut names = Vec::new();
        if self.texcoords[0].is_some() {
            names.push("TEXCOORD_0");
        }
        if self.texcoords[1].is_some() {
            names.push("TEXCOORD_1");
        }
        if self.colors.is_some() {
            names.push("COLOR_0");
        }
        if self.tangents.is_some() {
            names.push("TANGENT");
        }
        names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_appears_with_defaults_and_then_grows() {
        let mut column: Option<Vec<[u8; 3]>> = None;
        push(&mut column, 0, None, 9);
        assert!(column.is_none());
        push(&mut column, 2, Some([1, 2, 3]), 9);
        assert_eq!(column.as_deref(), Some(&[[9; 3], [9; 3], [1, 2, 3]][..]));
        push(&mut column, 3, None, 9);
        assert_eq!(column.map(|c| c.len()), Some(4));
    }
}
