//! The GGX reflection lobe with Schlick's Fresnel from f0 to f90, for a GgxLobe of
//! anisotropic_ggx.wgsl: the metal of gltf_bsdf.wgsl (f0 = base colour, f90 = 1) and its
//! dielectric layer alone (the material's f0 and f90), sampled by visible normals. The
//! contract of bsdf.wgsl; 0 below the surface.
#include "bsdf.wgsl"
#include "anisotropic_ggx.wgsl"

// f = F D V, without the cosine.
fn ggx_schlick_eval(f0: vec3f, f90: vec3f, lobe: GgxLobe, wo: vec3f, wi: vec3f) -> vec3f {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return vec3f(0.0);
    }
    let h = normalize(wo + wi);
    let single = ggx_lobe_d(lobe, h) * ggx_lobe_visibility(lobe, wo, wi);
    return fresnel_schlick(f0, f90, dot(wo, h)) * single;
}

// Visible-normal reflection: independent of the Fresnel term, so of f0 and f90.
fn ggx_schlick_pdf(lobe: GgxLobe, wo: vec3f, wi: vec3f) -> f32 {
    return ggx_lobe_pdf_reflection(lobe, wo, wi);
}

// Visible-normal sampling makes the weight F G2 / G1(wo), computed here without D or the pdf.
fn ggx_schlick_sample(f0: vec3f, f90: vec3f, lobe: GgxLobe, wo: vec3f, u: vec2f) -> BsdfSample {
    if wo.z <= 0.0 {
        return bsdf_sample_lost();
    }
    let h = ggx_lobe_sample_visible_normal(lobe, wo, u);
    let wi = reflect(-wo, h);
    if wi.z <= 0.0 {
        return bsdf_sample_lost();
    }
    let weight = fresnel_schlick(f0, f90, dot(wo, h)) * ggx_lobe_g2_over_g1(lobe, wo, wi);
    return BsdfSample(wi, weight, ggx_lobe_pdf_reflection(lobe, wo, wi));
}
