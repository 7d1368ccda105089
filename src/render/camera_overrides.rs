//! What a user changes about the camera: a placement (from, at, up), the field of view, and a
//! thin lens for depth of field (aperture radius, focus distance; glTF has no lens). One value
//! of settings, written to checkpoints as one header line and read back from it, so `resume`
//! renders through the same camera.

use glam::Vec3;

use super::camera::{Camera, AUTO_YFOV};
use crate::scene::Projection;

/// Overrides that cannot be applied to the camera they are given, or that contradict each
/// other. The messages name the settings; a front end adds the names of its own options.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("a field of view applies to a perspective camera, but this camera is orthographic")]
    FovOnOrthographic,
    #[error("a focus distance needs a lens: the aperture radius must be positive")]
    FocusWithoutLens,
    #[error("a lens needs a perspective camera; this one is orthographic")]
    LensOnOrthographic,
    #[error("a lens needs a focus distance, or a point to look at and focus on")]
    LensWithoutFocus,
    #[error("the focus distance {0} is not in front of the camera")]
    FocusBehind(f32),
    #[error("the camera's position and the point it looks at are the same point (or too far apart to compute)")]
    SamePoint,
    #[error("the up direction is the zero vector; give a direction")]
    ZeroUp,
    #[error("the up direction is parallel to the view direction; give another up direction")]
    UpAlongView,
}

/// A camera placed by the user: at `from`, looking at `at`, with `up` as the up hint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookAt {
    pub from: Vec3,
    pub at: Vec3,
    pub up: Vec3,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraOverrides {
    /// Replaces the scene's camera (or the automatic one).
    pub look: Option<LookAt>,
    /// Vertical field of view in radians, for a perspective camera.
    pub yfov: Option<f32>,
    /// Radius of the thin lens in scene units; 0 is a pinhole (everything in focus).
    pub aperture: f32,
    /// Distance along the view direction that is in focus; `None`: the distance to `look.at`.
    pub focus_distance: Option<f32>,
}

impl CameraOverrides {
    /// The camera `base` (the scene's or the automatic one) with these overrides applied.
    pub fn apply(&self, base: Camera) -> Result<Camera, CameraError> {
        let mut camera = base;
        if let Some(look) = self.look {
            camera = look_at(look)?;
        }
        if let Some(yfov) = self.yfov {
            match camera.projection {
                Projection::Perspective { .. } => {
                    camera.projection = Projection::Perspective { yfov };
                }
                Projection::Orthographic { .. } => return Err(CameraError::FovOnOrthographic),
            }
        }
        if self.focus_distance.is_some() && self.aperture <= 0.0 {
            return Err(CameraError::FocusWithoutLens);
        }
        if self.aperture > 0.0 {
            if matches!(camera.projection, Projection::Orthographic { .. }) {
                return Err(CameraError::LensOnOrthographic);
            }
            let focus = match (self.focus_distance, self.look) {
                (Some(d), _) => d,
                (None, Some(look)) => (look.at - look.from).dot(camera.forward),
                (None, None) => return Err(CameraError::LensWithoutFocus),
            };
            if !(focus > 0.0 && focus.is_finite()) {
                return Err(CameraError::FocusBehind(focus));
            }
            camera.aperture = self.aperture;
            camera.focus_distance = focus;
        }
        Ok(camera)
    }

    /// The checkpoint's header value: `key=value` pairs joined by `;`, empty when nothing is
    /// overridden. Floats print in Rust's shortest round-trip form, so [`Self::parse`] gives
    /// back the same bits.
    pub fn to_header(&self) -> String {
        let v = |x: Vec3| format!("{},{},{}", x.x, x.y, x.z);
        let mut parts = Vec::new();
        if let Some(look) = self.look {
            parts.push(format!("from={}", v(look.from)));
            parts.push(format!("at={}", v(look.at)));
            parts.push(format!("up={}", v(look.up)));
        }
        if let Some(yfov) = self.yfov {
            parts.push(format!("yfov={yfov}"));
        }
        if self.aperture > 0.0 {
            parts.push(format!("aperture={}", self.aperture));
        }
        if let Some(d) = self.focus_distance {
            parts.push(format!("focus={d}"));
        }
        parts.join(";")
    }

    /// Reads [`Self::to_header`]'s form back.
    pub fn parse(text: &str) -> Result<CameraOverrides, String> {
        let mut o = CameraOverrides::default();
        let (mut from, mut at, mut up) = (None, None, None);
        for part in text.split(';').filter(|p| !p.is_empty()) {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| format!("camera override {part:?} is not key=value"))?;
            match key {
                "from" => from = Some(parse_vec3(value)?),
                "at" => at = Some(parse_vec3(value)?),
                "up" => up = Some(parse_vec3(value)?),
                "yfov" => o.yfov = Some(parse_f32(value)?),
                "aperture" => o.aperture = parse_f32(value)?,
                "focus" => o.focus_distance = Some(parse_f32(value)?),
                _ => return Err(format!("unknown camera override {key:?}")),
            }
        }
        o.look = match (from, at, up) {
            (Some(from), Some(at), Some(up)) => Some(LookAt { from, at, up }),
            (None, None, None) => None,
            _ => {
                return Err(format!(
                    "camera overrides {text:?}: from, at and up go together"
                ))
            }
        };
        Ok(o)
    }
}

/// A perspective camera at `look.from` looking at `look.at`, with the automatic camera's field
/// of view and no near plane.
fn look_at(look: LookAt) -> Result<Camera, CameraError> {
    let forward = (look.at - look.from).normalize_or_zero();
    if forward == Vec3::ZERO {
        return Err(CameraError::SamePoint);
    }
    if look.up == Vec3::ZERO {
        return Err(CameraError::ZeroUp);
    }
    let right = forward.cross(look.up).normalize_or_zero();
    if right == Vec3::ZERO {
        return Err(CameraError::UpAlongView);
    }
    Ok(Camera {
        position: look.from,
        forward,
        right,
        up: right.cross(forward),
        projection: Projection::Perspective { yfov: AUTO_YFOV },
        znear: 0.0,
        aperture: 0.0,
        focus_distance: 0.0,
    })
}

fn parse_f32(s: &str) -> Result<f32, String> {
    s.trim()
        .parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{s:?} is not a finite number"))
}

/// Three finite numbers, comma separated.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let values: Vec<f32> = s.split(',').map(parse_f32).collect::<Result<_, _>>()?;
    match values.as_slice() {
        [x, y, z] => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(format!("expected X,Y,Z (three numbers), got {s:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Camera {
        Camera {
            position: Vec3::new(0.0, 0.0, 5.0),
            forward: -Vec3::Z,
            right: Vec3::X,
            up: Vec3::Y,
            projection: Projection::Perspective { yfov: 0.5 },
            znear: 0.1,
            aperture: 0.0,
            focus_distance: 0.0,
        }
    }

    #[test]
    fn nothing_overridden_keeps_the_camera() {
        assert_eq!(CameraOverrides::default().apply(base()).unwrap(), base());
    }

    #[test]
    fn look_at_places_an_orthonormal_camera() {
        let o = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::new(2.0, 1.0, 0.0),
                at: Vec3::new(0.0, 1.0, 0.0),
                // Not perpendicular to the view: only its part across the view counts.
                up: Vec3::new(0.5, 3.0, 0.0),
            }),
            yfov: Some(1.0),
            ..CameraOverrides::default()
        };
        let c = o.apply(base()).unwrap();
        assert_eq!(c.position, Vec3::new(2.0, 1.0, 0.0));
        assert_eq!(c.forward, -Vec3::X);
        assert!((c.up - Vec3::Y).length() < 1e-6 && (c.right - Vec3::NEG_Z).length() < 1e-6);
        assert_eq!(c.projection, Projection::Perspective { yfov: 1.0 });
        assert_eq!(c.znear, 0.0);
    }

    #[test]
    fn the_lens_focuses_where_asked() {
        let o = CameraOverrides {
            aperture: 0.05,
            focus_distance: Some(3.0),
            ..CameraOverrides::default()
        };
        let c = o.apply(base()).unwrap();
        assert_eq!((c.aperture, c.focus_distance), (0.05, 3.0));
        // Without a focus distance, --look-at gives it (along the view direction).
        let o = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::ZERO,
                at: Vec3::new(0.0, 0.0, -4.0),
                up: Vec3::Y,
            }),
            aperture: 0.1,
            ..CameraOverrides::default()
        };
        assert_eq!(o.apply(base()).unwrap().focus_distance, 4.0);
    }

    #[test]
    fn impossible_overrides_are_errors() {
        let err = |o: CameraOverrides, camera: Camera| o.apply(camera).unwrap_err();
        let lens = CameraOverrides {
            aperture: 0.1,
            ..CameraOverrides::default()
        };
        assert_eq!(err(lens, base()), CameraError::LensWithoutFocus);
        let no_lens = CameraOverrides {
            focus_distance: Some(2.0),
            ..CameraOverrides::default()
        };
        assert_eq!(err(no_lens, base()), CameraError::FocusWithoutLens);
        let no_up = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::ZERO,
                at: Vec3::X,
                up: Vec3::ZERO,
            }),
            ..CameraOverrides::default()
        };
        assert_eq!(err(no_up, base()), CameraError::ZeroUp);
        let mut ortho = base();
        ortho.projection = Projection::Orthographic {
            xmag: 1.0,
            ymag: 1.0,
        };
        let fov = CameraOverrides {
            yfov: Some(1.0),
            ..CameraOverrides::default()
        };
        assert_eq!(err(fov, ortho), CameraError::FovOnOrthographic);
        let lens = CameraOverrides {
            aperture: 0.1,
            focus_distance: Some(1.0),
            ..CameraOverrides::default()
        };
        assert_eq!(err(lens, ortho), CameraError::LensOnOrthographic);
        let behind = CameraOverrides {
            focus_distance: Some(-1.0),
            ..lens
        };
        assert_eq!(err(behind, base()), CameraError::FocusBehind(-1.0));
        let same = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::ONE,
                at: Vec3::ONE,
                up: Vec3::Y,
            }),
            ..CameraOverrides::default()
        };
        assert_eq!(err(same, base()), CameraError::SamePoint);
        let parallel = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::ZERO,
                at: Vec3::Y,
                up: Vec3::Y,
            }),
            ..CameraOverrides::default()
        };
        assert_eq!(err(parallel, base()), CameraError::UpAlongView);
    }

    #[test]
    fn the_header_form_reads_back_bit_for_bit() {
        let o = CameraOverrides {
            look: Some(LookAt {
                from: Vec3::new(0.1, -2.5e-7, 3.0),
                at: Vec3::new(1.0 / 3.0, 0.0, -1.0),
                up: Vec3::Y,
            }),
            yfov: Some(0.7),
            aperture: 0.012_345_679,
            focus_distance: Some(2.0 / 3.0),
        };
        assert_eq!(CameraOverrides::parse(&o.to_header()).unwrap(), o);
        assert_eq!(
            CameraOverrides::parse("").unwrap(),
            CameraOverrides::default()
        );
        assert!(CameraOverrides::parse("from=1,2,3").is_err());
        assert!(CameraOverrides::parse("zoom=2").is_err());
        assert!(CameraOverrides::parse("yfov=x").is_err());
    }
}
