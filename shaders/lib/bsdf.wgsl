//! BSDF lobes as eval / sample / pdf triplets in the local shading frame (+z = shading
//! normal on the side of the incoming ray), with random numbers passed in explicitly.
#include "sampling.wgsl"

struct BsdfSample {
    wi: vec3f,
    // f * |cos theta_i| / pdf: the throughput factor of the sampled direction.
    weight: vec3f,
    pdf: f32,
}

// Lambertian reflection: f = albedo / pi for wo and wi in the same hemisphere.
fn eval_lambert(albedo: vec3f, wo: vec3f, wi: vec3f) -> vec3f {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return vec3f(0.0);
    }
    return albedo * INV_PI;
}

fn pdf_lambert(wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 {
        return 0.0;
    }
    return pdf_cosine_hemisphere(wi.z);
}

// Cosine sampling makes the weight exactly the albedo.
fn sample_lambert(albedo: vec3f, wo: vec3f, u: vec2f) -> BsdfSample {
    let wi = sample_cosine_hemisphere(u);
    return BsdfSample(wi, albedo, pdf_cosine_hemisphere(wi.z));
}
