//! The glTF 2.0 metallic-roughness BSDF (specification, Appendix B) with KHR_materials_ior,
//! KHR_materials_specular, KHR_materials_transmission (+ KHR_materials_volume),
//! KHR_materials_anisotropy and KHR_materials_diffuse_transmission, as pbr_eval
//! / pbr_pdf / pbr_sample in the local shading frame of bsdf.wgsl (+z = shading normal on the
//! side of wo; wo and wi point away from the surface; transmitted directions have wi.z < 0):
//!
//!   material   = mix(mix(opaque, glass, transmission), metal, metallic)
//!   metal      = (base + (1 - base) w) GGX
//!   opaque     = F_d GGX + (1 - max(F_d)) base / pi,   F_d = f0 + (f90 - f0) w
//!   f0 = min(((ior - 1) / (ior + 1))^2 specular_color, 1) specular,   f90 = specular
//!   glass      = dielectric_bsdf.wgsl's interface, its transmission tinted by base
//!
//! with w = (1 - |wo.h|)^5 and GGX = D V, the single-scattering lobe of microfacet.wgsl at
//! alpha = roughness^2. The opaque model is reciprocal (every term depends on wo and wi only through
//! h, wo.h = wi.h and the symmetric V) but loses the energy GGX scatters more than once, up to
//! ~70% for a white metal at roughness 1 (src/ggx_albedo/table.rs).
//!
//! With `energy_compensation` on (the default), the GGX lobes are scaled by
//! 1 + F0 (1 - E(wo)) / E(wo) (Turquin 2019, "Practical multiple scattering compensation for
//! microfacet models"), which makes a white metal's albedo 1 at every roughness (to the
//! table's interpolation, ~0.1%), and the diffuse base is coupled to the compensated
//! dielectric layer by albedo scaling (Kulla & Conty 2017, "Revisiting Physically Based
//! Shading at Imageworks"), replacing the specification's (1 - max(F_d)) per microfacet:
//!
//!   diffuse = base / pi (1 - E_l(wo)) (1 - E_l(wi)) / (1 - E_l,avg)
//!
//! where E_l is the directional albedo of the compensated layer for the largest channel of f0
//! (the specification's max_value). Its cosine-weighted integral over wi is exactly
//! 1 - E_l(wo), so a white dielectric reflects all the energy too; the diffuse term stays
//! reciprocal, the compensated specular term is not (its factor depends on wo alone).
//!
//! KHR_materials_transmission replaces the opaque dielectric by `glass` in the share
//! `transmission`: the rough dielectric interface of dielectric_bsdf.wgsl (exact Fresnel, GGX
//! reflection and refraction at eta = `eta`, or the thin-walled model at `ior` when
//! `thin_walled`), its transmitted part tinted by the base colour (the specification's tint of
//! the specular BTDF). Where the opaque model's Fresnel is Schlick's and splits energy between
//! the layer and a diffuse base, glass splits it between reflection (F) and transmission
//! (1 - F). KHR_materials_specular acts on glass as a scale of the reflection alone, by
//! specular * min(specular_color, 1) per channel, the transmitted 1 - F unchanged: never more
//! energy than the bare interface (an f0 boost by specular_color > 1 is not reproduced there,
//! and specular < 1 loses the reflected light rather than transmitting it). The glass lobe
//! has no energy compensation: a rough glass loses what single-scattering GGX loses, as
//! tests/suite/bsdf/transmission.rs measures (reflected + transmitted flux into glass of ior
//! 1.5 at cos theta_o 0.9 / 0.2: 0.999 / 0.957 at roughness 0.3, 0.86 / 0.70 at roughness 1;
//! out of it 0.99 / 0.91 and 0.45 / 0.50; so rough glass renders darker than it should).
//!
//! KHR_materials_diffuse_transmission (share d > 0) splits the diffuse base into a reflected
//! Lambertian lobe of colour (1 - d) base and a transmitted one of colour d
//! diffuse_transmission_color, the extension's mix(diffuse_brdf, diffuse_btdf, d) under the
//! same Fresnel mix. The transmitted lobe is the reflected one mirrored through the surface
//! plane: its coupling to the dielectric layer is evaluated at wi' = (wi.x, wi.y, -wi.z),
//! which keeps it reciprocal (f(wo, wi) = f(-wi, -wo)) and makes its cosine-weighted integral
//! over the lower hemisphere the reflected lobe's over the upper one, so a white material
//! with a white transmission colour still keeps all the energy (tests/suite/bsdf/
//! diffuse_transmission.rs). It is cosine sampled below the surface. Light passes the layer
//! once on wo's side and once, as the coupling says, on wi's: the far side of the sheet is
//! the same material. KHR_materials_transmission takes the share transmission of the base
//! before the diffuse base is split, as the extension says.
//!
//! A smooth thin wall (pass_through: thin-walled glass whose GGX lobe is the narrowest one,
//! alpha = GGX_ALPHA_MIN, and isotropic) transmits light straight through: the transmitted
//! part of its glass lobe is a delta in all but name. The path tracer takes that part out of
//! the BSDF and makes it an event of its own, a pass through the surface that shadow rays can
//! make too (lib/path.wgsl), so next-event estimation finds lights behind windows. The BSDF
//! then keeps the glass lobe's reflection only, sampled with all of the lobe's probability,
//! and pbr_pass_through gives the weight of the pass: glass_share (1 - F(wo.z)) base, what
//! the transmitted lobe carries in the smooth limit.
//!
//! KHR_materials_iridescence (strength s > 0) puts a thin film on the metal and on the
//! dielectric layer: their Fresnel terms become mix(F, F_film, s) with F_film the
//! filmed base's reflectance of iridescence.wgsl at wo.h (the metal's base f0 is its colour,
//! the layer's its f0 with KHR_materials_specular applied), as the extension specifies. The
//! diffuse base is coupled to the filmed layer: the specification's 1 - max(F) takes the
//! mixed F as it is; with energy compensation the albedo-scaled coupling, computed for the
//! bare layer, is scaled by (1 - max(mix(F, F_film, s))) / (1 - max(F)) at the microfacet, so
//! light the film reflects more is taken from the base. That is the largest channel's
//! share per microfacet, an approximation: a white dielectric under a film of index 1.3
//! keeps 89-102% of its energy per channel, under a dense film (2.4) 64-105%, the extremes
//! on smooth films (tests/suite/bsdf/iridescence.rs); a white filmed metal keeps all of it.
//! The glass lobe takes the film where light arrives from outside (a thin wall, or entering a
//! volume): a facet reflects the mix F' of its exact F and the film's reflectance, and
//! transmits 1 - max(F') instead of 1 - F (seen from inside a volume the bare interface
//! stays). Lobe probabilities use the bare Fresnel terms, an estimate as before.
//!
//! KHR_materials_anisotropy (strength > 0) makes the GGX lobe shared by the metal, the
//! dielectric layer and the glass the extension's anisotropic GGX (anisotropic_ggx.wgsl:
//! alpha_t = mix(alpha, 1, strength^2) along `anisotropy_direction`, alpha_b = alpha). Its
//! energy compensation reads the isotropic table at the effective roughness of
//! pbr_compensation_roughness, an approximation (a white metal keeps 96-103% of its energy,
//! tests/suite/bsdf/anisotropy.rs). Strength 0 runs the isotropic code unchanged.
//!
//! A kernel that includes this file must bind ggx_albedo::gpu_table() to `ggx_albedo_table`
//! (ggx_albedo.wgsl, binding 25).
#include "bsdf.wgsl"
#include "lambert.wgsl"
#include "ggx_schlick.wgsl"
#include "anisotropic_ggx.wgsl"
#include "ggx_albedo.wgsl"
#include "dielectric_bsdf.wgsl"
#include "iridescence.wgsl"
#include "features.wgsl"

// The material at a shading point; the host mirror is gpu_types::PbrParams. Values are
// clamped to their valid ranges (colours and factors to [0, 1], ior to >= 0) where used.
struct PbrParams {
    // Linear base colour: diffuse albedo of a dielectric, F0 of a metal.
    base_color: vec3f,
    metallic: f32,
    // KHR_materials_specular: the F0 tint of the dielectric layer (specularColorFactor).
    specular_color: vec3f,
    // KHR_materials_specular: the strength of the dielectric layer (specularFactor).
    specular: f32,
    // glTF perceptual roughness; the GGX alpha is its square (at least GGX_ALPHA_MIN).
    roughness: f32,
    // KHR_materials_ior (1.5 by default: f0 = 0.04). 0 gives f0 = 1, as the extension allows.
    ior: f32,
    // 0: exactly the specification's single-scattering model; otherwise multiple-scattering
    // compensation as described above.
    energy_compensation: u32,
    // KHR_materials_transmission: the share of the dielectric base that is transmitted.
    transmission: f32,
    // KHR_materials_sheen: Charlie sheen on top of the base (sheen_color 0: none).
    sheen_color: vec3f,
    sheen_roughness: f32,
    // KHR_materials_clearcoat: unit clearcoat normal in the local shading frame (the shading
    // normal itself, (0, 0, 1), without a clearcoat normal map) and the layer's strength.
    clearcoat_normal: vec3f,
    clearcoat: f32,
    clearcoat_roughness: f32,
    // Relative index of refraction across the surface seen from wo (the side the light leaves
    // towards): ior entering a KHR_materials_volume, 1 / ior leaving it. Used for transmission
    // when thin_walled is 0.
    eta: f32,
    // Nonzero: the surface bounds no volume (thickness 0), so transmission does not bend rays.
    thin_walled: u32,
    // Nonzero: a smooth thin wall, whose transmission is light passing straight through. The
    // path tracer handles that part as a pass through the surface (and shadow rays pass it),
    // so the BSDF leaves it out: see pbr_pass_through.
    pass_through: u32,
    // KHR_materials_anisotropy: the unit anisotropy direction in the local shading frame
    // (z = 0) and the strength in [0, 1] (0: isotropic GGX, exactly).
    anisotropy_direction: vec3f,
    anisotropy: f32,
    // KHR_materials_diffuse_transmission: the colour of the transmitted diffuse light and the
    // share of the diffuse base that is transmitted (0: none).
    diffuse_transmission_color: vec3f,
    diffuse_transmission: f32,
    // KHR_materials_iridescence: the strength of the thin film (0: none), its index and its
    // thickness in nanometres.
    iridescence: f32,
    iridescence_ior: f32,
    iridescence_thickness: f32,
    _pad: u32,
}

fn pbr_max_component(v: vec3f) -> f32 {
    return max(v.x, max(v.y, v.z));
}

fn pbr_mean_component(v: vec3f) -> f32 {
    return (v.x + v.y + v.z) * (1.0 / 3.0);
}

// F0 of the dielectric layer (KHR_materials_specular with KHR_materials_ior).
fn pbr_dielectric_f0(m: PbrParams) -> vec3f {
    let tinted = f0_from_ior(max(m.ior, 0.0)) * max(m.specular_color, vec3f(0.0));
    return min(tinted, vec3f(1.0)) * clamp(m.specular, 0.0, 1.0);
}

fn pbr_dielectric_f90(m: PbrParams) -> f32 {
    return clamp(m.specular, 0.0, 1.0);
}

// The GGX lobe of the metal, the dielectric layer and the glass: anisotropic where
// KHR_materials_anisotropy says so.
fn pbr_ggx_lobe(m: PbrParams) -> GgxLobe {
    return ggx_lobe(m.roughness, m.anisotropy, m.anisotropy_direction.xy);
}

// The roughness at which the isotropic albedo table stands in for an anisotropic lobe's
// (energy compensation): alpha_eff = ((alpha_t^1.5 + alpha_b^1.5) / 2)^(2/3), a power mean
// chosen by measurement. The single-scattering loss is dominated by the wider width: the
// geometric mean sqrt(alpha_t alpha_b) left a white metal at strength 1 with 40% of its loss
// uncompensated, the quadratic mean over-compensated by up to 8%; this one keeps it within
// ~4% of 1 (tests/suite/bsdf/anisotropy.rs). The roughness is sqrt(alpha_eff).
fn pbr_compensation_roughness(m: PbrParams, lobe: GgxLobe) -> f32 {
    if !ggx_lobe_is_anisotropic(lobe) {
        return m.roughness;
    }
    let t = lobe.alpha_t * sqrt(lobe.alpha_t);
    let b = lobe.alpha_b * sqrt(lobe.alpha_b);
    return pow(0.5 * (t + b), 1.0 / 3.0);
}

// The glass lobe's relative index of refraction: across the volume's boundary, or the thin
// wall's own ior (its Fresnel; the light does not bend).
fn pbr_glass_eta(m: PbrParams) -> f32 {
    return select(m.eta, max(m.ior, 0.0), m.thin_walled != 0u);
}

// KHR_materials_specular on the glass lobe: a scale of its reflection, at most 1.
fn pbr_glass_reflection_tint(m: PbrParams) -> vec3f {
    return clamp(m.specular, 0.0, 1.0) * clamp(m.specular_color, vec3f(0.0), vec3f(1.0));
}

// The thin film on the glass lobe (KHR_materials_iridescence) at a facet seen from wo at
// cos c, where `bare` is the facet's own Fresnel reflectance: the reflectance with the film
// mixed in. Only seen from outside (entering a volume, or a thin wall): the film lies on the
// surface's outside.
fn pbr_glass_filmed_fresnel(m: PbrParams, c: f32, bare: f32) -> vec3f {
    let film = iridescent_fresnel(1.0, max(m.iridescence_ior, 1.0), pbr_dielectric_f0(m),
        max(m.iridescence_thickness, 0.0), c);
    return mix(vec3f(bare), film, pbr_iridescence(m));
}

fn pbr_glass_has_film(m: PbrParams) -> bool {
    return pbr_iridescence(m) > 0.0 && pbr_glass_eta(m) >= 1.0;
}

// The glass lobe with its tints: reflection by pbr_glass_reflection_tint, transmission by the
// base colour (none where the light passes instead). f without the cosine. Under a thin film
// the facet's reflection takes the film's reflectance F' instead of F, and its transmission
// what the largest channel of F' leaves, 1 - max(F') instead of 1 - F.
fn pbr_glass_eval(m: PbrParams, wo: vec3f, wi: vec3f) -> vec3f {
    if wi.z < 0.0 && m.pass_through != 0u {
        return vec3f(0.0);
    }
    let thin_walled = m.thin_walled != 0u;
    let f = dielectric_eval(pbr_ggx_lobe(m), pbr_glass_eta(m), thin_walled, wo, wi);
    let base = clamp(m.base_color, vec3f(0.0), vec3f(1.0));
    var tint = select(pbr_glass_reflection_tint(m), base, wi.z < 0.0);
    if pbr_glass_has_film(m) && f > 0.0 {
        let eta = dielectric_safe_eta(pbr_glass_eta(m));
        let c = dot(wo, dielectric_half_vector(eta, thin_walled, wo, wi));
        let bare = fresnel_dielectric(c, eta);
        let filmed = pbr_glass_filmed_fresnel(m, c, bare);
        if wi.z > 0.0 {
            tint *= filmed / bare;
        } else {
            tint *= max(1.0 - pbr_max_component(filmed), 0.0) / (1.0 - bare);
        }
    }
    return f * tint;
}

// The share of the material that is glass: the transmitted share of its dielectric part.
fn pbr_glass_share(m: PbrParams) -> f32 {
    if !FEATURE_TRANSMISSION {
        return 0.0;
    }
    return (1.0 - clamp(m.metallic, 0.0, 1.0)) * clamp(m.transmission, 0.0, 1.0);
}

// The Fresnel reflectance of a smooth glass lobe seen from wo.
fn pbr_glass_fresnel(m: PbrParams, wo: vec3f) -> f32 {
    return fresnel_dielectric(wo.z, dielectric_safe_eta(pbr_glass_eta(m)));
}

// What a smooth thin wall passes straight through from the side of wo (0 elsewhere): the
// light its glass lobe would transmit.
fn pbr_pass_through(m: PbrParams, wo: vec3f) -> vec3f {
    if !FEATURE_TRANSMISSION || m.pass_through == 0u || wo.z <= 0.0 {
        return vec3f(0.0);
    }
    let base = clamp(m.base_color, vec3f(0.0), vec3f(1.0));
    let fresnel = pbr_glass_fresnel(m, wo);
    var transmitted = 1.0 - fresnel;
    if pbr_glass_has_film(m) {
        let filmed = pbr_glass_filmed_fresnel(m, wo.z, fresnel);
        transmitted = max(1.0 - pbr_max_component(filmed), 0.0);
    }
    return pbr_glass_share(m) * transmitted * base;
}

// An estimate of what the BSDF reflects or transmits besides the pass, for choosing between
// them: all of the material that is not glass, and the glass lobe's tinted reflection.
fn pbr_scatter_estimate(m: PbrParams, wo: vec3f) -> f32 {
    let glass_share = pbr_glass_share(m);
    let reflected = pbr_glass_fresnel(m, wo) * pbr_mean_component(pbr_glass_reflection_tint(m));
    return (1.0 - glass_share) + glass_share * reflected;
}

// The strength of the thin film (KHR_materials_iridescence).
fn pbr_iridescence(m: PbrParams) -> f32 {
    if !FEATURE_IRIDESCENCE {
        return 0.0;
    }
    return clamp(m.iridescence, 0.0, 1.0);
}

// The share of the diffuse base that is transmitted (KHR_materials_diffuse_transmission).
fn pbr_diffuse_transmission(m: PbrParams) -> f32 {
    if !FEATURE_DIFFUSE_TRANSMISSION {
        return 0.0;
    }
    return clamp(m.diffuse_transmission, 0.0, 1.0);
}

// The colour of the transmitted diffuse lobe, its share included.
fn pbr_transmitted_diffuse_color(m: PbrParams) -> vec3f {
    return pbr_diffuse_transmission(m) * clamp(m.diffuse_transmission_color, vec3f(0.0), vec3f(1.0));
}

// The share of the material that is the opaque dielectric: neither metal nor glass.
fn pbr_opaque_share(m: PbrParams) -> f32 {
    return 1.0 - clamp(m.metallic, 0.0, 1.0) - pbr_glass_share(m);
}

// Directional albedo of the compensated dielectric layer with scalar f0, f90, from the table
// values e = (E, E_s): (f0 E + (f90 - f0) E_s) (1 + f0 (1 - E) / E).
fn pbr_layer_albedo(f0: f32, f90: f32, e: vec2f) -> f32 {
    return (f0 * e.x + (f90 - f0) * e.y) * (1.0 + f0 * (1.0 - e.x) / e.x);
}

// Its cosine-weighted average, from the averages a = (E, E_s, E_s / E) of the expansion
// (1 - f0) f0 E + (1 - f0) (f90 - f0) E_s + f0^2 + f0 (f90 - f0) E_s / E.
fn pbr_layer_albedo_average(f0: f32, f90: f32, a: vec3f) -> f32 {
    return (1.0 - f0) * (f0 * a.x + (f90 - f0) * a.y) + f0 * f0 + f0 * (f90 - f0) * a.z;
}

// f(wo, wi) without the cosine (as bsdf.wgsl says); 0 for wo below the surface, and for wi
// below it unless the material transmits.
fn pbr_eval(m: PbrParams, wo: vec3f, wi: vec3f) -> vec3f {
    let glass_share = pbr_glass_share(m);
    let diffuse_transmission = pbr_diffuse_transmission(m);
    if wo.z <= 0.0 || wi.z == 0.0 || (wi.z < 0.0 && glass_share <= 0.0 && diffuse_transmission <= 0.0) {
        return vec3f(0.0);
    }
    if wi.z < 0.0 {
        var f = vec3f(0.0);
        if glass_share > 0.0 {
            f = glass_share * pbr_glass_eval(m, wo, wi);
        }
        if diffuse_transmission > 0.0 {
            let mirrored = vec3f(wi.xy, -wi.z);
            let transmitted = pbr_eval_reflection(m, wo, mirrored, pbr_transmitted_diffuse_color(m));
            f += pbr_opaque_share(m) * transmitted.diffuse;
        }
        return f;
    }
    if pbr_is_lambertian(m) {
        // The same value the general path computes (the coupling is exactly 1 without a
        // specular layer), without its microfacet terms and table lookups.
        return lambert_eval(clamp(m.base_color, vec3f(0.0), vec3f(1.0)), wo, wi);
    }
    let reflected_color = clamp(m.base_color, vec3f(0.0), vec3f(1.0)) * (1.0 - diffuse_transmission);
    let opaque = pbr_eval_reflection(m, wo, wi, reflected_color);
    var dielectric = opaque.layer + opaque.diffuse;
    if glass_share > 0.0 {
        dielectric = mix(dielectric, pbr_glass_eval(m, wo, wi), clamp(m.transmission, 0.0, 1.0));
    }
    return mix(dielectric, opaque.metal, clamp(m.metallic, 0.0, 1.0));
}

// The opaque lobes at wo, wi above the surface: the dielectric's specular layer and the
// diffuse base under it, and the metal.
struct PbrReflection {
    layer: vec3f,
    diffuse: vec3f,
    metal: vec3f,
}

// diffuse_color is the Lambertian albedo of the base: its reflected or (evaluated at the
// mirrored direction) its transmitted lobe's.
fn pbr_eval_reflection(m: PbrParams, wo: vec3f, wi: vec3f, diffuse_color: vec3f) -> PbrReflection {
    let ggx = pbr_ggx_lobe(m);
    let base = clamp(m.base_color, vec3f(0.0), vec3f(1.0));
    let f0 = pbr_dielectric_f0(m);
    let f90 = pbr_dielectric_f90(m);
    let h = normalize(wo + wi);
    let w = schlick_weight(dot(wo, h));
    let lobe = ggx_lobe_d(ggx, h) * ggx_lobe_visibility(ggx, wo, wi);
    var dielectric_fresnel = f0 + (f90 - f0) * w;
    var metal_fresnel = base + (1.0 - base) * w;
    // The thin film, and how much less it leaves the diffuse base than the bare layer would.
    var film_coupling = 1.0;
    let iridescence = pbr_iridescence(m);
    if iridescence > 0.0 {
        let c = dot(wo, h);
        let bare = pbr_max_component(dielectric_fresnel);
        let film_ior = max(m.iridescence_ior, 1.0);
        let thickness = max(m.iridescence_thickness, 0.0);
        dielectric_fresnel = mix(dielectric_fresnel, iridescent_fresnel(1.0, film_ior, f0, thickness, c), iridescence);
        metal_fresnel = mix(metal_fresnel, iridescent_fresnel(1.0, film_ior, base, thickness, c), iridescence);
        let filmed = pbr_max_component(dielectric_fresnel);
        film_coupling = select(0.0, max(1.0 - filmed, 0.0) / (1.0 - bare), bare < 1.0);
    }
    var diffuse = diffuse_color * INV_PI;
    if m.energy_compensation == 0u {
        diffuse *= 1.0 - pbr_max_component(dielectric_fresnel);
    } else {
        let roughness = pbr_compensation_roughness(m, ggx);
        let e_o = ggx_albedo(wo.z, roughness);
        let e_i = ggx_albedo(wi.z, roughness);
        let lost_over_kept = (1.0 - e_o.x) / e_o.x;
        metal_fresnel *= 1.0 + base * lost_over_kept;
        dielectric_fresnel *= 1.0 + f0 * lost_over_kept;
        let f0_max = pbr_max_component(f0);
        let layer_o = pbr_layer_albedo(f0_max, f90, e_o);
        let layer_i = pbr_layer_albedo(f0_max, f90, e_i);
        let layer_average = pbr_layer_albedo_average(f0_max, f90, ggx_albedo_average(roughness));
        // A layer that reflects everything (f0 = 1) leaves the base no light: 0 / 0 -> 0.
        let transmitted = max(1.0 - layer_o, 0.0) * max(1.0 - layer_i, 0.0);
        diffuse *= transmitted / max(1.0 - layer_average, 1e-6);
        if iridescence > 0.0 {
            diffuse *= film_coupling;
        }
    }
    return PbrReflection(dielectric_fresnel * lobe, diffuse, metal_fresnel * lobe);
}

// The probabilities with which pbr_sample picks each of its lobes; they sum to 1.
struct PbrLobeProbabilities {
    // The GGX lobe shared by the metal and the dielectric layer (ggx_schlick.wgsl).
    specular: f32,
    // The diffuse base (lambert.wgsl).
    diffuse: f32,
    // The diffuse base's transmitted lobe (cosine sampled below); 0 without it.
    transmitted: f32,
    // The glass lobe (dielectric_bsdf.wgsl); 0 without transmission.
    glass: f32,
}

// Probabilities of sampling the lobes, from estimates of the lobes' weights: the GGX lobes by
// Fresnel at wo.z (the mirror direction's wo.h), the diffuse base by its coupling towards the
// normal, where wo.h = cos(theta_o / 2), the glass by its tinted reflection and transmission at
// the exact Fresnel of wo.z. (Fresnel at wo.z would leave the diffuse base unsampled at
// grazing angles, where the specification's 1 - F(wo.h) still passes most light to it.)
fn pbr_lobe_probabilities(m: PbrParams, wo: vec3f) -> PbrLobeProbabilities {
    let metallic = clamp(m.metallic, 0.0, 1.0);
    let opaque = 1.0 - clamp(m.transmission, 0.0, 1.0);
    let base = clamp(m.base_color, vec3f(0.0), vec3f(1.0));
    let f0 = pbr_dielectric_f0(m);
    let f90 = vec3f(pbr_dielectric_f90(m));
    let dielectric_fresnel = fresnel_schlick(f0, f90, wo.z);
    let metal_fresnel = fresnel_schlick(base, vec3f(1.0), wo.z);
    let specular = mix(opaque * pbr_mean_component(dielectric_fresnel), pbr_mean_component(metal_fresnel), metallic);
    let towards_normal = fresnel_schlick(f0, f90, sqrt(0.5 + 0.5 * wo.z));
    let coupling = (1.0 - metallic) * opaque * (1.0 - pbr_max_component(towards_normal));
    let diffuse_transmission = pbr_diffuse_transmission(m);
    let diffuse = coupling * pbr_mean_component(base) * (1.0 - diffuse_transmission);
    var transmitted = 0.0;
    if diffuse_transmission > 0.0 {
        transmitted = coupling * pbr_mean_component(pbr_transmitted_diffuse_color(m));
    }
    var glass = 0.0;
    let glass_share = pbr_glass_share(m);
    if glass_share > 0.0 {
        let fresnel = pbr_glass_fresnel(m, wo);
        let reflected = fresnel * pbr_mean_component(pbr_glass_reflection_tint(m));
        // A pass-through wall's lobe only reflects.
        let transmitted = select((1.0 - fresnel) * pbr_mean_component(base), 0.0, m.pass_through != 0u);
        glass = glass_share * (reflected + transmitted);
    }
    let total = specular + diffuse + glass + transmitted;
    // All zero only for a black material: the GGX lobe then covers the hemisphere.
    if total <= 0.0 {
        return PbrLobeProbabilities(1.0, 0.0, 0.0, 0.0);
    }
    return PbrLobeProbabilities(specular / total, diffuse / total, transmitted / total, glass / total);
}

// True when only the diffuse base is left (metallic 0, specular 0, no transmission of either
// kind, no thin film): the material is exactly Lambertian. pbr_* then skip the microfacet work, and pbr_sample gives
// the base colour as the weight without the rounding of pi / pi (so a white furnace stays
// exactly 1). Kernels for scenes whose every material is Lambertian compile the rest out.
fn pbr_is_lambertian(m: PbrParams) -> bool {
    return !FEATURE_GLOSSY || m.metallic <= 0.0 && m.specular <= 0.0 && m.transmission <= 0.0
        && pbr_diffuse_transmission(m) <= 0.0 && pbr_iridescence(m) <= 0.0;
}

// The mixture density of pbr_sample at wi given the lobe probabilities p.
fn pbr_mixture_pdf(m: PbrParams, p: PbrLobeProbabilities, wo: vec3f, wi: vec3f) -> f32 {
    var pdf = 0.0;
    if wi.z > 0.0 {
        pdf = p.specular * ggx_schlick_pdf(pbr_ggx_lobe(m), wo, wi) + p.diffuse * pdf_cosine_hemisphere(wi.z);
    } else if p.transmitted > 0.0 {
        pdf = p.transmitted * pdf_cosine_hemisphere(-wi.z);
    }
    if p.glass > 0.0 {
        if m.pass_through != 0u {
            // All of the lobe's probability on its reflection.
            if wi.z > 0.0 {
                pdf += p.glass * ggx_schlick_pdf(pbr_ggx_lobe(m), wo, wi);
            }
        } else {
            pdf += p.glass * dielectric_pdf(pbr_ggx_lobe(m), pbr_glass_eta(m), m.thin_walled != 0u, wo, wi);
        }
    }
    return pdf;
}

// Solid-angle density of pbr_sample: the mixture of visible-normal GGX reflection, cosine
// sampling above and below and the glass lobe's sampler, over the whole sphere of wi.
fn pbr_pdf(m: PbrParams, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z == 0.0 {
        return 0.0;
    }
    if pbr_is_lambertian(m) {
        return select(0.0, pdf_cosine_hemisphere(wi.z), wi.z > 0.0);
    }
    return pbr_mixture_pdf(m, pbr_lobe_probabilities(m, wo), wo, wi);
}

// u_lobe picks the lobe, u samples it. pdf is the full mixture density (pbr_pdf) and weight
// = pbr_eval * |wi.z| / pdf; a lost sample (where no lobe leads) has pdf 0 and weight 0.
fn pbr_sample(m: PbrParams, wo: vec3f, u_lobe: f32, u: vec2f) -> BsdfSample {
    if wo.z <= 0.0 {
        return bsdf_sample_lost();
    }
    if pbr_is_lambertian(m) {
        return lambert_sample(clamp(m.base_color, vec3f(0.0), vec3f(1.0)), wo, u);
    }
    let p = pbr_lobe_probabilities(m, wo);
    let ggx = pbr_ggx_lobe(m);
    var wi: vec3f;
    // u_lobe's range is cut in the order specular, diffuse, transmitted, glass.
    let from_glass = u_lobe >= p.specular + p.diffuse + p.transmitted && p.glass > 0.0;
    let from_transmitted = !from_glass && u_lobe >= p.specular + p.diffuse && p.transmitted > 0.0;
    if u_lobe < p.specular {
        wi = ggx_lobe_sample_reflection(ggx, wo, u);
    } else if from_transmitted {
        let up = sample_cosine_hemisphere(u);
        wi = vec3f(up.xy, -up.z);
    } else if !from_glass {
        // Also where rounding leaves u_lobe above the lower lobes' share without them.
        wi = sample_cosine_hemisphere(u);
    } else if m.pass_through != 0u {
        wi = ggx_lobe_sample_reflection(ggx, wo, u);
    } else {
        // The rest of u_lobe's range, rescaled, picks the glass lobe's branch.
        let u_branch = min((u_lobe - p.specular - p.diffuse - p.transmitted) / p.glass, 0.99999994);
        let s = dielectric_sample(ggx, pbr_glass_eta(m), m.thin_walled != 0u, wo, u_branch, u);
        if s.pdf <= 0.0 {
            return bsdf_sample_lost();
        }
        wi = s.wi;
    }
    // The reflection lobes (a pass-through wall's glass lobe among them) lose what they send
    // below the surface (their densities in pbr_mixture_pdf cover the upper hemisphere only);
    // the glass sampler checked its own.
    let reflects_only = !from_transmitted && (!from_glass || m.pass_through != 0u);
    if wi.z == 0.0 || (reflects_only && wi.z < 0.0) {
        return bsdf_sample_lost();
    }
    let pdf = pbr_mixture_pdf(m, p, wo, wi);
    if pdf <= 0.0 {
        return bsdf_sample_lost();
    }
    return BsdfSample(wi, pbr_eval(m, wo, wi) * (abs(wi.z) / pdf), pdf);
}
