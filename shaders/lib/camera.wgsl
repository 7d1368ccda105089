//! The camera: primary rays through a uniformly jittered point of the pixel (a box
//! reconstruction filter), starting at the near plane; perspective (from a pinhole) or
//! orthographic (parallel, from a rectangle). src/render/camera.rs `Camera::ray` is the twin.
#include "bvh.wgsl"

struct Camera {
    // xyz: pinhole (perspective) or centre of the view rectangle (orthographic); w: distance
    // of the near plane along forward.
    origin: vec4f,
    // Half extents of the image across and up: per unit distance along forward (perspective),
    // or in world units (orthographic).
    right: vec4f,
    up: vec4f,
    // xyz: the viewing direction; w: 1 for an orthographic camera, 0 for a perspective one.
    forward: vec4f,
}

// pixel: integer pixel coordinates (row 0 at the top); jitter in [0,1)^2.
fn camera_ray(camera: Camera, pixel: vec2u, size: vec2u, jitter: vec2f) -> Ray {
    let ndc = (vec2f(pixel) + jitter) / vec2f(size) * 2.0 - vec2f(1.0);
    if camera.forward.w > 0.0 {
        let offset = ndc.x * camera.right.xyz - ndc.y * camera.up.xyz;
        let origin = camera.origin.xyz + offset + camera.origin.w * camera.forward.xyz;
        return Ray(origin, camera.forward.xyz, 3.0e38);
    }
    let d = normalize(camera.forward.xyz + ndc.x * camera.right.xyz - ndc.y * camera.up.xyz);
    let t_near = camera.origin.w / dot(d, camera.forward.xyz);
    return Ray(camera.origin.xyz + t_near * d, d, 3.0e38);
}
