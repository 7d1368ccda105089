//! KHR_materials_iridescence: the Fresnel reflectance of a base under a dielectric thin film,
//! as the extension specifies it (Belcour & Barla 2017, "A Practical Extension to Microfacet
//! Theory for the Modeling of Varying Iridescence", in the extension's approximation). The
//! film (index film_ior, thickness in nanometres) lies between the outside (outside_ior) and
//! the base, whose index is read from its reflectance at normal incidence base_f0 (per
//! channel, as if it were a dielectric: a metal's extinction is not known from its colour).
//! Both interfaces reflect by Schlick's approximation, with a phase shift of pi where light
//! meets a denser medium. The light reflected back and forth in the film sums to a spectral
//! reflectance whose Fourier series in the optical path difference (OPD) has the incoherent
//! sum C0 as its constant term; the first two harmonics are integrated against the CIE
//! colour matching functions analytically (the functions fitted by Gaussians in wavenumber,
//! whose Fourier transforms are Gaussians: `thin_film_sensitivity`) and brought to linear
//! Rec. 709 RGB. The constant term is taken as neutral grey, as the extension does.
//! tests/suite/bsdf/iridescence.rs integrates the same series over wavelength numerically.

#include "microfacet.wgsl"

// The spectral fits of the extension: per X, Y, Z, the amplitude, the mean wavenumber (1/m)
// and the variance of a Gaussian in the Fourier domain; X has a second lobe, in the blue.
const FILM_SENSITIVITY_AMPLITUDE: vec3f = vec3f(5.4856e-13, 4.4201e-13, 5.2481e-13);
const FILM_SENSITIVITY_MEAN: vec3f = vec3f(1.6810e6, 1.7953e6, 2.2084e6);
const FILM_SENSITIVITY_VARIANCE: vec3f = vec3f(4.3278e9, 9.3046e9, 6.6121e9);
const FILM_SENSITIVITY_X2: vec3f = vec3f(9.7470e-14, 2.2399e6, 4.5282e9);
// The integral of Y's fit: what makes a flat spectrum's Y 1.
const FILM_SENSITIVITY_NORM: f32 = 1.0685e-7;
// The film fades into the outside medium below this thickness (nanometres), so that a film
// of thickness 0 is no film.
const FILM_FADE_THICKNESS: f32 = 30.0;

// CIE XYZ to linear Rec. 709 RGB.
const XYZ_TO_REC709: mat3x3f = mat3x3f(
    vec3f(3.2404542, -0.9692660, 0.0556434),
    vec3f(-1.5371385, 1.8760108, -0.2040259),
    vec3f(-0.4985314, 0.0415560, 1.0572252),
);

// The colour matching functions' response to cos(2 pi opd nu + shift) over wavenumber nu, in
// RGB: the Fourier transforms of their Gaussian fits at an optical path difference of `opd`
// nanometres, the phase shifted by `shift` per channel.
fn thin_film_sensitivity(opd: f32, shift: vec3f) -> vec3f {
    let phase = 2.0 * PI * opd * 1.0e-9;
    let v = FILM_SENSITIVITY_VARIANCE;
    var xyz = FILM_SENSITIVITY_AMPLITUDE * sqrt(2.0 * PI * v) * cos(FILM_SENSITIVITY_MEAN * phase + shift)
        * exp(-(phase * phase) * v);
    let x2 = FILM_SENSITIVITY_X2;
    xyz.x += x2.x * sqrt(2.0 * PI * x2.z) * cos(x2.y * phase + shift.x) * exp(-(phase * phase) * x2.z);
    return XYZ_TO_REC709 * (xyz / FILM_SENSITIVITY_NORM);
}

// Reflectance at normal incidence between media of indices a and b.
fn film_f0(a: f32, b: f32) -> f32 {
    let r = (a - b) / (a + b);
    return r * r;
}

// The index of a dielectric with reflectance f0 at normal incidence against air.
fn film_ior_from_f0(f0: vec3f) -> vec3f {
    let s = sqrt(clamp(f0, vec3f(0.0), vec3f(0.9999)));
    return (1.0 + s) / (1.0 - s);
}

// The reflectance of the filmed base seen at cos theta_1 = `cos_outside` from the outside.
fn iridescent_fresnel(outside_ior: f32, film_ior_in: f32, base_f0: vec3f, thickness: f32, cos_outside: f32) -> vec3f {
    let c1 = clamp(cos_outside, 0.0, 1.0);
    let film_ior = mix(outside_ior, film_ior_in, smoothstep(0.0, FILM_FADE_THICKNESS, thickness));
    // Snell's law into the film; beyond the critical angle the film reflects everything.
    let ratio = outside_ior / film_ior;
    let cos2_squared = 1.0 - ratio * ratio * (1.0 - c1 * c1);
    if cos2_squared <= 0.0 {
        return vec3f(1.0);
    }
    let c2 = sqrt(cos2_squared);
    // The outside-film interface, from both sides, and the light it lets in and out again.
    let r12 = fresnel_schlick(vec3f(film_f0(film_ior, outside_ior)), vec3f(1.0), c1).x;
    let t121 = 1.0 - r12;
    let phi12 = select(0.0, PI, film_ior < outside_ior);
    let phi21 = PI - phi12;
    // The film-base interface.
    let base_ior = film_ior_from_f0(base_f0);
    let r1 = (base_ior - film_ior) / (base_ior + film_ior);
    let r23 = fresnel_schlick(r1 * r1, vec3f(1.0), c2);
    let phi23 = select(vec3f(0.0), vec3f(PI), base_ior < vec3f(film_ior));
    let opd = 2.0 * film_ior * thickness * c2;
    let phi = phi21 + phi23;
    // The series: C0 (the incoherent sum) and the harmonics m = 1, 2.
    let r123_squared = clamp(r12 * r23, vec3f(1e-5), vec3f(0.9999));
    let r123 = sqrt(r123_squared);
    let rs = t121 * t121 * r23 / (1.0 - r123_squared);
    let c_1 = (rs - t121) * r123;
    let c_2 = c_1 * r123;
    let first = c_1 * 2.0 * thin_film_sensitivity(opd, phi);
    let second = c_2 * 2.0 * thin_film_sensitivity(2.0 * opd, 2.0 * phi);
    return max(r12 + rs + first + second, vec3f(0.0));
}
