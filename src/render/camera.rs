//! The camera the kernel traces from (perspective or orthographic): the glTF camera's node
//! transform, or an automatic one that frames the scene bounds.

use glam::{Mat4, Vec2, Vec3};

use crate::scene::{Bounds, CameraInstance, Projection};

/// Field of view of the automatic camera (and of one placed with `--look-at`): about 40°.
pub(crate) const AUTO_YFOV: f32 = 0.7;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    /// Unit vectors; forward is the viewing direction.
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub projection: Projection,
    /// Rays start this far along forward: the near plane.
    pub znear: f32,
    /// Radius of a thin lens in scene units (0: a pinhole, everything sharp).
    pub aperture: f32,
    /// With a lens: the distance along forward that is in focus.
    pub focus_distance: f32,
}

impl Camera {
    /// From a glTF camera node: it looks down its local -Z with +Y up. Scale and shear in the
    /// node matrix are removed by orthonormalising the axes.
    pub fn from_gltf(camera: &CameraInstance) -> Camera {
        let m: Mat4 = camera.world_from_camera;
        let position = m.transform_point3(Vec3::ZERO);
        let forward = m.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
        let up_hint = m.transform_vector3(Vec3::Y);
        let right = forward.cross(up_hint).normalize_or(Vec3::X);
        let up = right.cross(forward);
        Camera {
            position,
            forward,
            right,
            up,
            projection: camera.projection,
            znear: camera.znear.max(0.0),
            aperture: 0.0,
            focus_distance: 0.0,
        }
    }

    /// Looks down -Z (the glTF front view) at the centre of the bounds, from just far enough
    /// that the face of the bounds nearest the camera fills the frame along its larger extent
    /// and fits along the other, as glTF viewers frame a model: the model is centred and as
    /// large as the image allows, where a bounding sphere would leave most of the frame empty.
    /// `yfov` is the vertical field of view it will render with (`AUTO_YFOV` unless the
    /// command line sets one).
    pub fn framing(bounds: &Bounds, aspect: f32, yfov: f32) -> Camera {
        let center = (bounds.min + bounds.max) * 0.5;
        let half = (bounds.max - bounds.min) * 0.5;
        let tan_v = (yfov * 0.5).tan();
        let tan_h = tan_v * aspect;
        // A model without width or height (a point, a line along z) still gets a camera in
        // front of it, far enough that the step shows at the coordinates' magnitude.
        let magnitude = half.length() + center.abs().max_element();
        let distance = (half.x / tan_h)
            .max(half.y / tan_v)
            .max(1e-3 * magnitude)
            .max(1e-6);
        Camera {
            position: Vec3::new(center.x, center.y, bounds.max.z + distance),
            forward: -Vec3::Z,
            right: Vec3::X,
            up: Vec3::Y,
            projection: Projection::Perspective { yfov },
            znear: 0.0,
            aperture: 0.0,
            focus_distance: 0.0,
        }
    }

    /// The kernel's camera vectors (shaders/lib/camera.wgsl `Camera`) for an image of the given
    /// aspect ratio (width / height): the position with the near distance in w; the half extents
    /// of the image across and up, per unit of distance (perspective) or in world units
    /// (orthographic), with the lens radius and the focus distance in w; forward, with w = 1
    /// for an orthographic camera.
    pub fn gpu_vectors(&self, aspect: f32) -> [[f32; 4]; 4] {
        let (half_up, orthographic) = match self.projection {
            Projection::Perspective { yfov } => ((yfov * 0.5).tan(), 0.0),
            Projection::Orthographic { ymag, .. } => (ymag, 1.0),
        };
        let r = self.right * half_up * aspect;
        let u = self.up * half_up;
        [
            [
                self.position.x,
                self.position.y,
                self.position.z,
                self.znear,
            ],
            [r.x, r.y, r.z, self.aperture],
            [u.x, u.y, u.z, self.focus_distance],
            [self.forward.x, self.forward.y, self.forward.z, orthographic],
        ]
    }

    /// The primary ray through the image point `ndc` (-1..1 across and down) and, with a lens,
    /// the lens sample `lens` (in [0, 1)^2), as `camera_ray` in shaders/lib/camera.wgsl makes
    /// it: its origin on the near plane and a unit direction.
    pub fn ray(&self, ndc: Vec2, lens: Vec2, aspect: f32) -> (Vec3, Vec3) {
        let [_, r, u, _] = self.gpu_vectors(aspect);
        let (r, u) = (Vec3::from_slice(&r[..3]), Vec3::from_slice(&u[..3]));
        match self.projection {
            Projection::Perspective { .. } => {
                let pinhole = (self.forward + r * ndc.x - u * ndc.y).normalize();
                let (start, dir) = if self.aperture > 0.0 {
                    let focus =
                        self.position + pinhole * (self.focus_distance / pinhole.dot(self.forward));
                    let disk = disk_concentric(lens) * self.aperture;
                    let start = self.position + self.right * disk.x + self.up * disk.y;
                    (start, (focus - start).normalize())
                } else {
                    (self.position, pinhole)
                };
                let t_near = self.znear / dir.dot(self.forward);
                (start + dir * t_near, dir)
            }
            Projection::Orthographic { .. } => (
                self.position + (r * ndc.x - u * ndc.y) + self.forward * self.znear,
                self.forward,
            ),
        }
    }
}

/// Shirley & Chiu's concentric map of the unit square onto the unit disk (as
/// `sample_disk_concentric` in shaders/lib/sampling.wgsl).
fn disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let quarter = std::f32::consts::FRAC_PI_4;
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, quarter * (o.y / o.x))
    } else {
        (o.y, 2.0 * quarter - quarter * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where the camera projects `p`, in the kernel's normalised image coordinates: -1..1
    /// across the width and the height (`camera_ray` inverted).
    fn project(camera: &Camera, aspect: f32, p: Vec3) -> (f32, f32) {
        let [_, r, u, f] = camera.gpu_vectors(aspect);
        let (r, u, f) = (
            Vec3::from_slice(&r),
            Vec3::from_slice(&u),
            Vec3::from_slice(&f),
        );
        let d = p - camera.position;
        let depth = d.dot(f);
        assert!(depth > 0.0, "{p} is behind the camera");
        (
            d.dot(r) / r.length_squared() / depth,
            d.dot(u) / u.length_squared() / depth,
        )
    }

    #[test]
    fn framing_fills_the_frame_along_the_larger_extent() {
        let cases = [
            (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0), 1.0),
            (
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(4.0, 1.0, 0.5),
                16.0 / 9.0,
            ),
            (
                Vec3::new(10.0, -3.0, 2.0),
                Vec3::new(10.5, 5.0, 9.0),
                16.0 / 9.0,
            ),
            (Vec3::new(-2.0, 0.0, 0.0), Vec3::new(2.0, 0.1, 3.0), 0.5),
        ];
        // The field of view it renders with decides the distance (--fov on a scene without
        // a camera).
        for ((min, max, aspect), yfov) in cases.into_iter().zip([AUTO_YFOV, 0.3, 1.2, AUTO_YFOV]) {
            let bounds = Bounds { min, max };
            let camera = Camera::framing(&bounds, aspect, yfov);
            let mut reach = (0.0f32, 0.0f32);
            for i in 0..8 {
                let pick = |bit: usize, lo: f32, hi: f32| if i & bit != 0 { hi } else { lo };
                let corner = Vec3::new(
                    pick(1, min.x, max.x),
                    pick(2, min.y, max.y),
                    pick(4, min.z, max.z),
                );
                let (x, y) = project(&camera, aspect, corner);
                reach = (reach.0.max(x.abs()), reach.1.max(y.abs()));
            }
            // Every corner is in the frame, and the nearest face touches its edge.
            let largest = reach.0.max(reach.1);
            assert!(
                (largest - 1.0).abs() < 1e-4,
                "{min} {max} at {aspect}: reach {reach:?}"
            );
            // Centred: the projection of the centre of the bounds is the image centre.
            let (cx, cy) = project(&camera, aspect, (min + max) * 0.5);
            assert!(cx.abs() < 1e-5 && cy.abs() < 1e-5, "centre at {cx}, {cy}");
        }
    }

    #[test]
    fn orthographic_rays_are_parallel_from_the_view_rectangle() {
        let camera = Camera {
            position: Vec3::new(1.0, 2.0, 3.0),
            forward: -Vec3::Z,
            right: Vec3::X,
            up: Vec3::Y,
            projection: Projection::Orthographic {
                xmag: 4.0,
                ymag: 0.5,
            },
            znear: 0.25,
            aperture: 0.0,
            focus_distance: 0.0,
        };
        // The image keeps ymag; across, the image's aspect ratio (2) decides.
        for (ndc, offset) in [
            (Vec2::new(-1.0, -1.0), Vec3::new(-1.0, 0.5, 0.0)),
            (Vec2::new(1.0, 1.0), Vec3::new(1.0, -0.5, 0.0)),
            (Vec2::ZERO, Vec3::ZERO),
        ] {
            let (origin, dir) = camera.ray(ndc, Vec2::ZERO, 2.0);
            assert_eq!(dir, -Vec3::Z);
            assert_eq!(origin, camera.position + offset - Vec3::new(0.0, 0.0, 0.25));
        }
    }

    #[test]
    fn thin_lens_rays_meet_on_the_plane_of_focus() {
        let mut camera = Camera::framing(
            &Bounds {
                min: Vec3::splat(-1.0),
                max: Vec3::ONE,
            },
            1.5,
            AUTO_YFOV,
        );
        camera.aperture = 0.2;
        camera.focus_distance = 3.0;
        let pinhole = Camera {
            aperture: 0.0,
            ..camera
        };
        // Off axis too: the plane of focus is a plane, not a sphere around the lens.
        for ndc in [Vec2::ZERO, Vec2::new(0.9, -0.8), Vec2::new(-1.0, 1.0)] {
            let (origin, dir) = pinhole.ray(ndc, Vec2::ZERO, 1.5);
            let focus = origin + dir * (camera.focus_distance / dir.dot(camera.forward));
            let mut starts = Vec::new();
            for lens in [
                Vec2::new(0.1, 0.2),
                Vec2::new(0.9, 0.5),
                Vec2::new(0.5, 0.99),
            ] {
                let (start, dir) = camera.ray(ndc, lens, 1.5);
                // It leaves from the lens disk and passes through the focus point.
                assert!(
                    (focus - start).normalize().dot(dir) > 1.0 - 1e-6,
                    "{ndc} {lens}"
                );
                assert!((start - camera.position).dot(camera.forward).abs() < 1e-5);
                assert!((start - camera.position).length() <= 0.2 + 1e-6);
                starts.push(start);
            }
            assert!(starts[0] != starts[1], "the lens samples moved the start");
        }
    }

    #[test]
    fn framing_a_point_still_looks_at_it() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let camera = Camera::framing(&Bounds { min: p, max: p }, 1.0, AUTO_YFOV);
        assert!(camera.position.z > p.z && camera.position.truncate() == p.truncate());
    }
}
