//! Directional albedo of the single-scattering GGX lobe (microfacet.wgsl), looked up in the
//! precomputed tables of src/ggx_albedo/table.rs that the host binds as `ggx_albedo_table`:
//! E(mu) with F = 1 and E_s(mu) with the Schlick weight (1 - wo.h)^5 as the Fresnel term, so
//! that a Schlick-Fresnel lobe has albedo F0 E + (F90 - F0) E_s, and their cosine-weighted
//! hemispherical averages. The energy compensation of gltf_bsdf.wgsl is built on them.
//!
//! The tables live in a storage buffer, not in WGSL constants: lavapipe materialises a
//! dynamically indexed constant array per invocation, and compiling the 32 x 32 table that
//! way took minutes (20 s even through a workgroup copy) against 0.4 s for buffer loads.

// Nodes per axis: x = sqrt(cos theta_o) and roughness, each uniform over [0, 1].
const GGX_ALBEDO_SIZE: u32 = 32u;

// Rows j = 0..SIZE (roughness j / (SIZE - 1)) of SIZE - 1 intervals i, each entry holding
// (E, E_s) at nodes i and i + 1: (E_i, E_s,i, E_i+1, E_s,i+1). Then SIZE entries of averages
// (E, E_s, E_s / E, 0) per roughness node, then the sheen section of sheen.wgsl. Filled from
// ggx_albedo::gpu_table().
@group(0) @binding(25) var<storage, read> ggx_albedo_table: array<vec4f>;

// (E, E_s) at cos theta_o = mu and glTF roughness r, bilinear in (sqrt(mu), r). sqrt(mu)
// resolves the steep change at grazing angles, where the height-correlated Smith albedo
// climbs back towards 1 within mu ~ alpha.
fn ggx_albedo(mu: f32, roughness: f32) -> vec2f {
    let last = f32(GGX_ALBEDO_SIZE - 1u);
    let x = sqrt(clamp(mu, 0.0, 1.0)) * last;
    let y = clamp(roughness, 0.0, 1.0) * last;
    let i = min(u32(x), GGX_ALBEDO_SIZE - 2u);
    let j = min(u32(y), GGX_ALBEDO_SIZE - 2u);
    let fx = x - f32(i);
    let row = GGX_ALBEDO_SIZE - 1u;
    let below = ggx_albedo_table[j * row + i];
    let above = ggx_albedo_table[(j + 1u) * row + i];
    return mix(mix(below.xy, below.zw, fx), mix(above.xy, above.zw, fx), y - f32(j));
}

// Cosine-weighted averages 2 int_0^1 g(mu) mu dmu at roughness r, linear in r, of
// g = (E, E_s, E_s / E) as ggx_albedo interpolates them (so averages and lookups agree).
fn ggx_albedo_average(roughness: f32) -> vec3f {
    let y = clamp(roughness, 0.0, 1.0) * f32(GGX_ALBEDO_SIZE - 1u);
    let j = min(u32(y), GGX_ALBEDO_SIZE - 2u);
    let first = GGX_ALBEDO_SIZE * (GGX_ALBEDO_SIZE - 1u);
    return mix(ggx_albedo_table[first + j].xyz, ggx_albedo_table[first + j + 1u].xyz, y - f32(j));
}
