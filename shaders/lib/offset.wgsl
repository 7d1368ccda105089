//! Spawning secondary rays without self-intersection: the origin moves along the geometric
//! normal by a few ulps of the hit point's coordinates (Wächter & Binder 2019, "A Fast and
//! Robust Method for Avoiding Self-Intersection", Ray Tracing Gems ch. 6), not by a scene-scale
//! epsilon, so it works at any scene scale.

const OFFSET_ORIGIN: f32 = 1.0 / 32.0;
const OFFSET_FLOAT_SCALE: f32 = 1.0 / 65536.0;
const OFFSET_INT_SCALE: f32 = 256.0;

// p: hit point; n: geometric normal on the side the new ray leaves from.
fn offset_ray_origin(p: vec3f, n: vec3f) -> vec3f {
    let of_i = vec3i(OFFSET_INT_SCALE * n);
    let moved = bitcast<vec3f>(bitcast<vec3i>(p) + select(of_i, -of_i, p < vec3f(0.0)));
    // Near the origin ulps are tiny: a fixed small offset is safer there.
    return select(moved, p + OFFSET_FLOAT_SCALE * n, abs(p) < vec3f(OFFSET_ORIGIN));
}
