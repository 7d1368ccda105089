//! The pinhole camera the kernel traces from: the glTF camera's node transform, or an
//! automatic one that frames the scene bounds.

use glam::{Mat4, Vec3};

use crate::scene::{Bounds, CameraInstance};

/// Field of view of the automatic camera.
const AUTO_YFOV: f32 = 0.7;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeCamera {
    pub position: Vec3,
    /// Unit vectors; forward is the viewing direction.
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub yfov: f32,
    pub znear: f32,
}

impl PinholeCamera {
    /// From a glTF camera node: it looks down its local -Z with +Y up. Scale and shear in the
    /// node matrix are removed by orthonormalising the axes.
    pub fn from_gltf(camera: &CameraInstance) -> PinholeCamera {
        let m: Mat4 = camera.world_from_camera;
        let position = m.transform_point3(Vec3::ZERO);
        let forward = m.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
        let up_hint = m.transform_vector3(Vec3::Y);
        let right = forward.cross(up_hint).normalize_or(Vec3::X);
        let up = right.cross(forward);
        PinholeCamera {
            position,
            forward,
            right,
            up,
            yfov: camera.yfov,
            znear: camera.znear.max(0.0),
        }
    }

    /// Looks down -Z at the bounds' centre from far enough that their bounding sphere fits
    /// both the vertical and horizontal field of view.
    pub fn framing(bounds: &Bounds, aspect: f32) -> PinholeCamera {
        let center = (bounds.min + bounds.max) * 0.5;
        let radius = ((bounds.max - bounds.min).length() * 0.5).max(1e-6);
        let half_v = AUTO_YFOV * 0.5;
        let half_h = (half_v.tan() * aspect).atan();
        let distance = radius / half_v.min(half_h).sin();
        PinholeCamera {
            position: center + Vec3::Z * distance,
            forward: -Vec3::Z,
            right: Vec3::X,
            up: Vec3::Y,
            yfov: AUTO_YFOV,
            znear: 0.0,
        }
    }

    /// The kernel's camera vectors for an image of the given aspect ratio (width / height).
    pub fn gpu_vectors(&self, aspect: f32) -> [[f32; 4]; 4] {
        let tan_half = (self.yfov * 0.5).tan();
        let r = self.right * tan_half * aspect;
        let u = self.up * tan_half;
        [
            [
                self.position.x,
                self.position.y,
                self.position.z,
                self.znear,
            ],
            [r.x, r.y, r.z, 0.0],
            [u.x, u.y, u.z, 0.0],
            [self.forward.x, self.forward.y, self.forward.z, 0.0],
        ]
    }
}
