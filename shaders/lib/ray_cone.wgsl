//! Ray cones for texture level of detail (Akenine-Möller et al. 2019, "Texture Level of Detail
//! Strategies for Real-Time Ray Tracing", and 2021, "Improved Shader and Texture Level of
//! Detail Using Ray Cones"): every ray of a path carries a cone, a width where it starts and a
//! spread angle by which the width grows per unit of distance. A camera ray's cone covers its
//! pixel. At a hit the cone's width over the cosine of incidence is the footprint's width on
//! the surface, which lib/textures.wgsl turns into a mip level.
//!
//! After a scattering event the cone keeps its width and widens by a fraction of the sampled
//! lobe's angular width, estimated from the sample's pdf (a lobe of density p covers about 1/p
//! steradians, a cone of half-angle sqrt(1 / (pi p))), after the pdf-based footprints of path
//! differentials (Suykens and Willems 2001, "Path Differentials and Applications"). A mirror's
//! sharp lobe barely widens it, a diffuse bounce widens it a lot. The fraction is a judgement:
//! filtering over the whole lobe would blur the texture a secondary hit sees by as much as the
//! lobe spreads the hits themselves, a bias of first order; an eighth of it leaves a bias of
//! second order in that fraction while still reading coarse levels (fewer, cached texels)
//! after diffuse bounces. Surface curvature is not followed.
#include "camera.wgsl"
#include "sampling.wgsl"
#include "scene.wgsl"

// The fraction of a sampled lobe's angular width the cone widens by.
const CONE_LOBE_FRACTION: f32 = 0.125;
// Cones wider than this per unit of distance read coarse levels anyway; the cap keeps the
// arithmetic finite for samples of vanishing density.
const CONE_SPREAD_MAX: f32 = 4.0;
// Grazing hits make the footprint long but not infinite.
const CONE_COS_MIN: f32 = 1.0e-3;

// A camera ray's cone for an image of `size` pixels: (width where the ray starts, spread).
// A pixel spans 2 |up| / height per unit of distance along the view (perspective: the cone's
// apex is the pinhole, so its width at the near plane is that times the near distance) or in
// world units (orthographic: the cone is a cylinder). A thin lens's rays get the pinhole's
// cone: in focus that is right, out of focus the lens blurs more than the texture would.
fn camera_cone(camera: Camera, size: vec2u) -> vec2f {
    let pixel = 2.0 * length(camera.up.xyz) / f32(size.y);
    if camera.forward.w > 0.0 {
        return vec2f(pixel, 0.0);
    }
    return vec2f(pixel * camera.origin.w, pixel);
}

// The log2 of the footprint's width on a triangle with world-space vertices `verts` and unit
// normal `ng`, met by a ray of direction `dir` whose cone is `width` wide there, relative to the
// square root of the triangle's area (the form lib/surface.wgsl `hit_footprint` takes).
fn cone_log2_footprint(width: f32, dir: vec3f, ng: vec3f, verts: TriangleVerts) -> f32 {
    let area = 0.5 * length(cross(verts.p1.xyz - verts.p0.xyz, verts.p2.xyz - verts.p0.xyz));
    let cos_incidence = max(abs(dot(dir, ng)) / length(dir), CONE_COS_MIN);
    return log2(width / cos_incidence) - 0.5 * log2(area);
}

// The spread of the cone leaving a vertex whose BSDF sample had density `pdf` (solid angle).
fn cone_spread_after(spread: f32, pdf: f32) -> f32 {
    let lobe_half_angle = sqrt(1.0 / (PI * pdf));
    return min(spread + CONE_LOBE_FRACTION * lobe_half_angle, CONE_SPREAD_MAX);
}
