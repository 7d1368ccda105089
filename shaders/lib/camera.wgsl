//! The pinhole camera: primary rays through a uniformly jittered point of the pixel
//! (a box reconstruction filter), starting at the near plane.
#include "bvh.wgsl"

struct Camera {
    // xyz: pinhole; w: distance of the near plane along forward.
    origin: vec4f,
    // Half extents of the image plane at unit distance along forward.
    right: vec4f,
    up: vec4f,
    forward: vec4f,
}

// pixel: integer pixel coordinates (row 0 at the top); jitter in [0,1)^2.
fn camera_ray(camera: Camera, pixel: vec2u, size: vec2u, jitter: vec2f) -> Ray {
    let ndc = (vec2f(pixel) + jitter) / vec2f(size) * 2.0 - vec2f(1.0);
    let d = normalize(camera.forward.xyz + ndc.x * camera.right.xyz - ndc.y * camera.up.xyz);
    let t_near = camera.origin.w / dot(d, camera.forward.xyz);
    return Ray(camera.origin.xyz + t_near * d, d, 3.0e38);
}
