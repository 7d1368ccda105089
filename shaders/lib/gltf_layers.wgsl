//! The full glTF material the renderer shades with: KHR_materials_clearcoat over
//! KHR_materials_sheen over the metallic-roughness base of gltf_bsdf.wgsl, as
//! material_eval / material_pdf / material_sample in the same local shading frame:
//!
//!   f = clearcoat_eval + (1 - blend) (sheen_color sheen_eval / max(1, E) + scale pbr_eval)
//!   blend = clearcoat F(n_c.wo)                                   (clearcoat.wgsl)
//!   scale = max(1 - max(sheen_color) E, 0),   E = max(E_s(wo), E_s(wi))
//!
//! with E_s the sheen lobe's directional albedo (sheen.wgsl). The sheen scaling is the
//! extension's min-over-both-directions form, which keeps a reciprocal base reciprocal. The
//! division by max(1, E) is ours: with the Charlie visibility's fitted Lambda the lobe reflects
//! more than it receives at grazing views of smooth sheens (E_s up to ~6 below roughness 0.25
//! and cos theta 0.05, src/sheen_albedo/table.rs); dividing by the larger albedo of the two
//! directions keeps it reciprocal and bounds its albedo by min(E_s(wo), 1), so the material
//! reflects at most max(sheen) min(E_s(wo), 1) + (1 - max(sheen) min(E_s(wo), 1)) = 1 over a
//! base that reflects at most everything. Elsewhere (E <= 1) the lobe is the extension's. The
//! clearcoat blend is the extension's, from wo alone.
//!
//! Transmitted directions (wi.z < 0, from the base's transmission) pass through both layers:
//! the layer lobes give 0 there and the base is attenuated by (1 - blend) (1 - max(sheen) E(wo)),
//! the light having crossed the layers once on the side of wo.
//!
//! Without sheen (sheen_color 0) and clearcoat (0) the three functions return pbr_eval,
//! pbr_pdf and pbr_sample themselves, and skip the layers' cost.
#include "gltf_bsdf.wgsl"
#include "sheen.wgsl"
#include "clearcoat.wgsl"
#include "features.wgsl"

fn material_sheen_color(m: PbrParams) -> vec3f {
    return clamp(m.sheen_color, vec3f(0.0), vec3f(1.0));
}

// The layers are gated by their features, so kernels for scenes without them compile them out.
fn material_has_sheen(m: PbrParams) -> bool {
    return FEATURE_SHEEN && pbr_max_component(material_sheen_color(m)) > 0.0;
}

fn material_has_clearcoat(m: PbrParams) -> bool {
    return FEATURE_CLEARCOAT && m.clearcoat > 0.0;
}

fn material_has_layers(m: PbrParams) -> bool {
    return material_has_sheen(m) || material_has_clearcoat(m);
}

// E of the sheen scaling: the larger of the lobe's albedos at wo and wi (wo alone for
// transmitted directions).
fn material_sheen_albedo(m: PbrParams, wo: vec3f, wi: vec3f) -> f32 {
    let albedo = sheen_albedo(wo.z, m.sheen_roughness);
    if wi.z > 0.0 {
        return max(albedo, sheen_albedo(wi.z, m.sheen_roughness));
    }
    return albedo;
}

// The sheen lobe with its colour and normalisation, from E = material_sheen_albedo.
fn material_sheen_lobe(m: PbrParams, albedo: f32, wo: vec3f, wi: vec3f) -> vec3f {
    let lobe = sheen_eval(sheen_alpha(m.sheen_roughness), wo, wi);
    return material_sheen_color(m) * (lobe / max(albedo, 1.0));
}

// The sheen lobe alone, without the cosine.
fn material_sheen_eval(m: PbrParams, wo: vec3f, wi: vec3f) -> vec3f {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return vec3f(0.0);
    }
    return material_sheen_lobe(m, material_sheen_albedo(m, wo, wi), wo, wi);
}

// The clearcoat lobe (blend included), without the cosine.
fn material_clearcoat_eval(m: PbrParams, wo: vec3f, wi: vec3f) -> vec3f {
    return vec3f(clearcoat_eval(m.clearcoat, m.clearcoat_roughness, m.clearcoat_normal, wo, wi));
}

fn material_eval(m: PbrParams, wo: vec3f, wi: vec3f) -> vec3f {
    if !material_has_layers(m) {
        return pbr_eval(m, wo, wi);
    }
    var f = pbr_eval(m, wo, wi);
    // The layers are seen from above (the kernel passes wo.z > 0); from below, the base alone.
    if wo.z <= 0.0 {
        return f;
    }
    if material_has_sheen(m) {
        let strength = pbr_max_component(material_sheen_color(m));
        let albedo = material_sheen_albedo(m, wo, wi);
        f = material_sheen_lobe(m, albedo, wo, wi) + max(1.0 - strength * albedo, 0.0) * f;
    }
    if material_has_clearcoat(m) {
        let blend = clearcoat_blend(m.clearcoat, m.clearcoat_normal, wo);
        f = (1.0 - blend) * f + material_clearcoat_eval(m, wo, wi);
    }
    return f;
}

// What the layers leave of light that crosses them on the side of wo (the base's transmitted
// directions): (1 - blend) (1 - max(sheen) E(wo)), as material_eval applies.
fn material_transmitted_scale(m: PbrParams, wo: vec3f) -> f32 {
    var scale = 1.0;
    if material_has_sheen(m) {
        let strength = pbr_max_component(material_sheen_color(m));
        scale = max(1.0 - strength * sheen_albedo(wo.z, m.sheen_roughness), 0.0);
    }
    if material_has_clearcoat(m) {
        scale *= 1.0 - clearcoat_blend(m.clearcoat, m.clearcoat_normal, wo);
    }
    return scale;
}

// The weight of a pass straight through a smooth thin wall from the side of wo
// (gltf_bsdf.wgsl's pbr_pass_through under the layers); 0 where the material has none.
fn material_pass_through(m: PbrParams, wo: vec3f) -> vec3f {
    let through = pbr_pass_through(m, wo);
    if !any(through > vec3f(0.0)) || !material_has_layers(m) {
        return through;
    }
    return material_transmitted_scale(m, wo) * through;
}

// The probability of passing through rather than scattering, given the pass's weight: the
// pass's share of an estimate of the whole (the layers' reflection, the base's scattering).
fn material_pass_probability(m: PbrParams, wo: vec3f, through: vec3f) -> f32 {
    let passed = pbr_mean_component(through);
    if passed <= 0.0 {
        return 0.0;
    }
    let scale = material_transmitted_scale(m, wo);
    let scattered = (1.0 - scale) + scale * pbr_scatter_estimate(m, wo);
    return passed / (passed + max(scattered, 0.0));
}

// The probabilities with which material_sample picks each of its lobes; they sum to 1.
struct MaterialLobeProbabilities {
    // The clearcoat lobe (clearcoat.wgsl).
    clearcoat: f32,
    // The sheen lobe (sheen.wgsl).
    sheen: f32,
    // The base, pbr_sample (gltf_bsdf.wgsl).
    base: f32,
}

// Probabilities of sampling (clearcoat, sheen, base) from estimates of their albedos at wo:
// the coat's blend; the sheen's mean colour times min(E(wo), 1) (the normalised lobe's
// albedo bound) under the coat; the base under both layers at its mean base colour (at
// least the 0.04 of a dielectric's specular layer).
fn material_lobe_probabilities(m: PbrParams, wo: vec3f) -> MaterialLobeProbabilities {
    // Without the feature the coat's blend is 0, as clearcoat_blend gives for clearcoat 0.
    var blend = 0.0;
    if FEATURE_CLEARCOAT {
        blend = clearcoat_blend(m.clearcoat, m.clearcoat_normal, wo);
    }
    let sheen_color = material_sheen_color(m);
    var sheen = 0.0;
    var base_scale = 1.0;
    if material_has_sheen(m) {
        let e = sheen_albedo(wo.z, m.sheen_roughness);
        sheen = pbr_mean_component(sheen_color) * min(e, 1.0);
        base_scale = max(1.0 - pbr_max_component(sheen_color) * e, 0.0);
    }
    let base_estimate = max(pbr_mean_component(clamp(m.base_color, vec3f(0.0), vec3f(1.0))), 0.04);
    let sheen_weight = (1.0 - blend) * sheen;
    let base_weight = (1.0 - blend) * base_scale * base_estimate;
    let total = blend + sheen_weight + base_weight;
    if total <= 0.0 {
        return MaterialLobeProbabilities(0.0, 0.0, 1.0);
    }
    return MaterialLobeProbabilities(blend / total, sheen_weight / total, base_weight / total);
}

fn material_mixture_pdf(m: PbrParams, p: MaterialLobeProbabilities, wo: vec3f, wi: vec3f) -> f32 {
    var pdf = p.base * pbr_pdf(m, wo, wi);
    if FEATURE_CLEARCOAT && p.clearcoat > 0.0 {
        pdf += p.clearcoat * clearcoat_pdf(m.clearcoat_roughness, m.clearcoat_normal, wo, wi);
    }
    if FEATURE_SHEEN && p.sheen > 0.0 {
        pdf += p.sheen * sheen_pdf(wo, wi);
    }
    return pdf;
}

// The exact density of material_sample: the mixture of the three samplers.
fn material_pdf(m: PbrParams, wo: vec3f, wi: vec3f) -> f32 {
    if !material_has_layers(m) {
        return pbr_pdf(m, wo, wi);
    }
    if wo.z <= 0.0 {
        return 0.0;
    }
    return material_mixture_pdf(m, material_lobe_probabilities(m, wo), wo, wi);
}

// u_lobe picks the lobe (and, rescaled, the base's own lobe), u samples it; pdf is
// material_pdf and weight material_eval * |wi.z| / pdf, as for pbr_sample.
fn material_sample(m: PbrParams, wo: vec3f, u_lobe: f32, u: vec2f) -> BsdfSample {
    if !material_has_layers(m) {
        return pbr_sample(m, wo, u_lobe, u);
    }
    if wo.z <= 0.0 {
        return bsdf_sample_lost();
    }
    let p = material_lobe_probabilities(m, wo);
    var wi: vec3f;
    // Without a layer's feature its probability is 0 and its branch never taken. The mixture
    // takes only the lobes' directions (its pdf and weight are the mixture's); the coat's is
    // taken before clearcoat_sample's own pdf test: a direction whose coat density rounds to 0
    // is still a sample of the mixture, whose density there is the other lobes'.
    if FEATURE_CLEARCOAT && u_lobe < p.clearcoat {
        wi = clearcoat_sample_direction(m.clearcoat_roughness, m.clearcoat_normal, wo, u);
    } else if FEATURE_SHEEN && u_lobe < p.clearcoat + p.sheen {
        let s = sheen_sample(sheen_alpha(m.sheen_roughness), wo, u);
        wi = select(vec3f(0.0), s.wi, s.pdf > 0.0);
    } else {
        let u_base = clamp((u_lobe - p.clearcoat - p.sheen) / p.base, 0.0, 0.99999994);
        let s = pbr_sample(m, wo, u_base, u);
        wi = select(vec3f(0.0), s.wi, s.pdf > 0.0);
    }
    if wi.x == 0.0 && wi.y == 0.0 && wi.z == 0.0 {
        return bsdf_sample_lost();
    }
    let pdf = material_mixture_pdf(m, p, wo, wi);
    if pdf <= 0.0 {
        return bsdf_sample_lost();
    }
    return BsdfSample(wi, material_eval(m, wo, wi) * (abs(wi.z) / pdf), pdf);
}
