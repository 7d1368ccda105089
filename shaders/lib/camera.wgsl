//! The camera: primary rays through a uniformly jittered point of the pixel (a box
//! reconstruction filter), starting at the near plane; perspective (from a pinhole, or from a
//! thin lens for depth of field) or orthographic (parallel, from a rectangle).
//! src/render/camera.rs `Camera::ray` is the twin.
#include "bvh.wgsl"
#include "sampling.wgsl"

struct Camera {
    // xyz: pinhole (perspective) or centre of the view rectangle (orthographic); w: distance
    // of the near plane along forward.
    origin: vec4f,
    // xyz: half extents of the image across and up, per unit distance along forward
    // (perspective) or in world units (orthographic). right.w: the thin lens's radius (0: a
    // pinhole); up.w: the distance along forward that is in focus.
    right: vec4f,
    up: vec4f,
    // xyz: the viewing direction; w: 1 for an orthographic camera, 0 for a perspective one.
    forward: vec4f,
}

// True when the camera has a lens: camera_ray then reads a lens sample.
fn camera_has_lens(camera: Camera) -> bool {
    return camera.right.w > 0.0;
}

// pixel: integer pixel coordinates (row 0 at the top); jitter in [0,1)^2; lens in [0,1)^2, read
// only when camera_has_lens.
fn camera_ray(camera: Camera, pixel: vec2u, size: vec2u, jitter: vec2f, lens: vec2f) -> Ray {
    let ndc = (vec2f(pixel) + jitter) / vec2f(size) * 2.0 - vec2f(1.0);
    if camera.forward.w > 0.0 {
        let offset = ndc.x * camera.right.xyz - ndc.y * camera.up.xyz;
        let origin = camera.origin.xyz + offset + camera.origin.w * camera.forward.xyz;
        return Ray(origin, camera.forward.xyz, 3.0e38);
    }
    let d = normalize(camera.forward.xyz + ndc.x * camera.right.xyz - ndc.y * camera.up.xyz);
    if camera_has_lens(camera) {
        // Thin lens (pbrt-v4 sec. 5.2.3): the pinhole ray's point on the plane of focus stays
        // sharp; the ray leaves from a uniformly chosen point of the lens disk towards it.
        let focus = camera.origin.xyz + d * (camera.up.w / dot(d, camera.forward.xyz));
        let disk = sample_disk_concentric(lens) * camera.right.w;
        let start = camera.origin.xyz + disk.x * normalize(camera.right.xyz)
            + disk.y * normalize(camera.up.xyz);
        let dir = normalize(focus - start);
        let t_lens = camera.origin.w / dot(dir, camera.forward.xyz);
        return Ray(start + t_lens * dir, dir, 3.0e38);
    }
    let t_near = camera.origin.w / dot(d, camera.forward.xyz);
    return Ray(camera.origin.xyz + t_near * d, d, 3.0e38);
}
