//! KHR_lights_punctual lights to world-space [`PunctualLight`]s: defaults, range checks, placement.
//!
//! Follows the KHR_lights_punctual extension specification (glTF 2.0): lights live in the root
//! `extensions.KHR_lights_punctual.lights` array, nodes attach them by index, and a light sits
//! at its node's origin shining down the node's local -Z axis.

use glam::{Mat4, Vec3};
use gltf::json;
use gltf::json::extensions::scene::khr_lights_punctual::{Light, Type};
use gltf::json::validation::Checked;

use super::{LightKind, PunctualLight};

/// The lights defined by the document (empty without the extension).
pub(crate) fn defined(root: &json::Root) -> &[Light] {
    root.extensions
        .as_ref()
        .and_then(|e| e.khr_lights_punctual.as_ref())
        .map_or(&[], |l| l.lights.as_slice())
}

/// The light index a node references, if any.
pub(crate) fn referenced(node: &json::Node) -> Option<usize> {
    node.extensions
        .as_ref()
        .and_then(|e| e.khr_lights_punctual.as_ref())
        .map(|l| l.light.value())
}

/// "light 'name'" when the light has a name, else "light index".
fn light_label(index: usize, light: &Light) -> String {
    match &light.name {
        Some(name) => format!("light {index} '{name}'"),
        None => format!("light {index}"),
    }
}

/// Converts light `index` seen through a node with world matrix `world` (finite: the caller
/// checks). `ordinal` is the position the light will have in `Scene::lights` (for its fallback
/// name). Returns the light and, where part of it was ignored, a warning. Errors are causes;
/// the caller names the file and node.
pub(crate) fn convert(
    root: &json::Root,
    index: usize,
    node_name: Option<&str>,
    world: Mat4,
    ordinal: usize,
) -> Result<(PunctualLight, Option<String>), String> {
    let lights = defined(root);
    let light = lights.get(index).ok_or_else(|| {
        format!(
            "KHR_lights_punctual light {index} does not exist (the file defines {})",
            lights.len()
        )
    })?;
    let label = light_label(index, light);
    let color = Vec3::from_array(light.color);
    // The extension's schema: each color component in [0, 1] ("linear RGB"), intensity >= 0.
    // Components above 1 are harmless for rendering (they only scale the light), so only
    // negative and non-finite values are refused.
    if !(color.is_finite() && color.min_element() >= 0.0) {
        return Err(format!(
            "{label}: color {color} must be finite and not negative"
        ));
    }
    let intensity = light.intensity;
    if !(intensity >= 0.0 && intensity.is_finite()) {
        return Err(format!(
            "{label}: intensity {intensity} must be finite and not negative"
        ));
    }
    // Schema: range is exclusiveMinimum 0; absent means infinite.
    if let Some(range) = light.range {
        if !(range > 0.0 && range.is_finite()) {
            return Err(format!(
                "{label}: range {range} must be finite and greater than 0"
            ));
        }
    }
    let mut warning = None;
    let (kind, range) = match light.type_ {
        Checked::Valid(Type::Point) => (LightKind::Point, light.range),
        Checked::Valid(Type::Spot) => {
            let spot = light
                .spot
                .as_ref()
                .ok_or_else(|| format!("{label}: a spot light needs a 'spot' object"))?;
            let (inner, outer) = (spot.inner_cone_angle, spot.outer_cone_angle);
            // Spec: 0 <= innerConeAngle < outerConeAngle <= PI/2 (written so NaN fails).
            if !(inner >= 0.0 && inner < outer && outer <= std::f32::consts::FRAC_PI_2) {
                return Err(format!(
                    "{label}: cone angles inner {inner}, outer {outer} must satisfy \
                     0 <= inner < outer <= pi/2"
                ));
            }
            let kind = LightKind::Spot {
                inner_cone: inner,
                outer_cone: outer,
            };
            (kind, light.range)
        }
        Checked::Valid(Type::Directional) => {
            // Spec: range is "supported only for point and spot lights".
            if light.range.is_some() {
                warning = Some(format!("{label}: range is ignored for a directional light"));
            }
            (LightKind::Directional, None)
        }
        Checked::Invalid => return Err(format!("{label}: unknown light type")),
    };
    // Spec: the light shines down the node's local -Z; position is the node's world origin.
    // Scale only matters through its effect on orientation, so the transformed axis is
    // normalised. glTF node matrices are affine, so the origin is the translation column.
    let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let direction = if direction != Vec3::ZERO {
        direction
    } else if kind == LightKind::Point {
        // A point light has no direction, so a node that collapses its -Z axis (a zero
        // scale, often used to hide things) is still valid; any unit vector serves.
        Vec3::NEG_Z
    } else {
        return Err(format!(
            "{label}: its node's world transform collapses the light direction (local -Z)"
        ));
    };
    let name = light
        .name
        .as_deref()
        .or(node_name)
        .map_or_else(|| format!("light {ordinal}"), str::to_string);
    Ok((
        PunctualLight {
            name,
            kind,
            position: world.w_axis.truncate(),
            direction,
            color,
            intensity,
            range,
        },
        warning,
    ))
}
