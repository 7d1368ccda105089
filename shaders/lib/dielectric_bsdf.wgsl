//! The rough dielectric interface: GGX microfacet reflection and refraction through one
//! boundary between two clear media (Walter, Marschner, Li & Torrance 2007, "Microfacet Models
//! for Refraction through Rough Surfaces"), with the exact unpolarised Fresnel reflectance at
//! the microfacet normal and sampling of visible normals, for a GgxLobe of
//! anisotropic_ggx.wgsl (isotropic or KHR_materials_anisotropy's anisotropic GGX), as
//! dielectric_eval / dielectric_pdf / dielectric_sample with the contract of bsdf.wgsl (wo.z > 0;
//! reflected directions have wi.z > 0, transmitted ones wi.z < 0).
//!
//! eta is the relative index of refraction n(wi's side below) / n(wo's side). For a direction
//! transmitted to wi the microfacet normal is the generalised half vector
//! h = +-normalize(wo + eta wi), oriented to h.z > 0 (Walter eq. 16), and
//!
//!   f_r = F D G2 / (4 |wo.z| |wi.z|),                                 h = normalize(wo + wi)
//!   f_t = (1 - F) D G2 |wo.h| |wi.h| / (|wo.z| |wi.z| (wo.h + eta wi.h)^2)
//!
//! with F = fresnel_dielectric(wo.h, eta) (1 beyond the critical angle: total internal
//! reflection). f_t is the BTDF for radiance: Walter's eq. 21 with the transported quantity's
//! 1 / eta^2 (Veach 1997, section 5.2) already applied, so radiance crossing into a denser
//! medium is concentrated by eta^2 and a path that enters and leaves a volume is unscaled.
//! The lobe is single scattering: light that bounces between microfacets more than once is
//! lost (the albedo falls short of 1 with roughness; see tests/suite/bsdf/transmission.rs).
//!
//! Thin-walled surfaces (a wall of no thickness, KHR_materials_volume absent) do not bend the
//! light: the transmitted direction is the microfacet reflection mirrored through the surface
//! plane, (wi_r.x, wi_r.y, -wi_r.z), with F at the interface's ior and 1 - F transmitted, so a
//! smooth wall passes light straight through (wi = -wo). That is one interface of the wall;
//! the light reflected back and forth inside a real thin slab is not modelled.
#include "bsdf.wgsl"
#include "anisotropic_ggx.wgsl"

// eta this close to 1 makes the generalised half vector vanish for straight-through
// transmission (an index-matched interface, a delta lobe however rough): kept this far away,
// the lobe stays a narrow but finite one.
const DIELECTRIC_ETA_GAP: f32 = 1e-3;

fn dielectric_safe_eta(eta: f32) -> f32 {
    let e = max(eta, 1e-4);
    if e >= 1.0 {
        return max(e, 1.0 + DIELECTRIC_ETA_GAP);
    }
    return min(e, 1.0 / (1.0 + DIELECTRIC_ETA_GAP));
}

// The microfacet normal that takes wo to wi (reflection above, refraction or the thin wall's
// mirrored reflection below); (0, 0, 0) where no facet seen from wo does.
fn dielectric_half_vector(eta: f32, thin_walled: bool, wo: vec3f, wi: vec3f) -> vec3f {
    if wi.z >= 0.0 || thin_walled {
        let h = normalize(wo + vec3f(wi.xy, abs(wi.z)));
        return select(vec3f(0.0), h, dot(wo, h) > 0.0);
    }
    var h = normalize(wo + eta * wi);
    if h.z < 0.0 {
        h = -h;
    }
    // Refraction needs wo and wi on opposite sides of the facet, wo on its front.
    return select(vec3f(0.0), h, dot(wo, h) > 0.0 && dot(wi, h) < 0.0);
}

// 1 - fresnel_dielectric(c, eta) from both cosines (c on the incident side, c_t on the
// transmitted one), without the subtraction: 1 - r^2 = 4 c eta c_t / (c + eta c_t)^2 per
// polarisation. With c_t taken from the refracted direction itself rather than from Snell's
// law, it keeps its relative accuracy where F nears 1 (grazing, and near the critical angle
// seen from the denser side) and is exactly symmetric under swapping the sides.
fn dielectric_transmittance(c: f32, c_t: f32, eta: f32) -> f32 {
    let perpendicular = c + eta * c_t;
    let parallel = eta * c + c_t;
    return 2.0 * c * eta * c_t * (1.0 / (perpendicular * perpendicular) + 1.0 / (parallel * parallel));
}

// The transmitted cosine at incidence cos c by Snell's law; 0 for total internal reflection.
fn dielectric_cos_transmitted(c: f32, eta: f32) -> f32 {
    return sqrt(max(0.0, 1.0 - (1.0 - c * c) / (eta * eta)));
}

// 1 - F for the microfacet h that takes wo to wi (wi below): the thin wall's transmitted
// cosine is Snell's, a refraction's is wi's own.
fn dielectric_facet_transmittance(eta: f32, thin_walled: bool, wo: vec3f, wi: vec3f, h: vec3f) -> f32 {
    let c = dot(wo, h);
    if thin_walled {
        return dielectric_transmittance(c, dielectric_cos_transmitted(c, eta), eta);
    }
    return dielectric_transmittance(c, -dot(wi, h), eta);
}

// d(h) / d(wi) for refraction: eta^2 |wi.h| / (wo.h + eta wi.h)^2 (Walter eq. 17).
fn dielectric_refraction_jacobian(eta: f32, wo: vec3f, wi: vec3f, h: vec3f) -> f32 {
    let denominator = dot(wo, h) + eta * dot(wi, h);
    return eta * eta * abs(dot(wi, h)) / (denominator * denominator);
}

// f(wo, wi) without the cosine, for wi on either side; 0 for wo below the surface.
fn dielectric_eval(lobe: GgxLobe, eta_in: f32, thin_walled: bool, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z == 0.0 {
        return 0.0;
    }
    let eta = dielectric_safe_eta(eta_in);
    let h = dielectric_half_vector(eta, thin_walled, wo, wi);
    if h.z <= 0.0 {
        return 0.0;
    }
    let single = ggx_lobe_d(lobe, h) * ggx_lobe_visibility(lobe, wo, wi);
    if wi.z > 0.0 {
        return fresnel_dielectric(dot(wo, h), eta) * single;
    }
    let transmittance = dielectric_facet_transmittance(eta, thin_walled, wo, wi, h);
    if thin_walled {
        return transmittance * single;
    }
    // D G2 / (4 |wo.z| |wi.z|) = D V, times 4 |wo.h| |wi.h| / (wo.h + eta wi.h)^2.
    let jacobian = dielectric_refraction_jacobian(eta, wo, wi, h);
    return transmittance * single * 4.0 * dot(wo, h) * jacobian / (eta * eta);
}

// Solid-angle density of dielectric_sample: the visible-normal density D_wo(h) times the
// probability of the branch taken (F or 1 - F) times d(h) / d(wi) (1 / (4 wo.h) for reflection
// and the thin wall's mirrored reflection).
fn dielectric_pdf(lobe: GgxLobe, eta_in: f32, thin_walled: bool, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z == 0.0 {
        return 0.0;
    }
    let eta = dielectric_safe_eta(eta_in);
    let h = dielectric_half_vector(eta, thin_walled, wo, wi);
    if h.z <= 0.0 {
        return 0.0;
    }
    let visible = ggx_lobe_pdf_visible_normal(lobe, wo, h);
    if wi.z > 0.0 {
        return fresnel_dielectric(dot(wo, h), eta) * visible / (4.0 * dot(wo, h));
    }
    let transmittance = dielectric_facet_transmittance(eta, thin_walled, wo, wi, h);
    if thin_walled {
        return transmittance * visible / (4.0 * dot(wo, h));
    }
    return transmittance * visible * dielectric_refraction_jacobian(eta, wo, wi, h);
}

// A visible normal h, then reflection with probability F(wo.h), else refraction (or the thin
// wall's mirrored reflection). The weight f |cos| / pdf is G2 / G1(wo) without D or F, and
// for refraction also the 1 / eta^2 of radiance transport. u_lobe in [0, 1) picks the branch.
fn dielectric_sample(lobe: GgxLobe, eta_in: f32, thin_walled: bool, wo: vec3f, u_lobe: f32, u: vec2f) -> BsdfSample {
    if wo.z <= 0.0 {
        return bsdf_sample_lost();
    }
    let eta = dielectric_safe_eta(eta_in);
    let h = ggx_lobe_sample_visible_normal(lobe, wo, u);
    let cos_o = dot(wo, h);
    let fresnel = fresnel_dielectric(cos_o, eta);
    let reflected = reflect(-wo, h);
    var wi: vec3f;
    var weight: f32;
    if u_lobe < fresnel {
        wi = reflected;
        weight = 1.0;
        if wi.z <= 0.0 {
            return bsdf_sample_lost();
        }
    } else if thin_walled {
        wi = vec3f(reflected.xy, -reflected.z);
        weight = 1.0;
        if wi.z >= 0.0 {
            return bsdf_sample_lost();
        }
    } else {
        // Snell's law at the facet; fresnel < 1 guarantees a real transmitted cosine.
        let cos_t = dielectric_cos_transmitted(cos_o, eta);
        wi = normalize(-wo / eta + (cos_o / eta - cos_t) * h);
        weight = 1.0 / (eta * eta);
        if wi.z >= 0.0 {
            return bsdf_sample_lost();
        }
    }
    // G2 / G1(wo) with the geometry of the mirrored direction for the thin wall (the same |z|).
    weight *= ggx_lobe_g2_over_g1(lobe, wo, wi);
    let pdf = dielectric_pdf(lobe, eta_in, thin_walled, wo, wi);
    if pdf <= 0.0 {
        return bsdf_sample_lost();
    }
    return BsdfSample(wi, vec3f(weight), pdf);
}
