//! glTF cameras (perspective and orthographic) to bounce camera instances, and choosing one
//! by index or name.

use glam::Mat4;
use gltf::json;
use gltf::json::validation::Checked;

use super::error::SceneError;
use super::{CameraInstance, Projection, Scene};

/// Converts camera `index` seen through a node with world matrix `world`.
/// `ordinal` is the position the camera will have in `Scene::cameras` (for its fallback name).
/// Errors are causes; the caller names the file and node.
pub(crate) fn convert(
    root: &json::Root,
    index: usize,
    node_name: Option<&str>,
    world: Mat4,
    ordinal: usize,
) -> Result<CameraInstance, String> {
    let camera = root
        .cameras
        .get(index)
        .ok_or_else(|| format!("camera {index} does not exist"))?;
    let name = camera
        .name
        .as_deref()
        .or(node_name)
        .map_or_else(|| format!("camera {ordinal}"), str::to_string);
    let (projection, aspect_ratio, znear) =
        match (&camera.type_, &camera.perspective, &camera.orthographic) {
            (Checked::Valid(json::camera::Type::Perspective), Some(p), _) => {
                perspective(p).map_err(|e| format!("camera {index} '{name}': {e}"))?
            }
            (Checked::Valid(json::camera::Type::Orthographic), _, Some(o)) => {
                orthographic(o).map_err(|e| format!("camera {index} '{name}': {e}"))?
            }
            (Checked::Valid(json::camera::Type::Perspective), None, _) => {
                return Err(format!(
                    "camera {index} '{name}' has no valid perspective projection"
                ))
            }
            (Checked::Valid(json::camera::Type::Orthographic), _, None) => {
                return Err(format!(
                    "camera {index} '{name}' has no valid orthographic projection"
                ))
            }
            _ => {
                return Err(format!(
                    "camera {index} '{name}' is neither perspective nor orthographic"
                ))
            }
        };
    // The renderer orthonormalises the frame; a singular one has no viewing direction at all.
    let det = world.determinant();
    if !world.is_finite() || det == 0.0 || !det.is_finite() {
        return Err(format!(
            "camera {index} '{name}': its node's world matrix is singular or not finite"
        ));
    }
    Ok(CameraInstance {
        name,
        world_from_camera: world,
        projection,
        aspect_ratio,
        znear,
    })
}

/// glTF 2.0 §3.10.3: yfov in radians, znear > 0, aspectRatio > 0 when present.
fn perspective(p: &json::camera::Perspective) -> Result<(Projection, Option<f32>, f32), String> {
    let yfov = p.yfov;
    if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
        return Err(format!("yfov {yfov} is not in (0, pi)"));
    }
    let znear = p.znear;
    if !(znear > 0.0 && znear.is_finite()) {
        return Err(format!("znear {znear} is not positive"));
    }
    if let Some(aspect) = p.aspect_ratio {
        if !(aspect > 0.0 && aspect.is_finite()) {
            return Err(format!("aspectRatio {aspect} is not positive"));
        }
    }
    Ok((Projection::Perspective { yfov }, p.aspect_ratio, znear))
}

/// glTF 2.0 §3.10.2: xmag and ymag must not be zero (and should not be negative: a negative one
/// would mirror the image, so its magnitude is used), znear >= 0 and zfar > znear.
fn orthographic(o: &json::camera::Orthographic) -> Result<(Projection, Option<f32>, f32), String> {
    for (what, value) in [("xmag", o.xmag), ("ymag", o.ymag)] {
        if !(value != 0.0 && value.is_finite()) {
            return Err(format!("{what} {value} is not a non-zero number"));
        }
    }
    let znear = o.znear;
    if !(znear >= 0.0 && znear.is_finite()) {
        return Err(format!("znear {znear} is negative"));
    }
    // zfar is NaN-checked by the comparison failing either way.
    if o.zfar.is_nan() || o.zfar <= znear {
        return Err(format!("zfar {} is not beyond znear {znear}", o.zfar));
    }
    let (xmag, ymag) = (o.xmag.abs(), o.ymag.abs());
    Ok((
        Projection::Orthographic { xmag, ymag },
        Some(xmag / ymag),
        znear,
    ))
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
                {"type":"orthographic","name":"top","orthographic":{"xmag":2,"ymag":-1,"znear":0,"zfar":1}},
                {"type":"perspective","name":"cam","perspective":{"yfov":1.0,"znear":0.01}}]"#,
        );
        let world = Mat4::from_translation(glam::Vec3::new(1.0, 2.0, 3.0));
        let c = convert(&r, 0, Some("node"), world, 4).unwrap();
        assert_eq!(c.name, "node");
        assert_eq!(c.world_from_camera, world);
        assert_eq!(c.projection, Projection::Perspective { yfov: 0.5 });
        assert_eq!((c.aspect_ratio, c.znear), (Some(1.5), 0.1));
        let c = convert(&r, 0, None, world, 4).unwrap();
        assert_eq!(c.name, "camera 4");
        let c = convert(&r, 2, Some("node"), world, 0).unwrap();
        assert_eq!((c.name.as_str(), c.aspect_ratio), ("cam", None));
        // Orthographic: the magnitudes, and their ratio as the aspect ratio.
        let c = convert(&r, 1, None, world, 0).unwrap();
        assert_eq!(c.name, "top");
        assert_eq!(
            c.projection,
            Projection::Orthographic {
                xmag: 2.0,
                ymag: 1.0
            }
        );
        assert_eq!((c.aspect_ratio, c.znear), (Some(2.0), 0.0));
    }

    #[test]
    fn bad_orthographic_projections_are_errors() {
        let r = root(
            r#"[{"type":"orthographic","orthographic":{"xmag":0,"ymag":1,"znear":0,"zfar":1}},
                {"type":"orthographic","orthographic":{"xmag":1,"ymag":1,"znear":-1,"zfar":1}},
                {"type":"orthographic","orthographic":{"xmag":1,"ymag":1,"znear":2,"zfar":1}},
                {"type":"orthographic"}]"#,
        );
        let cause = |i| cause_with(&r, i, Mat4::IDENTITY);
        assert!(cause(0).contains("xmag 0"), "{}", cause(0));
        assert!(cause(1).contains("znear"), "{}", cause(1));
        assert!(cause(2).contains("zfar"), "{}", cause(2));
        assert!(cause(3).contains("orthographic projection"), "{}", cause(3));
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
