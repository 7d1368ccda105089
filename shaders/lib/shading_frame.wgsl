//! The glue between a hit and the BSDF's local shading frame (bsdf.wgsl), shared by the trace
//! kernel and its test kernel (shading_frame_test.wgsl): the shading normal turned to face
//! wo, the material's PbrParams in that frame with the volume's eta seen from the ray's side,
//! the absorption of the volume behind the surface, and sampled directions put back on the
//! side of the geometric surface they were sampled for (the shading and geometric normals
//! disagree near silhouettes and with normal maps).
#include "surface.wgsl"
#include "gltf_bsdf.wgsl"

// The smallest cosine between wo and the shading normal: where the shading normal faces away
// from the viewer, it is tilted towards wo until this holds, so the BSDF sees wo above its
// horizon (the path would otherwise go black there).
const MIN_COS_WO: f32 = 1e-3;

// The shading normal n (on the side of the geometric normal) tilted just enough that the
// direction wo (towards the viewer) is above its horizon.
fn facing_shading_normal(n: vec3f, wo: vec3f) -> vec3f {
    let c = dot(n, wo);
    if c >= MIN_COS_WO {
        return n;
    }
    return normalize(n + (MIN_COS_WO - c) * wo);
}

// The glTF BSDF's parameters at a hit. `side` is +1 on the front face and -1 on the back;
// local coordinates are world * to_world (to_world's columns are the local axes);
// `energy_compensation` off gives the specification's single-scattering BSDF.
fn pbr_params(surface: Surface, to_world: mat3x3f, side: f32, front: bool, energy_compensation: bool) -> PbrParams {
    var clearcoat_normal = (surface.clearcoat_normal * side) * to_world;
    if !(clearcoat_normal.z > 0.0) {
        clearcoat_normal = vec3f(0.0, 0.0, 1.0);
    }
    // A volume's boundary bends light by the ratio of the indices seen from the side the ray
    // arrived from; a surface without thickness bounds no volume. The BSDF keeps eta 1e-3
    // away from 1 (an index-matched interface would be a delta): doing it here, the same way
    // on both sides, makes entering and leaving cancel exactly.
    let ior = surface.ior;
    let volume_ior = max(ior, 1.001);
    let eta = select(1.0, select(1.0 / volume_ior, volume_ior, front), ior > 0.0);
    // KHR_materials_anisotropy: the direction in the local frame, orthogonalised against the
    // shading normal (+z). t and -t give the same lobe, so the side does not matter; a direction
    // along the normal has no component in the surface and leaves the lobe isotropic.
    var anisotropy = 0.0;
    var anisotropy_direction = vec3f(1.0, 0.0, 0.0);
    if surface.anisotropy > 0.0 {
        let local = surface.anisotropy_direction * to_world;
        let length_xy = length(local.xy);
        if length_xy > 1e-6 {
            anisotropy = surface.anisotropy;
            anisotropy_direction = vec3f(local.xy / length_xy, 0.0);
        }
    }
    // A smooth, isotropic, thin transmissive wall passes light straight through (see
    // gltf_bsdf.wgsl): the lobe is the narrowest GGX lobe exactly where roughness^2 is at most
    // GGX_ALPHA_MIN.
    let thin_walled = surface.thickness <= 0.0;
    let is_smooth = surface.roughness * surface.roughness <= GGX_ALPHA_MIN && anisotropy <= 0.0;
    let pass_through = FEATURE_PASS_THROUGH && thin_walled && is_smooth && surface.transmission > 0.0
        && surface.metallic < 1.0;
    return PbrParams(
        surface.base_color,
        surface.metallic,
        surface.specular_color,
        surface.specular,
        surface.roughness,
        ior,
        select(0u, 1u, energy_compensation),
        surface.transmission,
        surface.sheen_color,
        surface.sheen_roughness,
        normalize(clearcoat_normal),
        surface.clearcoat,
        surface.clearcoat_roughness,
        eta,
        select(0u, 1u, thin_walled),
        select(0u, 1u, pass_through),
        anisotropy_direction,
        anisotropy,
        surface.diffuse_transmission_color,
        surface.diffuse_transmission,
        surface.iridescence,
        surface.iridescence_ior,
        surface.iridescence_thickness,
        0u,
    );
}

// The absorption coefficient of the volume behind a surface (KHR_materials_volume): light
// keeps the fraction attenuation_color after attenuation_distance (MAX_FLOAT: no absorption).
fn volume_absorption(surface: Surface) -> vec3f {
    if surface.attenuation_distance >= 3.0e38 || surface.attenuation_distance <= 0.0 {
        return vec3f(0.0);
    }
    let color = clamp(surface.attenuation_color, vec3f(1e-6), vec3f(1.0));
    return -log(color) / surface.attenuation_distance;
}

// A world direction that leaves the surface on the side of local z sign `local_z` (> 0:
// reflected, < 0: transmitted), put on that side of the geometric plane where the shading
// normal disagrees: mirrored through the plane (a measure-preserving map, so the sample keeps
// its weight), or tilted off it when it lies in the plane.
fn onto_side(wi: vec3f, local_z: f32, n_geo: vec3f) -> vec3f {
    let n = select(-n_geo, n_geo, local_z > 0.0);
    var d = wi;
    let c = dot(d, n);
    if c <= 0.0 {
        d = normalize(d - 2.0 * c * n);
    }
    if dot(d, n) <= 0.0 {
        d = normalize(d + 1e-4 * n);
    }
    return d;
}
