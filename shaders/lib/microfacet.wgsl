//! The GGX (Trowbridge-Reitz) microfacet model in the local shading frame (+z = normal):
//! the normal distribution D, the Smith masking function (Lambda, G1) and the height-correlated
//! masking-shadowing G2 (Heitz 2014, "Understanding the Masking-Shadowing Function", eqs. 72,
//! 99), sampling of visible normals by spherical caps (Dupuy & Benyoub 2023, "Sampling Visible
//! GGX Normals with Spherical Caps") and the Fresnel terms: Schlick's approximation with F0 and
//! F90 (Schlick 1994) and the exact unpolarised dielectric Fresnel equations.
//!
//! Directions are unit vectors pointing away from the surface; every function takes the
//! roughness as alpha (the GGX width, glTF's roughness squared).
#include "sampling.wgsl"

// The smallest GGX alpha. Reflection directions are reconstructed from half vectors in f32
// (relative error ~6e-8 per component); D changes by about 4 * error / alpha relative, so at
// alpha = 1e-3 a sampled direction's pdf and value survive the round trip to ~1e-4, while the
// lobe (about a milliradian wide) already renders as a mirror.
const GGX_ALPHA_MIN: f32 = 1e-3;

// glTF's perceptual roughness in [0, 1] to the GGX alpha (roughness squared, clamped).
fn ggx_alpha(roughness: f32) -> f32 {
    let r = clamp(roughness, 0.0, 1.0);
    return max(r * r, GGX_ALPHA_MIN);
}

// D(h) = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2), written with x^2 + y^2 in place of
// 1 - (n.h)^2 so the peak of a narrow lobe does not cancel catastrophically.
fn ggx_d(alpha: f32, h: vec3f) -> f32 {
    if h.z <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let t = (h.x * h.x + h.y * h.y) / a2 + h.z * h.z;
    return 1.0 / (PI * a2 * t * t);
}

// sqrt(alpha^2 + (1 - alpha^2) cos^2) for a unit w, again without 1 - cos^2.
fn ggx_lambda_root(alpha: f32, w: vec3f) -> f32 {
    return sqrt(w.z * w.z + alpha * alpha * (w.x * w.x + w.y * w.y));
}

// Smith Lambda(w) = (sqrt(1 + alpha^2 tan^2 theta) - 1) / 2 (Heitz 2014, eq. 72), written as
// s / (2 (sqrt(1 + s) + 1)) with s = alpha^2 tan^2 theta, which does not cancel for small s.
fn ggx_lambda(alpha: f32, w: vec3f) -> f32 {
    let c2 = w.z * w.z;
    if c2 == 0.0 {
        return 3.0e38;
    }
    let s = alpha * alpha * (w.x * w.x + w.y * w.y) / c2;
    return 0.5 * s / (sqrt(1.0 + s) + 1.0);
}

// G1(w) = 1 / (1 + Lambda(w)) = 2 |cos| / (|cos| + sqrt(alpha^2 + (1 - alpha^2) cos^2)).
fn ggx_g1(alpha: f32, w: vec3f) -> f32 {
    let c = abs(w.z);
    return 2.0 * c / (c + ggx_lambda_root(alpha, w));
}

// Height-correlated G2 = 1 / (1 + Lambda(wo) + Lambda(wi)) (Heitz 2014, eq. 99), in the form
// the glTF specification gives: 2 |n.o| |n.i| / (|n.o| root(i) + |n.i| root(o)).
fn ggx_g2(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    let co = abs(wo.z);
    let ci = abs(wi.z);
    let denominator = co * ggx_lambda_root(alpha, wi) + ci * ggx_lambda_root(alpha, wo);
    if denominator <= 0.0 {
        return 0.0;
    }
    return 2.0 * co * ci / denominator;
}

// The glTF specification's visibility V = G2 / (4 |n.o| |n.i|), finite at grazing angles.
fn ggx_visibility(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    let denominator = abs(wo.z) * ggx_lambda_root(alpha, wi) + abs(wi.z) * ggx_lambda_root(alpha, wo);
    if denominator <= 0.0 {
        return 0.0;
    }
    return 0.5 / denominator;
}

// G2(wo, wi) / G1(wo), the weight of a reflection sampled from visible normals (without
// Fresnel): |n.i| (|n.o| + root(o)) / (|n.o| root(i) + |n.i| root(o)), finite at grazing wo.
fn ggx_g2_over_g1(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    let co = abs(wo.z);
    let ci = abs(wi.z);
    let root_o = ggx_lambda_root(alpha, wo);
    let denominator = co * ggx_lambda_root(alpha, wi) + ci * root_o;
    if denominator <= 0.0 {
        return 0.0;
    }
    return ci * (co + root_o) / denominator;
}

// The single-scattering GGX reflection lobe without Fresnel: D(h) V(wo, wi), for wo and wi
// above the surface (0 otherwise). h = normalize(wo + wi) has wo.h = wi.h > 0 there.
fn ggx_reflection(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let h = normalize(wo + wi);
    return ggx_d(alpha, h) * ggx_visibility(alpha, wo, wi);
}

// A visible normal for the view wo (wo.z > 0): stretch wo to the alpha = 1 configuration,
// sample the spherical cap of directions c with c.z >= -wo.z and take h = wo + c (whose
// distribution there is the visible-normal distribution of the unit hemisphere), unstretch.
fn ggx_sample_visible_normal(alpha: f32, wo: vec3f, u: vec2f) -> vec3f {
    return ggx_sample_visible_normal_stretched(vec2f(alpha), wo, u);
}

// The same with the widths alpha.x along x and alpha.y along y (anisotropic_ggx.wgsl): the
// stretch by (alpha.x, alpha.y) maps the anisotropic configuration to the alpha = 1 one just
// as well (Heitz 2018, "Sampling the GGX Distribution of Visible Normals").
fn ggx_sample_visible_normal_stretched(alpha: vec2f, wo: vec3f, u: vec2f) -> vec3f {
    let wo_std = normalize(vec3f(alpha.x * wo.x, alpha.y * wo.y, wo.z));
    let phi = 2.0 * PI * u.x;
    let z = (1.0 - u.y) * (1.0 + wo_std.z) - wo_std.z;
    let sin_theta = sqrt(clamp(1.0 - z * z, 0.0, 1.0));
    let h_std = vec3f(sin_theta * cos(phi), sin_theta * sin(phi), z) + wo_std;
    return normalize(vec3f(alpha.x * h_std.x, alpha.y * h_std.y, max(h_std.z, 0.0)));
}

// The visible-normal density D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z (Heitz 2014, eq. 38).
fn ggx_pdf_visible_normal(alpha: f32, wo: vec3f, h: vec3f) -> f32 {
    if wo.z <= 0.0 {
        return 0.0;
    }
    // G1(wo) / wo.z = 2 / (wo.z + root(wo)): finite as wo.z goes to 0.
    let g1_over_cos = 2.0 / (wo.z + ggx_lambda_root(alpha, wo));
    return g1_over_cos * max(0.0, dot(wo, h)) * ggx_d(alpha, h);
}

// A reflection direction from a visible normal; it may point below the surface (wi.z <= 0),
// which the caller treats as a lost sample.
fn ggx_sample_reflection(alpha: f32, wo: vec3f, u: vec2f) -> vec3f {
    let h = ggx_sample_visible_normal(alpha, wo, u);
    return reflect(-wo, h);
}

// Solid-angle density of ggx_sample_reflection: D_wo(h) / (4 wo.h) = G1(wo) D(h) / (4 wo.z).
// Over the upper hemisphere it integrates to the fraction of samples that stay above it.
fn ggx_pdf_reflection(alpha: f32, wo: vec3f, wi: vec3f) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let h = normalize(wo + wi);
    return 0.5 * ggx_d(alpha, h) / (wo.z + ggx_lambda_root(alpha, wo));
}

// (1 - |cos|)^5, Schlick's interpolation weight.
fn schlick_weight(cos_theta: f32) -> f32 {
    let m = clamp(1.0 - abs(cos_theta), 0.0, 1.0);
    let m2 = m * m;
    return m2 * m2 * m;
}

// Schlick's Fresnel F0 + (F90 - F0) (1 - |cos|)^5.
fn fresnel_schlick(f0: vec3f, f90: vec3f, cos_theta: f32) -> vec3f {
    return f0 + (f90 - f0) * schlick_weight(cos_theta);
}

// Reflectance at normal incidence of an interface with relative index of refraction ior.
fn f0_from_ior(ior: f32) -> f32 {
    let r = (ior - 1.0) / (ior + 1.0);
    return r * r;
}

// The exact Fresnel reflectance of a dielectric interface for unpolarised light. cos_theta_i
// is measured on the side the light arrives from when positive; eta = n_transmitted /
// n_incident for that side (a negative cosine swaps the sides). Total internal reflection
// gives 1.
fn fresnel_dielectric(cos_theta_i: f32, eta: f32) -> f32 {
    var c = clamp(cos_theta_i, -1.0, 1.0);
    var e = eta;
    if c < 0.0 {
        c = -c;
        e = 1.0 / e;
    }
    let sin2_t = (1.0 - c * c) / (e * e);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let ct = sqrt(1.0 - sin2_t);
    let r_perpendicular = (c - e * ct) / (c + e * ct);
    let r_parallel = (e * c - ct) / (e * c + ct);
    return 0.5 * (r_perpendicular * r_perpendicular + r_parallel * r_parallel);
}
