//! The KHR_materials_clearcoat layer's lobe: the specification's GGX specular term (D and the
//! height-correlated visibility of microfacet.wgsl, alpha = clearcoat_roughness^2) around the
//! clearcoat normal, weighted by the extension's blend factor
//!
//!   blend = clearcoat * F(n_c.wo),   F = 0.04 + 0.96 (1 - n_c.wo)^5   (ior 1.5)
//!
//! which also attenuates everything beneath by (1 - blend). The lobe is evaluated and sampled
//! (visible normals about n_c) in a frame built around n_c, which may lean away from the
//! shading normal: directions below either hemisphere get no clearcoat reflection. The coat
//! projects the light onto its own normal, so the lobe carries n_c.wi / n.wi (the renderer
//! multiplies f by the shading cosine n.wi): its albedo is then blend E_GGX(n_c.wo) <= blend
//! for any tilt, where the shading cosine would let a coat leaning towards wo reflect more
//! than it receives (3% over at grazing incidence and 0.5 rad of tilt). clearcoat_eval /
//! clearcoat_pdf / clearcoat_sample keep the contract of bsdf.wgsl.
#include "bsdf.wgsl"
#include "microfacet.wgsl"

// f0 of the coat, ior 1.5.
const CLEARCOAT_F0: f32 = 0.04;

// The shading-frame-to-coat-frame rotation: columns tangent, bitangent, n_c.
fn clearcoat_frame(normal: vec3f) -> mat3x3f {
    return frame_from_normal(normalize(normal));
}

fn to_clearcoat(frame: mat3x3f, w: vec3f) -> vec3f {
    return vec3f(dot(w, frame[0]), dot(w, frame[1]), dot(w, frame[2]));
}

// clearcoat * F(n_c.wo); wo below the coat's hemisphere sees it at grazing incidence (F = 1),
// the limit from above, so the blend stays continuous.
fn clearcoat_blend(clearcoat: f32, normal: vec3f, wo: vec3f) -> f32 {
    let c = clamp(dot(wo, normalize(normal)), 0.0, 1.0);
    return clamp(clearcoat, 0.0, 1.0) * (CLEARCOAT_F0 + (1.0 - CLEARCOAT_F0) * schlick_weight(c));
}

// blend D V (n_c.wi / n.wi) in the coat frame, without the shading cosine; 0 unless wo and wi
// are above both the shading surface and the coat.
fn clearcoat_eval(clearcoat: f32, roughness: f32, normal: vec3f, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let frame = clearcoat_frame(normal);
    let i = to_clearcoat(frame, wi);
    let lobe = ggx_reflection(ggx_alpha(roughness), to_clearcoat(frame, wo), i);
    return clearcoat_blend(clearcoat, normal, wo) * lobe * (max(i.z, 0.0) / wi.z);
}

// Density of clearcoat_sample (and clearcoat_sample_direction): visible-normal GGX reflection
// in the coat frame (a rotation, so solid angles are preserved); 0 below the shading surface,
// where samples are lost.
fn clearcoat_pdf(roughness: f32, normal: vec3f, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let frame = clearcoat_frame(normal);
    return ggx_pdf_reflection(ggx_alpha(roughness), to_clearcoat(frame, wo), to_clearcoat(frame, wi));
}

// The direction of clearcoat_sample: a reflection off a visible coat normal, in the shading
// frame; (0, 0, 0) when lost (wo below the coat, or the reflection below the coat or the
// shading surface).
fn clearcoat_sample_direction(roughness: f32, normal: vec3f, wo: vec3f, u: vec2f) -> vec3f {
    let frame = clearcoat_frame(normal);
    let o = to_clearcoat(frame, wo);
    if wo.z <= 0.0 || o.z <= 0.0 {
        return vec3f(0.0);
    }
    let i = ggx_sample_reflection(ggx_alpha(roughness), o, u);
    let wi = frame * i;
    if i.z <= 0.0 || wi.z <= 0.0 {
        return vec3f(0.0);
    }
    return wi;
}

// A reflection off a visible coat normal, weighted by the lobe (blend included).
fn clearcoat_sample(clearcoat: f32, roughness: f32, normal: vec3f, wo: vec3f, u: vec2f) -> BsdfSample {
    let wi = clearcoat_sample_direction(roughness, normal, wo, u);
    let pdf = clearcoat_pdf(roughness, normal, wo, wi);
    if pdf <= 0.0 {
        return bsdf_sample_lost();
    }
    return BsdfSample(wi, vec3f(clearcoat_eval(clearcoat, roughness, normal, wo, wi)) * (wi.z / pdf), pdf);
}
