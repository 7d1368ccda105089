//! glTF cameras to bounce camera instances, and choosing one by index or name.

use glam::Mat4;
use gltf::json;
use gltf::json::validation::Checked;

use super::error::SceneError;
use super::{CameraInstance, Scene};

/// The outcome of converting the camera attached to a node.
pub(crate) enum Converted {
    Perspective(CameraInstance),
    /// Not a perspective camera; the string says why it was skipped.
    Skipped(String),
}

/// Converts camera `index` seen through a node with world matrix `world`.
/// `ordinal` is the position the camera will have in `Scene::cameras` (for its fallback name).
/// Errors are causes; the caller names the file and node.
pub(crate) fn convert(
    root: &json::Root,
    index: usize,
    node_name: Option<&str>,
    world: Mat4,
    ordinal: usize,
) -> Result<Converted, String> {
    let camera = root
        .cameras
        .get(index)
        .ok_or_else(|| format!("camera {index} does not exist"))?;
    let name = camera
        .name
        .as_deref()
        .or(node_name)
        .map_or_else(|| format!("camera {ordinal}"), str::to_string);
    let perspective = match (&camera.type_, &camera.perspective) {
        (Checked::Valid(json::camera::Type::Perspective), Some(p)) => p,
        (Checked::Valid(json::camera::Type::Orthographic), _) => {
            return Ok(Converted::Skipped(format!(
                "camera {index} '{name}' is orthographic, which bounce does not render; skipped"
            )))
        }
        _ => {
            return Err(format!(
                "camera {index} '{name}' has no valid perspective projection"
            ))
        }
    };
    // glTF 2.0 §3.10.3 (perspective): yfov in radians, znear > 0, aspectRatio > 0 when present.
    let yfov = perspective.yfov;
    if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
        return Err(format!(
            "camera {index} '{name}': yfov {yfov} is not in (0, pi)"
        ));
    }
    let znear = perspective.znear;
    if !(znear > 0.0 && znear.is_finite()) {
        return Err(format!(
            "camera {index} '{name}': znear {znear} is not positive"
        ));
    }
    if let Some(aspect) = perspective.aspect_ratio {
        if !(aspect > 0.0 && aspect.is_finite()) {
            return Err(format!(
                "camera {index} '{name}': aspectRatio {aspect} is not positive"
            ));
        }
    }
    // The renderer orthonormalises the frame; a singular one has no viewing direction at all.
    let det = world.determinant();
    if !world.is_finite() || det == 0.0 || !det.is_finite() {
        return Err(format!(
            "camera {index} '{name}': its node's world matrix is singular or not finite"
        ));
    }
    Ok(Converted::Perspective(CameraInstance {
        name,
        world_from_camera: world,
        yfov,
        aspect_ratio: perspective.aspect_ratio,
        znear,
    }))
}

impl Scene {
    /// `None` selects the first camera in node order, or `Ok(None)` when there is none
    /// (the renderer then frames the bounds). `Some(s)` selects index `s` when it parses as a
    /// `usize`, otherwise the first camera named `s`. No match is an error listing the cameras.
    pub fn select_camera(
        &self,
        selector: Option<&str>,
    ) -> Result<Option<&CameraInstance>, SceneError> {
        let Some(selector) = selector else {
            return Ok(self.cameras.first());
        };
        let found = match selector.parse::<usize>() {
            Ok(index) => self.cameras.get(index),
            Err(_) => self.cameras.iter().find(|c| c.name == selector),
        };
        found.map(Some).ok_or_else(|| SceneError::NoSuchCamera {
            selector: selector.to_string(),
            available: self
                .cameras
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{i} '{}'", c.name))
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root(cameras: &str) -> json::Root {
        let text = format!(r#"{{"asset":{{"version":"2.0"}},"cameras":{cameras}}}"#);
        json::deserialize::from_str(&text).unwrap()
    }

    #[test]
    fn perspective_orthographic_and_names() {
        let r = root(
            r#"[{"type":"perspective","perspective":{"yfov":0.5,"znear":0.1,"aspectRatio":1.5}},
                {"type":"orthographic","name":"top","orthographic":{"xmag":1,"ymag":1,"znear":0,"zfar":1}},
                {"type":"perspective","name":"cam","perspective":{"yfov":1.0,"znear":0.01}}]"#,
        );
        let world = Mat4::from_translation(glam::Vec3::new(1.0, 2.0, 3.0));
        let Ok(Converted::Perspective(c)) = convert(&r, 0, Some("node"), world, 4) else {
            panic!("camera 0 should convert");
        };
        assert_eq!(c.name, "node");
        assert_eq!(c.world_from_camera, world);
        assert_eq!((c.yfov, c.aspect_ratio, c.znear), (0.5, Some(1.5), 0.1));
        let Ok(Converted::Perspective(c)) = convert(&r, 0, None, world, 4) else {
            panic!("camera 0 should convert");
        };
        assert_eq!(c.name, "camera 4");
        let Ok(Converted::Perspective(c)) = convert(&r, 2, Some("node"), world, 0) else {
            panic!("camera 2 should convert");
        };
        assert_eq!((c.name.as_str(), c.aspect_ratio), ("cam", None));
        match convert(&r, 1, None, world, 0) {
            Ok(Converted::Skipped(why)) => assert!(why.contains("orthographic"), "{why}"),
            _ => panic!("orthographic camera should be skipped"),
        }
    }

    fn cause_with(r: &json::Root, i: usize, world: Mat4) -> String {
        match convert(r, i, None, world, 0) {
            Err(cause) => cause,
            Ok(_) => panic!("camera {i} should be rejected"),
        }
    }

    #[test]
    fn bad_projections_are_errors() {
        let r = root(
            r#"[{"type":"perspective","perspective":{"yfov":4.0,"znear":0.1}},
                {"type":"perspective","perspective":{"yfov":1.0,"znear":0}},
                {"type":"perspective","perspective":{"yfov":1.0,"znear":1,"aspectRatio":-1}},
                {"type":"perspective","perspective":{"yfov":1.0,"znear":1}}]"#,
        );
        let cause = |i| cause_with(&r, i, Mat4::IDENTITY);
        assert!(cause(0).contains("yfov"));
        assert!(cause(1).contains("znear"));
        assert!(cause(2).contains("aspectRatio"));
        assert!(convert(&r, 3, None, Mat4::IDENTITY, 0).is_ok());
        let singular = Mat4::from_scale(glam::Vec3::new(1.0, 0.0, 1.0));
        assert!(cause_with(&r, 3, singular).contains("singular"));
    }
}
