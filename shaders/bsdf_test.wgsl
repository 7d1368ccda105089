//! A test kernel for the BSDFs: for a list of cases (a material, a lobe of it and wo) it draws
//! samples, evaluates f and the pdf at given directions, or integrates them over cells of the
//! hemisphere, so tests can check the WGSL code itself. One invocation per work item.
#include "lib/bsdf.wgsl"
#include "lib/lambert.wgsl"
#include "lib/ggx_schlick.wgsl"
#include "lib/gltf_bsdf.wgsl"
#include "lib/gltf_layers.wgsl"
#include "lib/rng.wgsl"

// BsdfTestCase.lobe: which BSDF of the case's material to use.
const LOBE_LAMBERT: u32 = 0u;
// GGX with Schlick Fresnel from f0 = base colour to f90 = 1.
const LOBE_CONDUCTOR: u32 = 1u;
// The dielectric layer alone: GGX with the material's dielectric f0 and f90.
const LOBE_DIELECTRIC: u32 = 2u;
// pbr_eval / pbr_pdf / pbr_sample.
const LOBE_PBR: u32 = 3u;
// The rough dielectric interface alone (dielectric_bsdf.wgsl) at the material's roughness and
// pbr_glass_eta, thin-walled as the material says; untinted.
const LOBE_DIELECTRIC_BSDF: u32 = 10u;
// gltf_layers.wgsl: the sheen lobe alone (cosine sampled), the clearcoat lobe alone (blend
// included) and the layered material_eval / material_pdf / material_sample.
const LOBE_SHEEN: u32 = 20u;
const LOBE_CLEARCOAT: u32 = 21u;
const LOBE_MATERIAL: u32 = 22u;

// BsdfTestParams.mode.
// Per item, `samples` samples: each writes (wi, pdf), (weight, 0) at item * samples + k.
const MODE_SAMPLE: u32 = 0u;
// Per item, `samples` samples: writes (sum of weights, lost count), (sum of squared weights,
// 0) and adds every sample to the case's histogram: grid_z x grid_phi cells uniform in
// cos theta over [0, 1] (over [-1, 1] with `sphere`) and phi over [-pi, pi), then one cell
// for lost samples.
const MODE_SAMPLE_STATS: u32 = 1u;
// Per item: writes (f(wo, wi), pdf(wo, wi)), (f * wi.z / pdf, 0).
const MODE_EVAL: u32 = 2u;
// Per item: composite Simpson with n x n intervals over a cell of (sqrt(1 - cos theta), phi):
// writes (int f |cos|, int pdf) over its solid angle, (0). A cell of negative u is below the
// surface, in (-sqrt(1 + cos theta), phi).
const MODE_INTEGRATE: u32 = 3u;
// Per item: writes (fresnel_dielectric(cos, eta), fresnel_schlick with f0 from eta, 0, 0), (0).
const MODE_FRESNEL: u32 = 4u;
// Per item, at the case's alpha: writes (Lambda(wo), G1(wo), G2(wo, wi), G2 / G1),
// (V(wo, wi), D V, D_wo(h) / (4 wo.h), ggx_pdf_reflection) with h = normalize(wo + wi).
const MODE_MICROFACET: u32 = 5u;
// Per item, the case's material seen from the case's wo: writes (material_pass_through,
// material_pass_probability), (0).
const MODE_PASS_THROUGH: u32 = 6u;
// Per item: writes (iridescent_fresnel(1, film ior, base f0, thickness, cos), 0), (0) with
// wo.xyz = base f0 and arg = (cos theta, film ior, thickness in nanometres, 0).
const MODE_IRIDESCENCE: u32 = 7u;

struct BsdfTestCase {
    material: PbrParams,
    wo: vec3f,
    lobe: u32,
}

struct BsdfTestItem {
    // MODE_EVAL, MODE_MICROFACET: xyz = wo.
    wo: vec4f,
    // MODE_EVAL, MODE_MICROFACET: xyz = wi. MODE_INTEGRATE: the cell's (centre u, half height, centre phi,
    // half width), u = sqrt(1 - cos theta). MODE_FRESNEL: (cos, eta).
    arg: vec4f,
    case_index: u32,
    // Sampling modes: the first sample's index; sample k of case c draws its numbers from
    // the PCG stream rng_for_sample(c, first_sample + k, seed).
    first_sample: u32,
    _pad0: u32,
    _pad1: u32,
}

struct BsdfTestParams {
    mode: u32,
    item_count: u32,
    // Samples per item (sampling modes).
    samples: u32,
    seed: u32,
    grid_z: u32,
    grid_phi: u32,
    // Simpson intervals per side (even).
    simpson_n: u32,
    // MODE_SAMPLE_STATS: nonzero = histogram cells over the whole sphere of directions.
    sphere: u32,
}

@group(0) @binding(0) var<storage, read> cases: array<BsdfTestCase>;
@group(0) @binding(1) var<storage, read> items: array<BsdfTestItem>;
@group(0) @binding(2) var<storage, read_write> results: array<vec4f>;
@group(0) @binding(3) var<storage, read_write> histogram: array<atomic<u32>>;
var<immediate> test_params: BsdfTestParams;

fn lobe_eval(c: BsdfTestCase, wo: vec3f, wi: vec3f) -> vec3f {
    let lobe = pbr_ggx_lobe(c.material);
    switch c.lobe {
        case LOBE_LAMBERT: {
            return lambert_eval(c.material.base_color, wo, wi);
        }
        case LOBE_CONDUCTOR: {
            return ggx_schlick_eval(c.material.base_color, vec3f(1.0), lobe, wo, wi);
        }
        case LOBE_DIELECTRIC: {
            let f90 = vec3f(pbr_dielectric_f90(c.material));
            return ggx_schlick_eval(pbr_dielectric_f0(c.material), f90, lobe, wo, wi);
        }
        case LOBE_DIELECTRIC_BSDF: {
            let m = c.material;
            return vec3f(dielectric_eval(lobe, pbr_glass_eta(m), m.thin_walled != 0u, wo, wi));
        }
        case LOBE_SHEEN: {
            return material_sheen_eval(c.material, wo, wi);
        }
        case LOBE_CLEARCOAT: {
            return material_clearcoat_eval(c.material, wo, wi);
        }
        case LOBE_MATERIAL: {
            return material_eval(c.material, wo, wi);
        }
        default: {
            return pbr_eval(c.material, wo, wi);
        }
    }
}

fn lobe_pdf(c: BsdfTestCase, wo: vec3f, wi: vec3f) -> f32 {
    switch c.lobe {
        case LOBE_LAMBERT: {
            return lambert_pdf(wo, wi);
        }
        case LOBE_CONDUCTOR, LOBE_DIELECTRIC: {
            return ggx_schlick_pdf(pbr_ggx_lobe(c.material), wo, wi);
        }
        case LOBE_DIELECTRIC_BSDF: {
            let m = c.material;
            return dielectric_pdf(pbr_ggx_lobe(m), pbr_glass_eta(m), m.thin_walled != 0u, wo, wi);
        }
        case LOBE_SHEEN: {
            return sheen_pdf(wo, wi);
        }
        case LOBE_CLEARCOAT: {
            let m = c.material;
            return clearcoat_pdf(m.clearcoat_roughness, m.clearcoat_normal, wo, wi);
        }
        case LOBE_MATERIAL: {
            return material_pdf(c.material, wo, wi);
        }
        default: {
            return pbr_pdf(c.material, wo, wi);
        }
    }
}

fn lobe_sample(c: BsdfTestCase, u_lobe: f32, u: vec2f) -> BsdfSample {
    let lobe = pbr_ggx_lobe(c.material);
    switch c.lobe {
        case LOBE_LAMBERT: {
            return lambert_sample(c.material.base_color, c.wo, u);
        }
        case LOBE_CONDUCTOR: {
            return ggx_schlick_sample(c.material.base_color, vec3f(1.0), lobe, c.wo, u);
        }
        case LOBE_DIELECTRIC: {
            let f90 = vec3f(pbr_dielectric_f90(c.material));
            return ggx_schlick_sample(pbr_dielectric_f0(c.material), f90, lobe, c.wo, u);
        }
        case LOBE_DIELECTRIC_BSDF: {
            let m = c.material;
            return dielectric_sample(lobe, pbr_glass_eta(m), m.thin_walled != 0u, c.wo, u_lobe, u);
        }
        case LOBE_SHEEN, LOBE_CLEARCOAT: {
            return layer_lobe_sample(c, u);
        }
        case LOBE_MATERIAL: {
            return material_sample(c.material, c.wo, u_lobe, u);
        }
        default: {
            return pbr_sample(c.material, c.wo, u_lobe, u);
        }
    }
}

// The clearcoat lobe's own sample; the sheen lobe's direction, weighted by the material's
// sheen (its colour and normalisation, material_sheen_eval) rather than the bare lobe.
fn layer_lobe_sample(c: BsdfTestCase, u: vec2f) -> BsdfSample {
    let m = c.material;
    if c.lobe == LOBE_CLEARCOAT {
        return clearcoat_sample(m.clearcoat, m.clearcoat_roughness, m.clearcoat_normal, c.wo, u);
    }
    let s = sheen_sample(sheen_alpha(m.sheen_roughness), c.wo, u);
    if s.pdf <= 0.0 {
        return s;
    }
    return BsdfSample(s.wi, lobe_eval(c, c.wo, s.wi) * (s.wi.z / s.pdf), s.pdf);
}

fn draw(case_index: u32, sample_index: u32) -> BsdfSample {
    var rng = rng_for_sample(case_index, sample_index, test_params.seed);
    let u_lobe = rng_next_f32(&rng);
    let u = rng_next_2d(&rng);
    return lobe_sample(cases[case_index], u_lobe, u);
}

// Cells uniform in z = cos theta over [0, 1] (or [-1, 1]) and in phi over [-pi, pi).
fn histogram_cell(wi: vec3f) -> u32 {
    let p = test_params;
    let z = select(wi.z, 0.5 * (wi.z + 1.0), p.sphere != 0u);
    let iz = min(u32(max(z, 0.0) * f32(p.grid_z)), p.grid_z - 1u);
    let phi = atan2(wi.y, wi.x) + PI;
    let iphi = min(u32(phi * (0.5 * INV_PI) * f32(p.grid_phi)), p.grid_phi - 1u);
    return iz * p.grid_phi + iphi;
}

fn sample_stats(index: u32, item: BsdfTestItem) {
    let p = test_params;
    let cells = p.grid_z * p.grid_phi + 1u;
    var sum = vec3f(0.0);
    var sum_sq = vec3f(0.0);
    var lost = 0u;
    for (var k = 0u; k < p.samples; k++) {
        let s = draw(item.case_index, item.first_sample + k);
        var cell = cells - 1u;
        if s.pdf > 0.0 {
            cell = histogram_cell(s.wi);
            sum += s.weight;
            sum_sq += s.weight * s.weight;
        } else {
            lost += 1u;
        }
        atomicAdd(&histogram[item.case_index * cells + cell], 1u);
    }
    results[2u * index] = vec4f(sum, f32(lost));
    results[2u * index + 1u] = vec4f(sum_sq, 0.0);
}

fn simpson_weight(i: u32, n: u32) -> f32 {
    if i == 0u || i == n {
        return 1.0;
    }
    return select(2.0, 4.0, (i & 1u) == 1u);
}

// The cell is given in (u, phi) with u = sqrt(1 - cos theta), where dz = 2 u du: unlike
// cos theta, u resolves lobes around the normal smoothly (sin theta = u sqrt(2 - u^2)). It
// comes as its centre and half widths, (u, half u, phi, half phi), so that the small
// rectangles of adaptive refinement keep their exact size in f32. Nodes on the horizon are
// evaluated just above it (below it, for cells below): the pdf of a GGX lobe does not vanish
// there, and the value on the other side (0) would make the integrand jump at the edge of the
// domain.
fn integrate(c: BsdfTestCase, cell: vec4f) -> vec4f {
    let n = test_params.simpson_n;
    let du = 2.0 * cell.y / f32(n);
    let dphi = 2.0 * cell.w / f32(n);
    var sum = vec4f(0.0);
    let below = cell.x < 0.0;
    for (var i = 0u; i <= n; i++) {
        let u = abs(cell.x + (f32(i) - 0.5 * f32(n)) * du);
        var z = max(1.0 - u * u, 1e-7);
        if below {
            z = min(u * u - 1.0, -1e-7);
        }
        let r = u * sqrt(max(0.0, 2.0 - u * u));
        var row = vec4f(0.0);
        for (var j = 0u; j <= n; j++) {
            let phi = cell.z + (f32(j) - 0.5 * f32(n)) * dphi;
            let wi = vec3f(r * cos(phi), r * sin(phi), z);
            let value = vec4f(lobe_eval(c, c.wo, wi) * abs(z), lobe_pdf(c, c.wo, wi));
            row += simpson_weight(j, n) * value;
        }
        sum += (simpson_weight(i, n) * 2.0 * u) * row;
    }
    return sum * (du * dphi / 9.0);
}

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let p = test_params;
    if id.x >= p.item_count {
        return;
    }
    let item = items[id.x];
    switch p.mode {
        case MODE_SAMPLE: {
            for (var k = 0u; k < p.samples; k++) {
                let s = draw(item.case_index, item.first_sample + k);
                let at = 2u * (id.x * p.samples + k);
                results[at] = vec4f(s.wi, s.pdf);
                results[at + 1u] = vec4f(s.weight, 0.0);
            }
        }
        case MODE_SAMPLE_STATS: {
            sample_stats(id.x, item);
        }
        case MODE_EVAL: {
            let c = cases[item.case_index];
            let wo = item.wo.xyz;
            let wi = item.arg.xyz;
            let f = lobe_eval(c, wo, wi);
            let pdf = lobe_pdf(c, wo, wi);
            results[2u * id.x] = vec4f(f, pdf);
            results[2u * id.x + 1u] = vec4f(select(vec3f(0.0), f * abs(wi.z) / pdf, pdf > 0.0), 0.0);
        }
        case MODE_INTEGRATE: {
            results[2u * id.x] = integrate(cases[item.case_index], item.arg);
            results[2u * id.x + 1u] = vec4f(0.0);
        }
        case MODE_MICROFACET: {
            let alpha = ggx_alpha(cases[item.case_index].material.roughness);
            let wo = item.wo.xyz;
            let wi = item.arg.xyz;
            let h = normalize(wo + wi);
            results[2u * id.x] = vec4f(
                ggx_lambda(alpha, wo),
                ggx_g1(alpha, wo),
                ggx_g2(alpha, wo, wi),
                ggx_g2_over_g1(alpha, wo, wi),
            );
            results[2u * id.x + 1u] = vec4f(
                ggx_visibility(alpha, wo, wi),
                ggx_reflection(alpha, wo, wi),
                ggx_pdf_visible_normal(alpha, wo, h) / (4.0 * dot(wo, h)),
                ggx_pdf_reflection(alpha, wo, wi),
            );
        }
        case MODE_IRIDESCENCE: {
            let a = item.arg;
            results[2u * id.x] = vec4f(iridescent_fresnel(1.0, a.y, item.wo.xyz, a.z, a.x), 0.0);
            results[2u * id.x + 1u] = vec4f(0.0);
        }
        case MODE_PASS_THROUGH: {
            let c = cases[item.case_index];
            let through = material_pass_through(c.material, c.wo);
            results[2u * id.x] = vec4f(through, material_pass_probability(c.material, c.wo, through));
            results[2u * id.x + 1u] = vec4f(0.0);
        }
        default: {
            let c = item.arg.x;
            let eta = item.arg.y;
            let schlick = fresnel_schlick(vec3f(f0_from_ior(eta)), vec3f(1.0), c).x;
            results[2u * id.x] = vec4f(fresnel_dielectric(c, eta), schlick, 0.0, 0.0);
            results[2u * id.x + 1u] = vec4f(0.0);
        }
    }
}
