//! GGX lobes that may be anisotropic (KHR_materials_anisotropy): a `GgxLobe` is either the
//! isotropic lobe of microfacet.wgsl at alpha, or the anisotropic GGX of widths alpha_t along
//! a unit direction t in the surface (the local xy plane) and alpha_b along b = z x t, with
//!
//!   D(h)       = 1 / (pi alpha_t alpha_b ((h.t / alpha_t)^2 + (h.b / alpha_b)^2 + h.z^2)^2)
//!   Lambda(w)  = (sqrt(1 + (alpha_t^2 w.t^2 + alpha_b^2 w.b^2) / w.z^2) - 1) / 2
//!
//! (the anisotropic forms of Heitz 2014, "Understanding the Masking-Shadowing Function"; the
//! glTF extension's D and V are the same), the height-correlated G2 and visible-normal
//! sampling by stretching to the alpha = 1 configuration. The extension sets
//! alpha_t = mix(alpha, 1, strength^2) and alpha_b = alpha.
//!
//! Every function branches on `anisotropic`: an isotropic lobe runs exactly the code of
//! microfacet.wgsl, so strength 0 renders bit for bit as before.
#include "microfacet.wgsl"
#include "features.wgsl"

struct GgxLobe {
    // Width along t; equal to alpha_b for an isotropic lobe.
    alpha_t: f32,
    // Width along b; the isotropic alpha.
    alpha_b: f32,
    // Unit anisotropy direction (x, y) in the local frame; b is (-t.y, t.x).
    t: vec2f,
    anisotropic: bool,
}

fn ggx_lobe_isotropic(alpha: f32) -> GgxLobe {
    return GgxLobe(alpha, alpha, vec2f(1.0, 0.0), false);
}

// Whether the lobe is stretched; false in kernels without FEATURE_ANISOTROPY, so that the
// anisotropic paths below are compiled out there.
fn ggx_lobe_is_anisotropic(l: GgxLobe) -> bool {
    return FEATURE_ANISOTROPY && l.anisotropic;
}

// The lobe of glTF perceptual roughness `roughness` with anisotropy `strength` in [0, 1]
// along `direction` (the local xy of a direction in the surface; need not be unit).
fn ggx_lobe(roughness: f32, strength: f32, direction: vec2f) -> GgxLobe {
    let alpha = ggx_alpha(roughness);
    let length_xy = length(direction);
    if !FEATURE_ANISOTROPY || !(strength > 0.0) || !(length_xy > 1e-6) {
        return ggx_lobe_isotropic(alpha);
    }
    let s = min(strength, 1.0);
    return GgxLobe(mix(alpha, 1.0, s * s), alpha, direction / length_xy, true);
}

// w in the anisotropy frame (t, b, z).
fn ggx_lobe_to_frame(l: GgxLobe, w: vec3f) -> vec3f {
    return vec3f(l.t.x * w.x + l.t.y * w.y, l.t.x * w.y - l.t.y * w.x, w.z);
}

// A vector of the anisotropy frame back in the local shading frame.
fn ggx_lobe_from_frame(l: GgxLobe, w: vec3f) -> vec3f {
    return vec3f(l.t.x * w.x - l.t.y * w.y, l.t.y * w.x + l.t.x * w.y, w.z);
}

fn ggx_lobe_d(l: GgxLobe, h: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_d(l.alpha_b, h);
    }
    if h.z <= 0.0 {
        return 0.0;
    }
    let f = ggx_lobe_to_frame(l, h);
    let x = f.x / l.alpha_t;
    let y = f.y / l.alpha_b;
    let t = x * x + y * y + f.z * f.z;
    return 1.0 / (PI * l.alpha_t * l.alpha_b * t * t);
}

// sqrt(w.z^2 + alpha_t^2 w.t^2 + alpha_b^2 w.b^2) = |w.z| (1 + 2 Lambda(w)), the anisotropic
// ggx_lambda_root.
fn ggx_lobe_root(l: GgxLobe, w: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_lambda_root(l.alpha_b, w);
    }
    let f = ggx_lobe_to_frame(l, w);
    let x = l.alpha_t * f.x;
    let y = l.alpha_b * f.y;
    return sqrt(f.z * f.z + x * x + y * y);
}

fn ggx_lobe_visibility(l: GgxLobe, wo: vec3f, wi: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_visibility(l.alpha_b, wo, wi);
    }
    let denominator = abs(wo.z) * ggx_lobe_root(l, wi) + abs(wi.z) * ggx_lobe_root(l, wo);
    if denominator <= 0.0 {
        return 0.0;
    }
    return 0.5 / denominator;
}

fn ggx_lobe_g2_over_g1(l: GgxLobe, wo: vec3f, wi: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_g2_over_g1(l.alpha_b, wo, wi);
    }
    let co = abs(wo.z);
    let ci = abs(wi.z);
    let root_o = ggx_lobe_root(l, wo);
    let denominator = co * ggx_lobe_root(l, wi) + ci * root_o;
    if denominator <= 0.0 {
        return 0.0;
    }
    return ci * (co + root_o) / denominator;
}

// A visible normal for wo (wo.z > 0): rotate into the anisotropy frame, sample there with the
// stretch (alpha_t, alpha_b), rotate back.
fn ggx_lobe_sample_visible_normal(l: GgxLobe, wo: vec3f, u: vec2f) -> vec3f {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_sample_visible_normal(l.alpha_b, wo, u);
    }
    let alpha = vec2f(l.alpha_t, l.alpha_b);
    let h = ggx_sample_visible_normal_stretched(alpha, ggx_lobe_to_frame(l, wo), u);
    return ggx_lobe_from_frame(l, h);
}

// D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z.
fn ggx_lobe_pdf_visible_normal(l: GgxLobe, wo: vec3f, h: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_pdf_visible_normal(l.alpha_b, wo, h);
    }
    if wo.z <= 0.0 {
        return 0.0;
    }
    let g1_over_cos = 2.0 / (wo.z + ggx_lobe_root(l, wo));
    return g1_over_cos * max(0.0, dot(wo, h)) * ggx_lobe_d(l, h);
}

fn ggx_lobe_sample_reflection(l: GgxLobe, wo: vec3f, u: vec2f) -> vec3f {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_sample_reflection(l.alpha_b, wo, u);
    }
    return reflect(-wo, ggx_lobe_sample_visible_normal(l, wo, u));
}

// Solid-angle density of ggx_lobe_sample_reflection: G1(wo) D(h) / (4 wo.z).
fn ggx_lobe_pdf_reflection(l: GgxLobe, wo: vec3f, wi: vec3f) -> f32 {
    if !ggx_lobe_is_anisotropic(l) {
        return ggx_pdf_reflection(l.alpha_b, wo, wi);
    }
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let h = normalize(wo + wi);
    return 0.5 * ggx_lobe_d(l, h) / (wo.z + ggx_lobe_root(l, wo));
}
