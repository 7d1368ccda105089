//! Light sampling for next-event estimation: every emissive triangle and punctual light is
//! one light, chosen in proportion to its power through an alias table (Walker 1977, Vose
//! 1991); area lights are then sampled uniformly by area, the environment map by its own
//! distribution. Each triangle's selection probability (`triangle_light_pmf`, and
//! `Environment.pmf` the environment's) weighs BSDF-sampled hits by MIS. An area
//! light's power is estimated on the host (emissive textures averaged coarsely); its radiance
//! at the sampled point is evaluated exactly, texture included.
//!
//! The three are rows of the light table after the environment map's texels
//! (environment.wgsl `light_table`; src/lower/lights.rs `table_parts`), so a scene's lights
//! are not bounded by one storage binding: the alias entries two to a row, then each light in
//! four rows (Light's members in order), then the triangles' probabilities four to a row.
//! Where each region starts follows from the map's size and the number of lights
//! (`light_rows`).
#include "scene.wgsl"
#include "environment.wgsl"
#include "surface.wgsl"
#include "features.wgsl"

const LIGHT_AREA: u32 = 0u;
const LIGHT_POINT: u32 = 1u;
const LIGHT_SPOT: u32 = 2u;
const LIGHT_DIRECTIONAL: u32 = 3u;
const LIGHT_ENVIRONMENT: u32 = 4u;

struct Light {
    // xyz: position (point, spot); w: area (area lights).
    position: vec4f,
    // xyz: direction the light travels (spot, directional); w: range, 0 = unlimited (point,
    // spot), or 1 where an area light's emission is textured.
    direction: vec4f,
    // rgb: emitted radiance (area; with a texture its mean over the triangle, and the sample
    // evaluates the texture at its point), intensity in W/sr (point, spot) or irradiance in
    // W/m^2 (directional); w: probability of choosing this light.
    emission: vec4f,
    kind: u32,
    // Leaf-order triangle index of an area light.
    triangle: u32,
    cos_inner: f32,
    cos_outer: f32,
}

// One alias-table entry: keep index i when the uniform fraction is below `threshold`, else take `other`.
struct AliasEntry {
    threshold: f32,
    other: u32,
}

// Where the light table's regions start, and how many lights there are.
struct LightRows {
    alias_entries: u32,
    lights: u32,
    triangles: u32,
    count: u32,
}

// The regions of a scene of `count` lights (frame.light_count) under `env`: the alias entries
// after the map's texels, the lights after ceil(count / 2) rows of them.
fn light_rows(count: u32, env: Environment) -> LightRows {
    let alias_entries = env.width * env.height;
    let lights = alias_entries + (count + 1u) / 2u;
    return LightRows(alias_entries, lights, lights + 4u * count, count);
}

fn light_row(i: u32) -> vec4u {
    return textureLoad(light_table, table_texel(i), table_layer(i));
}

fn alias_entry(rows: LightRows, i: u32) -> AliasEntry {
    let row = light_row(rows.alias_entries + i / 2u);
    let entry = select(row.xy, row.zw, (i & 1u) != 0u);
    return AliasEntry(bitcast<f32>(entry.x), entry.y);
}

fn light_at(rows: LightRows, index: u32) -> Light {
    let first = rows.lights + 4u * index;
    let r3 = light_row(first + 3u);
    return Light(
        bitcast<vec4f>(light_row(first)),
        bitcast<vec4f>(light_row(first + 1u)),
        bitcast<vec4f>(light_row(first + 2u)),
        r3.x,
        r3.y,
        bitcast<f32>(r3.z),
        bitcast<f32>(r3.w),
    );
}

// The probability of choosing leaf-order triangle `prim` as a light.
fn triangle_light_pmf(rows: LightRows, prim: u32) -> f32 {
    let row = light_row(rows.triangles + prim / 4u);
    return bitcast<f32>(row[prim & 3u]);
}

struct LightSample {
    // Unit direction from the shading point toward the light.
    wi: vec3f,
    // Distance to the sampled point (3e38 for directional lights and the environment).
    distance: f32,
    // Radiance (area) or the incident radiance-like term I / r^2, E (punctual), before the pdf.
    value: vec3f,
    // Solid-angle pdf, including the selection probability; for delta lights only the
    // selection probability.
    pdf: f32,
    is_delta: bool,
}

// u: a uniform number selecting the light; rows.count > 0.
fn choose_light(rows: LightRows, u: f32) -> u32 {
    let x = u * f32(rows.count);
    let i = min(u32(x), rows.count - 1u);
    let entry = alias_entry(rows, i);
    return select(entry.other, i, x - f32(i) < entry.threshold);
}

// The glTF range attenuation the KHR_lights_punctual spec recommends: smooth to zero at range.
fn range_falloff(distance: f32, range: f32) -> f32 {
    if range <= 0.0 {
        return 1.0;
    }
    let r = distance / range;
    return clamp(1.0 - r * r * r * r, 0.0, 1.0);
}

// The KHR_lights_punctual spot cone: a squared linear ramp from the outer to the inner cone.
fn spot_falloff(light: Light, wi: vec3f) -> f32 {
    let cd = dot(-wi, light.direction.xyz);
    let scale = 1.0 / max(0.001, light.cos_inner - light.cos_outer);
    let t = clamp((cd - light.cos_outer) * scale, 0.0, 1.0);
    return t * t;
}

// Samples light `index` as seen from point p; u: two uniform numbers for area (and
// environment) sampling. value = 0 when the light cannot reach p (its back face, outside its
// cone or range). Each kind of light is behind its feature: a kernel for a scene without
// that kind compiles its code out (pdf 0 there, as no light of the scene is of that kind).
fn sample_light(rows: LightRows, index: u32, p: vec3f, u: vec2f, env: Environment) -> LightSample {
    let light = light_at(rows, index);
    let pmf = light.emission.w;
    var s = LightSample(vec3f(0.0, 0.0, 1.0), 0.0, vec3f(0.0), 0.0, true);
    if FEATURE_ENVIRONMENT_MAP && light.kind == LIGHT_ENVIRONMENT {
        let e = env_sample(env, u);
        s.wi = e.wi;
        s.distance = 3.0e38;
        s.is_delta = false;
        if e.pdf > 0.0 {
            s.value = e.radiance;
            s.pdf = pmf * e.pdf;
        }
        return s;
    }
    if FEATURE_AREA_LIGHTS && light.kind == LIGHT_AREA {
        let v = triangle_verts(light.triangle);
        // Uniform point on the triangle (pbrt-v4 4.10; Osada et al. 2002).
        let su = sqrt(u.x);
        let b0 = 1.0 - su;
        let b1 = u.y * su;
        let q = b0 * v.p0.xyz + b1 * v.p1.xyz + (1.0 - b0 - b1) * v.p2.xyz;
        let n = normalize(cross(v.p1.xyz - v.p0.xyz, v.p2.xyz - v.p0.xyz));
        let d = q - p;
        let dist2 = dot(d, d);
        s.distance = sqrt(dist2);
        s.wi = d / s.distance;
        s.is_delta = false;
        let cos_light = dot(-s.wi, n);
        // Emission is one-sided, like the hit itself.
        if cos_light > 0.0 && dist2 > 0.0 {
            s.value = light.emission.xyz;
            // A textured emitter's radiance at the sampled point.
            if FEATURE_TEXTURES {
                if light.direction.w > 0.0 {
                    s.value = emission_at(light.triangle, b1, 1.0 - b0 - b1);
                }
            }
            // A cut-out or blended emitter emits only as much as it is there.
            if FEATURE_ALPHA_TEST && v.p0.w != 0.0 {
                s.value *= alpha_coverage(light.triangle, b1, 1.0 - b0 - b1);
            }
            s.pdf = pmf * dist2 / (cos_light * light.position.w);
        }
        return s;
    }
    if !FEATURE_PUNCTUAL_LIGHTS {
        return s;
    }
    s.pdf = pmf;
    if light.kind == LIGHT_DIRECTIONAL {
        s.wi = -light.direction.xyz;
        s.distance = 3.0e38;
        s.value = light.emission.xyz;
        return s;
    }
    let d = light.position.xyz - p;
    let dist2 = dot(d, d);
    s.distance = sqrt(dist2);
    s.wi = d / s.distance;
    var falloff = range_falloff(s.distance, light.direction.w) / dist2;
    if light.kind == LIGHT_SPOT {
        falloff *= spot_falloff(light, s.wi);
    }
    s.value = light.emission.xyz * falloff;
    return s;
}

// Solid-angle pdf of next-event estimation having chosen the point a ray from `origin` hit
// on leaf-order triangle `prim` at distance t (unit direction dir), for MIS.
fn light_pdf_of_hit(rows: LightRows, prim: u32, dir: vec3f, t: f32) -> f32 {
    if !FEATURE_AREA_LIGHTS {
        return 0.0;
    }
    let pmf = triangle_light_pmf(rows, prim);
    if pmf <= 0.0 {
        return 0.0;
    }
    let v = triangle_verts(prim);
    let c = cross(v.p1.xyz - v.p0.xyz, v.p2.xyz - v.p0.xyz);
    let area = 0.5 * length(c);
    let cos_light = abs(dot(dir, normalize(c)));
    if cos_light <= 0.0 || area <= 0.0 {
        return 0.0;
    }
    return pmf * t * t / (cos_light * area);
}
