//! Rays, hits, the per-ray precomputation shared by the box and triangle tests, and the robust
//! ray/box slab test. Mirrored operation for operation by `bvh_ray_setup` and `bvh_slab` in
//! `shaders/lib/bvh.wgsl`.

use glam::{BVec3, Vec3};

use super::Child;

/// A ray segment: points `origin + t * dir` with `0 < t < tmax`. `dir` need not be normalised.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmax: f32,
}

/// The closest (or any) hit: `triangle` is the index in the caller's (original) triangle order,
/// the hit point is `(1 - u - v) * p0 + u * p1 + v * p2` and also `origin + t * dir` (in the
/// mesh's space for an instance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub triangle: u32,
    /// The instance hit, an index into `Bvh::instances`; [`super::EMPTY`] in a one-level tree.
    pub instance: u32,
    pub t: f32,
    pub u: f32,
    pub v: f32,
}

/// Smallest positive normal f32. Direction components below it are treated as zero: GPUs flush
/// such subnormals anyway, and this keeps `1 / dir` finite on every axis that is not zero.
pub(super) const DIR_EPS: f32 = f32::MIN_POSITIVE;

/// `1 + 2 * gamma(3)`, with `gamma(n) = n u / (1 - n u)` and `u = 2^-24` the unit roundoff.
/// Scaling the far slab distance by it makes the box test conservative against rounding in
/// `(bound - origin) * inv_dir`: Ize 2013, "Robust BVH Ray Traversal", JCGT 2(2), section 3.
/// `bvh.wgsl` spells out the same f32 (a test checks the two agree).
pub(super) const SLAB_SCALE: f32 = {
    let u = f32::EPSILON * 0.5;
    let gamma3 = 3.0 * u / (1.0 - 3.0 * u);
    1.0 + 2.0 * gamma3
};

/// Per-ray constants of the slab test and of the watertight triangle test.
#[derive(Clone, Copy, Debug)]
pub(super) struct RayPre {
    pub origin: Vec3,
    /// `1 / dir`, and 0 on the axes where `dir` is (treated as) zero.
    pub inv_dir: Vec3,
    /// Axes where `inv_dir < 0`: the box's max plane is the near one.
    pub neg: BVec3,
    /// Axes where the ray is parallel to the slabs: no `t` enters or leaves them, the ray is
    /// inside the slab for all `t` or for none.
    pub par: BVec3,
    /// `kx, ky, kz` of Woop et al. 2013: `kz` is the dominant axis of `dir`.
    pub k: [usize; 3],
    /// Shear constants `(Sx, Sy, Sz)` of Woop et al. 2013.
    pub shear: Vec3,
}

impl RayPre {
    /// Precomputes a ray; `None` when its direction is zero (below [`DIR_EPS`] on every axis), a
    /// ray that hits nothing.
    pub fn new(ray: &Ray) -> Option<RayPre> {
        let par = ray.dir.abs().cmplt(Vec3::splat(DIR_EPS));
        if par.all() {
            return None;
        }
        let dir = Vec3::select(par, Vec3::ZERO, ray.dir);
        // Dividing by 1 on the parallel axes keeps infinities out of the computation.
        let inv_dir = Vec3::select(
            par,
            Vec3::ZERO,
            Vec3::ONE / Vec3::select(par, Vec3::ONE, dir),
        );
        let neg = inv_dir.cmplt(Vec3::ZERO);

        // Woop, Benthin & Wald 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1), section 3:
        // kz is the dimension where |dir| is largest; swapping kx and ky when dir[kz] < 0 keeps
        // the winding of the sheared triangle, so edge-function signs keep their meaning.
        let ad = dir.abs();
        let kz = if ad.x >= ad.y && ad.x >= ad.z {
            0
        } else if ad.y >= ad.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let k = [kx, ky, kz];
        let pd = permute(dir, k);
        let shear = Vec3::new(pd.x / pd.z, pd.y / pd.z, 1.0 / pd.z);
        Some(RayPre {
            origin: ray.origin,
            inv_dir,
            neg,
            par,
            k,
            shear,
        })
    }

    /// Ize's robust slab test of one child box against `(0, tmax)`. Returns `(tnear, tfar)`; the
    /// ray visits the box when `tnear <= tfar`.
    ///
    /// The near plane per axis is picked by the sign of `inv_dir` (not by min/max of both) so
    /// that an empty box (`min > max`) always misses. Parallel axes are decided by comparing the
    /// origin with the slab, with no `0 * inf`: no NaN can arise, so the result does not depend
    /// on how min/max treat NaN (undefined for SPIR-V `FMax`).
    pub fn slab(&self, child: &Child, tmax: f32) -> (f32, f32) {
        let lo = Vec3::from(child.min);
        let hi = Vec3::from(child.max);
        let t_lo = (lo - self.origin) * self.inv_dir;
        let t_hi = (hi - self.origin) * self.inv_dir;
        let near = Vec3::select(self.neg, t_hi, t_lo);
        let far = Vec3::select(self.neg, t_lo, t_hi);
        let inside = lo.cmple(self.origin) & self.origin.cmple(hi);
        let par_far = Vec3::select(inside, Vec3::splat(f32::MAX), Vec3::splat(-f32::MAX));
        let near = Vec3::select(self.par, Vec3::ZERO, near);
        let far = Vec3::select(self.par, par_far, far);
        let tnear = near.x.max(near.y).max(near.z.max(0.0));
        let tfar = far.x.min(far.y).min(far.z.min(tmax)) * SLAB_SCALE;
        (tnear, tfar)
    }
}

/// `(v[k[0]], v[k[1]], v[k[2]])`: the ray's axes in Woop et al.'s order.
pub(super) fn permute(v: Vec3, k: [usize; 3]) -> Vec3 {
    Vec3::new(v[k[0]], v[k[1]], v[k[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn child(min: [f32; 3], max: [f32; 3]) -> Child {
        Child {
            min,
            index: 0,
            max,
            count: 1,
        }
    }

    fn visits(ray: &Ray, c: &Child) -> bool {
        let pre = RayPre::new(ray).unwrap();
        let (n, f) = pre.slab(c, ray.tmax);
        n <= f
    }

    #[test]
    fn slab_scale_is_one_plus_two_gamma3() {
        // gamma(3) ~ 3 * 2^-24, so the scale sits 6 * 2^-24 (3 ulps of 1) above 1.
        assert_eq!(SLAB_SCALE, 1.0 + 3.0 * f32::EPSILON);
    }

    #[test]
    fn zero_direction_hits_nothing() {
        let ray = Ray {
            origin: Vec3::ZERO,
            dir: Vec3::ZERO,
            tmax: 1.0,
        };
        assert!(RayPre::new(&ray).is_none());
    }

    #[test]
    fn origin_on_slab_plane_with_parallel_direction_is_inside() {
        // The ray runs along x in the plane y = 0, which is the box's min-y face: with
        // inv_dir.y = inf, (0 - 0) * inf would be NaN; the box must still be visited.
        let c = child([1.0, 0.0, -1.0], [2.0, 1.0, 1.0]);
        for dir in [Vec3::X, Vec3::new(1.0, -0.0, 0.0)] {
            let ray = Ray {
                origin: Vec3::new(0.0, 0.0, 0.0),
                dir,
                tmax: 10.0,
            };
            assert!(visits(&ray, &c));
        }
        // On the max-y face, too.
        let ray = Ray {
            origin: Vec3::new(0.0, 1.0, 0.0),
            dir: Vec3::X,
            tmax: 10.0,
        };
        assert!(visits(&ray, &c));
        // Just above it, parallel: never inside.
        let ray = Ray {
            origin: Vec3::new(0.0, 1.0 + f32::EPSILON, 0.0),
            dir: Vec3::X,
            tmax: 10.0,
        };
        assert!(!visits(&ray, &c));
    }

    #[test]
    fn flat_box_hit_from_its_plane_and_across() {
        // A zero-thickness box (a quad's bounds): crossing it must hit, lying in it must hit.
        let c = child([0.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        let across = Ray {
            origin: Vec3::new(0.5, 0.5, 1.0),
            dir: -Vec3::Z,
            tmax: 2.0,
        };
        assert!(visits(&across, &c));
        let inplane = Ray {
            origin: Vec3::new(-1.0, 0.5, 0.0),
            dir: Vec3::X,
            tmax: 2.0,
        };
        assert!(visits(&inplane, &c));
    }

    #[test]
    fn empty_child_is_always_missed() {
        let rays = [
            (Vec3::ZERO, Vec3::X),
            (Vec3::ZERO, Vec3::new(-1.0, 2.0, 0.5)),
            (Vec3::splat(1e30), Vec3::new(0.0, -1.0, 0.0)),
        ];
        for (origin, dir) in rays {
            let ray = Ray {
                origin,
                dir,
                tmax: f32::INFINITY,
            };
            assert!(!visits(&ray, &Child::NONE));
        }
    }

    #[test]
    fn segment_limits_are_respected() {
        let c = child([4.0, -1.0, -1.0], [5.0, 1.0, 1.0]);
        let mut ray = Ray {
            origin: Vec3::ZERO,
            dir: Vec3::X,
            tmax: 3.9,
        };
        assert!(!visits(&ray, &c));
        ray.tmax = 4.0;
        assert!(visits(&ray, &c));
        // Box behind the origin.
        ray.dir = -Vec3::X;
        ray.tmax = 100.0;
        assert!(!visits(&ray, &c));
    }

    #[test]
    fn far_scale_rescues_grazing_rounding() {
        // A ray whose exit from the box equals its entry up to rounding (it grazes an edge): the
        // conservative far distance keeps it.
        let c = child([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        let ray = Ray {
            origin: Vec3::new(-1.0, -1.0, 0.5),
            dir: Vec3::new(1.0, 1.0, 0.0),
            tmax: 10.0,
        };
        let pre = RayPre::new(&ray).unwrap();
        let (n, f) = pre.slab(&c, ray.tmax);
        assert_eq!(n, 1.0);
        assert!(f >= 1.0);
    }

    #[test]
    fn subnormal_direction_components_are_zero() {
        let ray = Ray {
            origin: Vec3::ZERO,
            dir: Vec3::new(1.0, 1e-40, -1e-42),
            tmax: 1.0,
        };
        let pre = RayPre::new(&ray).unwrap();
        assert_eq!(pre.par, BVec3::new(false, true, true));
        assert!(pre.inv_dir.is_finite());
        assert_eq!(pre.k[2], 0);
    }
}
