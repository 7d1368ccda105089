//! The watertight ray/triangle test of Woop, Benthin & Wald 2013 ("Watertight Ray/Triangle
//! Intersection", JCGT 2(1)), and a brute-force closest hit over all triangles (the oracle the
//! BVH is tested against). Mirrored operation for operation by `bvh_triangle` in `bvh.wgsl`.

use glam::Vec3;

use super::ray::{permute, RayPre};
use super::{Hit, Ray};

/// Intersects one triangle: `Some((t, u, v))` with `0 < t < ray.tmax` and the hit point
/// `(1 - u - v) * p0 + u * p1 + v * p2`. Rays through a shared edge or vertex of a closed mesh
/// hit at least one of the triangles sharing it. A zero direction hits nothing.
pub fn intersect_triangle(ray: &Ray, tri: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    RayPre::new(ray).and_then(|pre| triangle(&pre, tri, ray.tmax))
}

/// The closest hit over all triangles, testing each one. Of hits at the same `t`, the
/// lowest triangle index wins.
pub fn intersect_brute_force(triangles: &[[Vec3; 3]], ray: &Ray) -> Option<Hit> {
    let pre = RayPre::new(ray)?;
    let mut best: Option<Hit> = None;
    for (i, tri) in triangles.iter().enumerate() {
        if let Some((t, u, v)) = triangle(&pre, tri, ray.tmax) {
            let closer = match best {
                Some(b) => t < b.t,
                None => true,
            };
            if closer {
                best = Some(Hit {
                    triangle: i as u32,
                    instance: super::EMPTY,
                    t,
                    u,
                    v,
                });
            }
        }
    }
    best
}

/// The watertight test against a precomputed ray (Woop et al. 2013, section 3 and figure 2).
///
/// The ray is translated to the origin, its axes permuted so that z is dominant, and the
/// triangle sheared so the ray becomes the +z axis; the 2D edge functions `U, V, W` then say on
/// which side of each edge the origin lies. Each edge function depends only on the edge's two
/// transformed vertices, so triangles sharing an edge compute it identically (up to sign): no
/// ray slips between them. Unlike the paper there is no f64 fallback for zero edge functions;
/// a zero counts as inside, so a ray exactly on an edge hits both neighbours. The price is that
/// a ray passing within rounding distance of a triangle (relative to the triangle's size as
/// seen along the ray) may hit it; for extreme slivers that distance can reach a fraction of the
/// sliver's length.
///
/// `U` weights `p0`, `V` weights `p1` and `W` weights `p2`, so `u = V / det` and
/// `v = W / det`.
pub(super) fn triangle(pre: &RayPre, tri: &[Vec3; 3], tmax: f32) -> Option<(f32, f32, f32)> {
    let a = permute(tri[0] - pre.origin, pre.k);
    let b = permute(tri[1] - pre.origin, pre.k);
    let c = permute(tri[2] - pre.origin, pre.k);
    let s = pre.shear;
    let ax = a.x - s.x * a.z;
    let ay = a.y - s.y * a.z;
    let bx = b.x - s.x * b.z;
    let by = b.y - s.y * b.z;
    let cx = c.x - s.x * c.z;
    let cy = c.y - s.y * c.z;

    // The origin outside the sheared triangle's 2D bounds is outside the triangle. Rounding
    // never flips an edge function's sign but may zero it (rounding is monotonic, so
    // fl(fl(p) - fl(q)) has the sign of p - q or is 0); for a triangle tiny next to its distance
    // from the ray, all the "outside" edge functions can round to 0, and zero counts as inside.
    // This exact test rejects those; it never rejects a triangle containing the origin, so it
    // keeps the mesh watertight.
    if ax.min(bx).min(cx) > 0.0
        || ax.max(bx).max(cx) < 0.0
        || ay.min(by).min(cy) > 0.0
        || ay.max(by).max(cy) < 0.0
    {
        return None;
    }

    let eu = cx * by - cy * bx;
    let ev = ax * cy - ay * cx;
    let ew = bx * ay - by * ax;
    if (eu < 0.0 || ev < 0.0 || ew < 0.0) && (eu > 0.0 || ev > 0.0 || ew > 0.0) {
        return None;
    }
    let det = eu + ev + ew;
    if det == 0.0 {
        return None;
    }

    let az = s.z * a.z;
    let bz = s.z * b.z;
    let cz = s.z * c.z;
    let tt = eu * az + ev * bz + ew * cz;
    // The distance test on the scaled T (T / det is t), written as acceptance conditions so that
    // a NaN from overflowing coordinates rejects.
    let in_range = if det > 0.0 {
        tt > 0.0 && tt < tmax * det
    } else {
        tt < 0.0 && tt > tmax * det
    };
    if !in_range {
        return None;
    }
    let t = tt / det;
    // Rounding in the division (or an underflow to 0) may still land on a limit.
    if !(t > 0.0 && t < tmax) {
        return None;
    }
    Some((t, ev / det, ew / det))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRI: [Vec3; 3] = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];

    fn ray(origin: Vec3, dir: Vec3) -> Ray {
        Ray {
            origin,
            dir,
            tmax: f32::INFINITY,
        }
    }

    #[test]
    fn barycentrics_reconstruct_the_point_from_both_sides() {
        for (oz, dz) in [(1.0, -1.0), (-2.0, 0.5)] {
            let r = ray(Vec3::new(0.25, 0.5, oz), Vec3::new(0.0, 0.0, dz));
            let (t, u, v) = intersect_triangle(&r, &TRI).unwrap();
            let p = (1.0 - u - v) * TRI[0] + u * TRI[1] + v * TRI[2];
            assert_eq!(p, Vec3::new(0.25, 0.5, 0.0));
            assert_eq!(r.origin + t * r.dir, p);
        }
    }

    #[test]
    fn every_dominant_axis_and_sign() {
        // The same triangle hit along each axis in both directions exercises all six
        // (kz, swap) cases; u and v must not depend on them.
        let tri = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let target = (0.5 * tri[0] + 0.25 * tri[1] + 0.25 * tri[2]).to_array();
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut d = [0.1f32 * sign, -0.05, 0.02];
                d[axis] = sign;
                let d = Vec3::from(d);
                let o = Vec3::from(target) - 3.0 * d;
                let (t, u, v) = intersect_triangle(&ray(o, d), &tri).unwrap();
                assert!((t - 3.0).abs() < 1e-5, "t {t}");
                assert!(
                    (u - 0.25).abs() < 1e-5 && (v - 0.25).abs() < 1e-5,
                    "{u} {v}"
                );
            }
        }
    }

    #[test]
    fn misses_outside_behind_and_beyond_tmax() {
        assert!(intersect_triangle(&ray(Vec3::new(0.6, 0.6, 1.0), -Vec3::Z), &TRI).is_none());
        assert!(intersect_triangle(&ray(Vec3::new(0.2, 0.2, 1.0), Vec3::Z), &TRI).is_none());
        let mut r = ray(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
        r.tmax = 1.0;
        assert!(
            intersect_triangle(&r, &TRI).is_none(),
            "t == tmax is excluded"
        );
        r.tmax = 1.0 + f32::EPSILON;
        assert!(intersect_triangle(&r, &TRI).is_some());
        // Origin on the triangle: t = 0 is excluded.
        let r = ray(Vec3::new(0.2, 0.2, 0.0), -Vec3::Z);
        assert!(intersect_triangle(&r, &TRI).is_none());
    }

    #[test]
    fn degenerate_and_parallel_miss() {
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert!(intersect_triangle(&ray(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z), &line).is_none());
        let point = [Vec3::ZERO; 3];
        assert!(intersect_triangle(&ray(Vec3::Z, -Vec3::Z), &point).is_none());
        // In the triangle's plane.
        let r = ray(Vec3::new(-1.0, 0.2, 0.0), Vec3::X);
        assert!(intersect_triangle(&r, &TRI).is_none());
    }

    #[test]
    fn edges_and_vertices_count_as_inside() {
        for p in [
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.5, 0.5, 0.0),
            Vec3::ZERO,
            Vec3::X,
        ] {
            let r = ray(p + Vec3::Z, -Vec3::Z);
            assert!(intersect_triangle(&r, &TRI).is_some(), "{p}");
        }
    }

    #[test]
    fn huge_coordinates_do_not_panic() {
        let tri = [
            Vec3::new(-3e38, -3e38, 1.0),
            Vec3::new(3e38, -3e38, 1.0),
            Vec3::new(0.0, 3e38, 1.0),
        ];
        let r = ray(Vec3::ZERO, Vec3::Z);
        // The edge functions overflow; the result may be a miss but never a bogus t.
        if let Some((t, _, _)) = intersect_triangle(&r, &tri) {
            assert!(t > 0.0 && t.is_finite());
        }
    }

    #[test]
    fn brute_force_takes_the_closest_and_the_lowest_index_on_ties() {
        let lift = |z: f32| TRI.map(|p| p + Vec3::Z * z);
        let tris = [lift(-1.0), lift(-0.5), lift(-0.5), lift(-2.0)];
        let r = ray(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
        let h = intersect_brute_force(&tris, &r).unwrap();
        assert_eq!(h.triangle, 1);
        assert!((h.t - 1.5).abs() <= 1.5 * f32::EPSILON, "{}", h.t);
        assert!(intersect_brute_force(&tris, &ray(Vec3::splat(5.0), Vec3::Z)).is_none());
    }

    #[test]
    fn tiny_triangle_far_from_the_ray_is_missed() {
        // Found by the BVH/brute-force comparison: a triangle a few ulps across, 2 units beside
        // the ray. In the sheared frame its edge functions round to (0, -1.2e-7, 0), which
        // without the 2D bounds test counted as a hit at t = 0.443.
        let tri = [
            Vec3::new(0.9763537, 0.20802236, -0.36376846),
            Vec3::new(0.97635406, 0.20802262, -0.36376816),
            Vec3::new(0.97635376, 0.20802267, -0.36376822),
        ];
        let r = ray(
            Vec3::new(-1.562808, -0.406095, -1.8059528),
            Vec3::new(0.81902695, 1.386118, 1.2773138),
        );
        assert_eq!(intersect_triangle(&r, &tri), None);
    }
}
