//! The Lambertian lobe: f = albedo / pi for wo and wi in the upper hemisphere, cosine sampled
//! (the diffuse base of gltf_bsdf.wgsl). The contract of bsdf.wgsl.
#include "bsdf.wgsl"

fn lambert_eval(albedo: vec3f, wo: vec3f, wi: vec3f) -> vec3f {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return vec3f(0.0);
    }
    return albedo * INV_PI;
}

fn lambert_pdf(wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 {
        return 0.0;
    }
    return pdf_cosine_hemisphere(wi.z);
}

// Cosine sampling makes the weight exactly the albedo.
fn lambert_sample(albedo: vec3f, wo: vec3f, u: vec2f) -> BsdfSample {
    let wi = sample_cosine_hemisphere(u);
    return BsdfSample(wi, albedo, pdf_cosine_hemisphere(wi.z));
}
