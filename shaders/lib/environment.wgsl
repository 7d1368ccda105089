//! The environment map: an equirectangular (latitude-longitude) HDR image around the scene,
//! looked up bilinearly and importance sampled by a piecewise-constant 2D distribution over
//! its texels (marginal over rows, conditional over columns; pbrt-v4 A.5), sin(theta)
//! weighted so that sampling follows the radiance per solid angle. Mirrored on the host by
//! src/lower/environment.rs, which builds the tables.
//!
//! Lat-long convention (three.js, the glTF sample viewer): for a direction d in the map's
//! frame (+Y up), u = 0.5 + atan2(d.z, d.x) / 2pi, v = acos(d.y) / pi, row 0 at the zenith,
//! texel (x, y) centred at ((x + 0.5) / width, (y + 0.5) / height). The map turns by
//! `rotation` about +Y, counter-clockwise seen from above: a world direction d is looked up
//! at R_y(-rotation) d.

#include "table.wgsl"

const ENV_PI: f32 = 3.14159265358979;

struct Environment {
    // 0: no environment map.
    width: u32,
    height: u32,
    rotation_cos: f32,
    rotation_sin: f32,
    // Probability that next-event estimation picks the environment (0: never).
    pmf: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// The table of what light sampling reads (lib/table.wgsl, as a lookup's four texels are at
// offsets that vary across lanes): first the map's texels, texel (x, y) at row x + y * width
// (linear radiance rgb, w unused; no rows without a map), then the lights of lib/lights.wgsl.
// One table for both, as Vulkan promises a stage only four storage images.
@group(0) @binding(14) var light_table: texture_storage_2d_array<rgba32uint, read>;
// The sampling tables: the marginal CDF over rows (height + 1 entries, 0 .. 1), then for
// each row y its conditional CDF over columns (width + 1 entries) at height + 1 + y * (width + 1).
@group(0) @binding(15) var<storage, read> env_cdf: array<f32>;

// World direction -> the map's frame: R_y(-rotation) d.
fn env_to_map(env: Environment, d: vec3f) -> vec3f {
    let c = env.rotation_cos;
    let s = env.rotation_sin;
    return vec3f(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}

// The map's frame -> world: R_y(rotation) d.
fn env_from_map(env: Environment, d: vec3f) -> vec3f {
    let c = env.rotation_cos;
    let s = env.rotation_sin;
    return vec3f(c * d.x + s * d.z, d.y, c * d.z - s * d.x);
}

// atan(z) for |z| <= tan(pi/8) by its Taylor series to z^19 (error below 3e-9).
fn env_atan_small(z: f32) -> f32 {
    let z2 = z * z;
    var sum = -1.0 / 19.0;
    for (var k = 17; k >= 1; k -= 2) {
        sum = sum * z2 + select(-1.0, 1.0, (k / 2) % 2 == 0) / f32(k);
    }
    return z * sum;
}

// atan2(y, x) in [-pi, pi], accurate to about 1e-7: the built-in may be off by thousands of
// ulps (the Vulkan precision rules allow 4096), enough to misplace directions near a texel
// edge, where the pdf jumps, and bias next-event estimation there.
fn env_atan2(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let t = min(ax, ay) / max(max(ax, ay), 1e-30);
    // atan(t) for t in [0, 1], via atan(t) = pi/4 + atan((t - 1) / (t + 1)) above tan(pi/8).
    var a = select(env_atan_small(t), 0.25 * ENV_PI + env_atan_small((t - 1.0) / (t + 1.0)), t > 0.41421356);
    if ay > ax {
        a = 0.5 * ENV_PI - a;
    }
    if x < 0.0 {
        a = ENV_PI - a;
    }
    return select(a, -a, y < 0.0);
}

fn env_uv(d_map: vec3f) -> vec2f {
    let u = 0.5 + env_atan2(d_map.z, d_map.x) * (0.5 / ENV_PI);
    let y = clamp(d_map.y, -1.0, 1.0);
    let v = env_atan2(sqrt(max(0.0, 1.0 - y * y)), y) * (1.0 / ENV_PI);
    return vec2f(u, v);
}

fn env_texel(env: Environment, x: i32, y: i32) -> vec3f {
    let w = i32(env.width);
    // Columns wrap around the seam; rows clamp at the poles.
    let xw = ((x % w) + w) % w;
    let yc = clamp(y, 0, i32(env.height) - 1);
    let row = u32(xw) + u32(yc) * env.width;
    return bitcast<vec4f>(textureLoad(light_table, table_texel(row), table_layer(row))).xyz;
}

// Bilinear radiance at lat-long coordinates uv.
fn env_radiance_uv(env: Environment, uv: vec2f) -> vec3f {
    let x = uv.x * f32(env.width) - 0.5;
    let y = uv.y * f32(env.height) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let ix = i32(x0);
    let iy = i32(y0);
    let top = mix(env_texel(env, ix, iy), env_texel(env, ix + 1, iy), fx);
    let bottom = mix(env_texel(env, ix, iy + 1), env_texel(env, ix + 1, iy + 1), fx);
    return mix(top, bottom, fy);
}

// Radiance arriving from world direction d (unit).
fn env_radiance(env: Environment, d: vec3f) -> vec3f {
    return env_radiance_uv(env, env_uv(env_to_map(env, d)));
}

// The texel cell of lat-long coordinates uv.
fn env_cell(env: Environment, uv: vec2f) -> vec2u {
    let x = min(u32(max(uv.x, 0.0) * f32(env.width)), env.width - 1u);
    let y = min(u32(max(uv.y, 0.0) * f32(env.height)), env.height - 1u);
    return vec2u(x, y);
}

// Probability of cell (x, y) as the product of its row's and its column's CDF steps.
fn env_cell_probability(env: Environment, cell: vec2u) -> f32 {
    let row = env_cdf[cell.y + 1u] - env_cdf[cell.y];
    let base = env.height + 1u + cell.y * (env.width + 1u);
    let column = env_cdf[base + cell.x + 1u] - env_cdf[base + cell.x];
    return row * column;
}

// Solid-angle pdf of env_sample having produced world direction d (unit), not including
// the probability of choosing the environment among the lights.
fn env_pdf(env: Environment, d: vec3f) -> f32 {
    let d_map = env_to_map(env, d);
    let sin_theta = sqrt(max(0.0, 1.0 - d_map.y * d_map.y));
    if sin_theta <= 1e-7 {
        return 0.0;
    }
    let p = env_cell_probability(env, env_cell(env, env_uv(d_map)));
    // Density in (u, v) is p * width * height; d omega = 2 pi^2 sin(theta) du dv.
    let density = p * f32(env.width) * f32(env.height);
    return density / (2.0 * ENV_PI * ENV_PI * sin_theta);
}

// The index i in [0, n) with cdf[offset + i] <= x < cdf[offset + i + 1], for a CDF of
// n + 1 entries rising from 0 to 1 and x in [0, 1): cells of zero probability are never
// returned.
fn env_search(offset: u32, n: u32, x: f32) -> u32 {
    var lo = 0u;
    var hi = n;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if env_cdf[offset + mid] <= x {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

struct EnvSample {
    // World direction toward the environment.
    wi: vec3f,
    radiance: vec3f,
    // Solid-angle pdf (0: the sample is unusable).
    pdf: f32,
}

// Samples a direction in proportion to the tables; u.x picks the row, u.y the column, each
// by inverting its CDF, so stratified numbers stay stratified over the sphere.
fn env_sample(env: Environment, u: vec2f) -> EnvSample {
    let y = env_search(0u, env.height, u.x);
    let row_lo = env_cdf[y];
    let row_step = env_cdf[y + 1u] - row_lo;
    let base = env.height + 1u + y * (env.width + 1u);
    let x = env_search(base, env.width, u.y);
    let column_lo = env_cdf[base + x];
    let column_step = env_cdf[base + x + 1u] - column_lo;
    // Position inside the cell from the remainder of each number (kept below 1).
    let dv = clamp((u.x - row_lo) / max(row_step, 1e-30), 0.0, 0.99999994);
    let du = clamp((u.y - column_lo) / max(column_step, 1e-30), 0.0, 0.99999994);
    let uv = vec2f((f32(x) + du) / f32(env.width), (f32(y) + dv) / f32(env.height));
    let theta = uv.y * ENV_PI;
    let phi = (uv.x - 0.5) * (2.0 * ENV_PI);
    let sin_theta = sin(theta);
    let d_map = vec3f(sin_theta * cos(phi), cos(theta), sin_theta * sin(phi));
    var s = EnvSample(env_from_map(env, d_map), vec3f(0.0), 0.0);
    if sin_theta <= 1e-7 || row_step <= 0.0 || column_step <= 0.0 {
        return s;
    }
    // The density of the cell the sample was drawn from. A lookup of the direction
    // (env_pdf) finds the same cell but within rounding of its edges.
    let density = row_step * column_step * f32(env.width) * f32(env.height);
    s.pdf = density / (2.0 * ENV_PI * ENV_PI * sin_theta);
    s.radiance = env_radiance_uv(env, uv);
    return s;
}
