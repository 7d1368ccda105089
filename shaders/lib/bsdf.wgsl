//! The contract every BSDF lobe of shaders/lib keeps, and the sample type they share. A lobe
//! `x` is three functions in its own file: `x_eval`, `x_pdf` and `x_sample` (lambert.wgsl,
//! ggx_schlick.wgsl, dielectric_bsdf.wgsl, sheen.wgsl, clearcoat.wgsl; the materials that mix
//! them, gltf_bsdf.wgsl's pbr_* and gltf_layers.wgsl's material_*, keep the same contract).
//!
//! - Frame: all directions are unit vectors in the local shading frame, +z = the shading
//!   normal on the side of wo (the side the ray arrived from; lib/shading_frame.wgsl builds
//!   it), x and y the tangents of frame_from_normal (sampling.wgsl). wo and wi both point away
//!   from the surface; a transmitted wi has wi.z < 0. Lobes give nothing (0, or a lost sample)
//!   for wo.z <= 0, which the renderer's facing shading normal rules out; lambert_sample alone
//!   does not check.
//! - eval returns f(wo, wi), the BSDF value without the cosine: the caller multiplies by
//!   |wi.z|. Coloured lobes return vec3f, uncoloured ones (dielectric, sheen, clearcoat) f32.
//! - pdf is the solid-angle density with which the lobe's sample draws wi (over the sphere for
//!   a lobe that transmits, the upper hemisphere otherwise): a mixture adds the lobes' pdfs
//!   weighted by their probabilities for multiple importance sampling.
//! - sample returns a BsdfSample: wi, weight = f |wi.z| / pdf (the throughput factor, often
//!   computed without the terms that cancel) and pdf = x_pdf at wi. A lost sample (no
//!   direction, or one the lobe cannot reach) has pdf 0 and weight 0: bsdf_sample_lost().
//! - Random numbers are passed in, never drawn: u in [0, 1)^2 places the direction and, where
//!   the lobe chooses between branches (reflection or transmission, or a mixture's lobes),
//!   u_lobe in [0, 1) chooses. The caller owns the sequence (the path's Sobol or PCG
//!   dimensions in lib/path.wgsl), so a sample is a function of its arguments.
#include "sampling.wgsl"

struct BsdfSample {
    wi: vec3f,
    // f * |cos theta_i| / pdf: the throughput factor of the sampled direction.
    weight: vec3f,
    pdf: f32,
}

// A lost sample: below the surface, or from a direction wo below it.
fn bsdf_sample_lost() -> BsdfSample {
    return BsdfSample(vec3f(0.0, 0.0, 1.0), vec3f(0.0), 0.0);
}
