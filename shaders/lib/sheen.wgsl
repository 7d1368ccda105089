//! The Charlie sheen lobe of KHR_materials_sheen (Estevez & Kulla 2017, "Production Friendly
//! Microfacet Sheen BRDF"), as the extension's implementation notes define it: the
//! distribution D(h) = (2 + 1 / alpha) sin^(1 / alpha)(theta_h) / (2 pi) and the "Charlie"
//! visibility V = 1 / ((1 + Lambda(wo) + Lambda(wi)) 4 |n.o| |n.i|) with the paper's fitted
//! Lambda (not the cheaper Ashikhmin visibility, which gains energy under albedo scaling), no
//! Fresnel; alpha = sheen_roughness^2 (the perceptual mapping of the core material). Also the
//! lobe's directional albedo E(mu, roughness), tabulated by src/sheen_albedo/table.rs in the
//! sheen section of the buffer `ggx_albedo_table` (ggx_albedo.wgsl). sheen_eval / sheen_pdf /
//! sheen_sample keep the contract of bsdf.wgsl; the lobe is cosine sampled.
#include "bsdf.wgsl"
#include "sampling.wgsl"
#include "ggx_albedo.wgsl"

// The smallest sheen alpha: below it the distribution's exponent 1 / (2 alpha) exceeds 500
// and the lobe (confined to grazing half vectors) reflects nothing measurable.
const SHEEN_ALPHA_MIN: f32 = 1e-3;

fn sheen_alpha(roughness: f32) -> f32 {
    let r = clamp(roughness, 0.0, 1.0);
    return max(r * r, SHEEN_ALPHA_MIN);
}

// D(h) with sin^2 theta_h = x^2 + y^2 (no cancellation near the normal).
fn sheen_d(alpha: f32, h: vec3f) -> f32 {
    let sin2 = min(h.x * h.x + h.y * h.y, 1.0);
    return (2.0 + 1.0 / alpha) * pow(sin2, 0.5 / alpha) * (0.5 * INV_PI);
}

// The paper's fit of ln Lambda over cos theta in [0, 0.5], interpolated between its
// coefficients at alpha = 0 and alpha = 1 by (1 - alpha)^2.
fn sheen_l(x: f32, alpha: f32) -> f32 {
    let t = (1.0 - alpha) * (1.0 - alpha);
    let a = mix(21.5473, 25.3245, t);
    let b = mix(3.82987, 3.32435, t);
    let c = mix(0.19823, 0.16801, t);
    let d = mix(-1.97760, -1.27393, t);
    let e = mix(-4.32054, -4.85967, t);
    return a / (1.0 + b * pow(x, c)) + d * x + e;
}

// Lambda(theta), continued above cos = 0.5 by reflecting the fit about that point (the
// paper's terminator-free form, as the extension writes it).
fn sheen_lambda(cos_theta: f32, alpha: f32) -> f32 {
    let c = abs(cos_theta);
    if c < 0.5 {
        return exp(sheen_l(c, alpha));
    }
    return exp(2.0 * sheen_l(0.5, alpha) - sheen_l(1.0 - c, alpha));
}

// The lobe D V without colour and without the cosine; 0 unless both are above the surface.
fn sheen_eval(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let h = normalize(wo + wi);
    let masking = 1.0 + sheen_lambda(wo.z, alpha) + sheen_lambda(wi.z, alpha);
    return sheen_d(alpha, h) / (masking * 4.0 * wo.z * wi.z);
}

// The lobe's density: cosine sampling of the upper hemisphere.
fn sheen_pdf(wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 {
        return 0.0;
    }
    return pdf_cosine_hemisphere(wi.z);
}

fn sheen_sample(alpha: f32, wo: vec3f, u: vec2f) -> BsdfSample {
    let wi = sample_cosine_hemisphere(u);
    let pdf = sheen_pdf(wo, wi);
    if pdf <= 0.0 {
        return bsdf_sample_lost();
    }
    return BsdfSample(wi, vec3f(sheen_eval(alpha, wo, wi) * (wi.z / pdf)), pdf);
}

// Nodes per axis of the albedo table: x = sqrt(cos theta) and roughness, each uniform in [0, 1].
const SHEEN_ALBEDO_SIZE: u32 = 32u;

// The sheen section follows the GGX tables in `ggx_albedo_table`: their SIZE - 1 intervals
// per row and SIZE averages make GGX_ALBEDO_SIZE^2 entries.
const SHEEN_ALBEDO_OFFSET: u32 = GGX_ALBEDO_SIZE * GGX_ALBEDO_SIZE;

// E(mu, roughness) of sheen_eval, bilinear in (sqrt(mu), roughness). Each entry of the
// section holds one cell's corners, (E(i, j), E(i + 1, j), E(i, j + 1), E(i + 1, j + 1)), so
// a lookup is a single load.
fn sheen_albedo(mu: f32, roughness: f32) -> f32 {
    let last = f32(SHEEN_ALBEDO_SIZE - 1u);
    let x = sqrt(clamp(mu, 0.0, 1.0)) * last;
    let y = clamp(roughness, 0.0, 1.0) * last;
    let i = min(u32(x), SHEEN_ALBEDO_SIZE - 2u);
    let j = min(u32(y), SHEEN_ALBEDO_SIZE - 2u);
    let cell = ggx_albedo_table[SHEEN_ALBEDO_OFFSET + j * (SHEEN_ALBEDO_SIZE - 1u) + i];
    let fx = x - f32(i);
    return mix(mix(cell.x, cell.y, fx), mix(cell.z, cell.w, fx), y - f32(j));
}
