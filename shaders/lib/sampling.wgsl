//! Sampling routines and shading frames.

const PI: f32 = 3.14159265358979;
const INV_PI: f32 = 0.318309886183791;

// Orthonormal basis around a unit normal, without branches on the normal's direction:
// Duff et al. 2017, "Building an Orthonormal Basis, Revisited" (JCGT 6(1)).
// Columns: tangent, bitangent, normal.
fn frame_from_normal(n: vec3f) -> mat3x3f {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3f(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3f(b, s + n.y * n.y * a, -n.y);
    return mat3x3f(t, bt, n);
}

// Concentric map of the unit square onto the unit disk (Shirley & Chiu 1997).
fn sample_disk_concentric(u: vec2f) -> vec2f {
    let o = 2.0 * u - vec2f(1.0);
    if o.x == 0.0 && o.y == 0.0 {
        return vec2f(0.0);
    }
    var r: f32;
    var theta: f32;
    if abs(o.x) > abs(o.y) {
        r = o.x;
        theta = (PI / 4.0) * (o.y / o.x);
    } else {
        r = o.y;
        theta = (PI / 2.0) - (PI / 4.0) * (o.x / o.y);
    }
    return r * vec2f(cos(theta), sin(theta));
}

// Cosine-weighted direction about +z (Malley's method); pdf = cos(theta) / pi.
fn sample_cosine_hemisphere(u: vec2f) -> vec3f {
    let d = sample_disk_concentric(u);
    let z = sqrt(max(0.0, 1.0 - dot(d, d)));
    return vec3f(d, z);
}

fn pdf_cosine_hemisphere(cos_theta: f32) -> f32 {
    return max(cos_theta, 0.0) * INV_PI;
}
