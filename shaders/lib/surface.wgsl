//! The material evaluated at a hit point: every factor of the glTF metallic-roughness model
//! and the KHR_materials_* extensions, times its texture (and COLOR_0), with the normal map
//! applied in the tangent frame. The per-triangle vertex attributes live here; each array is
//! empty when the scene lacks the attribute. Mirrored in src/gpu_types.rs.
#include "scene.wgsl"
#include "sampling.wgsl"
#include "textures.wgsl"
#include "alpha.wgsl"
#include "rng.wgsl"
#include "features.wgsl"

// Material.flags bits.
const MATERIAL_DOUBLE_SIDED: u32 = 1u;
const MATERIAL_UNLIT: u32 = 2u;
// Bits 2-3: ALPHA_OPAQUE, ALPHA_MASK or ALPHA_BLEND.
const MATERIAL_ALPHA_SHIFT: u32 = 2u;
const ALPHA_OPAQUE: u32 = 0u;
const ALPHA_MASK: u32 = 1u;
const ALPHA_BLEND: u32 = 2u;

// Texture slots: bit s of Material.texture_mask.
const SLOT_BASE_COLOR: u32 = 0u;
const SLOT_METALLIC_ROUGHNESS: u32 = 1u;
const SLOT_NORMAL: u32 = 2u;
const SLOT_EMISSIVE: u32 = 3u;
const SLOT_TRANSMISSION: u32 = 4u;
const SLOT_THICKNESS: u32 = 5u;
const SLOT_SPECULAR: u32 = 6u;
const SLOT_SPECULAR_COLOR: u32 = 7u;
const SLOT_CLEARCOAT: u32 = 8u;
const SLOT_CLEARCOAT_ROUGHNESS: u32 = 9u;
const SLOT_CLEARCOAT_NORMAL: u32 = 10u;
const SLOT_SHEEN_COLOR: u32 = 11u;
const SLOT_SHEEN_ROUGHNESS: u32 = 12u;
const SLOT_ANISOTROPY: u32 = 13u;
const SLOT_DIFFUSE_TRANSMISSION: u32 = 14u;
const SLOT_DIFFUSE_TRANSMISSION_COLOR: u32 = 15u;
const SLOT_IRIDESCENCE: u32 = 16u;
const SLOT_IRIDESCENCE_THICKNESS: u32 = 17u;
// Not a texture: set in every mask when the scene has COLOR_0, which multiplies the base
// colour and alpha. Above the texture slots, so it never shifts a reference's position.
const SLOT_VERTEX_COLOR: u32 = 18u;

// The UVs of one triangle's corners in one set.
struct TriangleTexcoords {
    c0: vec2f,
    c1: vec2f,
    c2: vec2f,
}

// Four unorm16 (colours) or snorm16 (tangents) values per corner: x = c0 | c1 << 16,
// y = c2 | c3 << 16.
struct TrianglePacked {
    c0: vec2u,
    c1: vec2u,
    c2: vec2u,
}

// The vertex attributes of leaf-order triangles are regions of the shading table
// (lib/scene.wgsl `triangle_attribute`): UV sets 0 and 1, COLOR_0 as RGBA unorm16, and the
// world-space tangent xyz with handedness w as snorm16 (w = ±1; zero: no tangent frame).
fn triangle_texcoords(base: u32, prim: u32) -> TriangleTexcoords {
    let w = triangle_attribute(base, prim);
    return TriangleTexcoords(bitcast<vec2f>(w.c0), bitcast<vec2f>(w.c1), bitcast<vec2f>(w.c2));
}

fn triangle_packed(base: u32, prim: u32) -> TrianglePacked {
    let w = triangle_attribute(base, prim);
    return TrianglePacked(w.c0, w.c1, w.c2);
}

// The interpolated COLOR_0 at the hit (only read where the material applies it, so the
// scene has colours).
fn hit_color(prim: u32, bary: vec3f) -> vec4f {
    let c = triangle_packed(attribute_bases().z, prim);
    return bary.x * unpack_unorm4(c.c0) + bary.y * unpack_unorm4(c.c1) + bary.z * unpack_unorm4(c.c2);
}

struct Surface {
    // Linear rgb: baseColorFactor × baseColorTexture × COLOR_0.
    base_color: vec3f,
    alpha: f32,
    // Emitted radiance (front face only): emissive factor × strength × emissive texture.
    emission: vec3f,
    metallic: f32,
    // Unit shading normal with the normal map applied, on the front-face side.
    normal: vec3f,
    // Perceptual roughness.
    roughness: f32,
    specular_color: vec3f,
    specular: f32,
    attenuation_color: vec3f,
    // MAX_FLOAT: no absorption.
    attenuation_distance: f32,
    sheen_color: vec3f,
    sheen_roughness: f32,
    // Unit normal of the clear coat (the vertex normal unless it has its own normal map).
    clearcoat_normal: vec3f,
    clearcoat: f32,
    ior: f32,
    transmission: f32,
    thickness: f32,
    clearcoat_roughness: f32,
    alpha_cutoff: f32,
    // The material's MATERIAL_* flags.
    flags: u32,
    _pad0: u32,
    _pad1: u32,
    // KHR_materials_anisotropy: the unit direction of the stretched GGX width (alpha_t) in
    // world space, in the surface (along the vertex tangent frame), and the strength (0: none).
    anisotropy_direction: vec3f,
    anisotropy: f32,
    // KHR_materials_diffuse_transmission: the transmitted light's colour and the share of the
    // diffuse base that is transmitted.
    diffuse_transmission_color: vec3f,
    diffuse_transmission: f32,
    // KHR_materials_iridescence: the film's strength, index and thickness in nanometres.
    iridescence: f32,
    iridescence_ior: f32,
    iridescence_thickness: f32,
    _pad2: u32,
}

// The reference of `slot` (which must be set in `mask`): references are stored per material
// in slot order, without gaps, from `first`.
fn texture_ref_of(mask: u32, first: u32, slot: u32) -> TextureRef {
    let below = mask & ((1u << slot) - 1u);
    return texture_refs[first + countOneBits(below)];
}

fn interpolate_uv(t: TriangleTexcoords, bary: vec3f) -> vec2f {
    return bary.x * t.c0 + bary.y * t.c1 + bary.z * t.c2;
}

fn unpack_unorm4(p: vec2u) -> vec4f {
    return vec4f(unpack2x16unorm(p.x), unpack2x16unorm(p.y));
}

fn unpack_snorm4(p: vec2u) -> vec4f {
    return vec4f(unpack2x16snorm(p.x), unpack2x16snorm(p.y));
}

// Both UV sets of a triangle, read once for everything a hit needs of them: `has` is 1 per set
// the scene has (x: set 0, y: set 1); a set it has not is zeros.
struct TriangleUvSets {
    set_0: TriangleTexcoords,
    set_1: TriangleTexcoords,
    has: vec2u,
}

fn triangle_uv_sets(prim: u32) -> TriangleUvSets {
    var sets: TriangleUvSets;
    let bases = attribute_bases();
    if bases.x != 0u {
        sets.has.x = 1u;
        sets.set_0 = triangle_texcoords(bases.x, prim);
        if bases.y != 0u {
            sets.has.y = 1u;
            sets.set_1 = triangle_texcoords(bases.y, prim);
        }
    }
    return sets;
}

// The UVs of both sets at the hit, xy: set 0, zw: set 1 (zeros where the scene has none).
fn hit_uvs(sets: TriangleUvSets, bary: vec3f) -> vec4f {
    var out = vec4f(0.0);
    if sets.has.x != 0u {
        out = vec4f(interpolate_uv(sets.set_0, bary), 0.0, 0.0);
        if sets.has.y != 0u {
            out = vec4f(out.xy, interpolate_uv(sets.set_1, bary));
        }
    }
    return out;
}

// A ray's footprint at a hit, for choosing mip levels: per UV set (x: set 0, y: set 1) the
// log2 of its width in UV units, and one uniform number in [0, 1) for every texture read there.
struct HitFootprint {
    log2_width: vec2f,
    xi: f32,
}

// The footprint that reads every texture's base level (alpha tests, emission, tests).
fn no_footprint() -> HitFootprint {
    return HitFootprint(vec2f(NO_FOOTPRINT), 0.0);
}

fn uv_area(t: TriangleTexcoords) -> f32 {
    let a = t.c1 - t.c0;
    let b = t.c2 - t.c0;
    return 0.5 * abs(a.x * b.y - a.y * b.x);
}

// The footprint at barycentrics `bary` of leaf-order triangle prim (of instance inst, with UV
// sets `sets`) of a ray
// whose footprint there is 2^log2_relative_width times the square root of the triangle's world
// area: the triangle's UV area per world area is the scale (Akenine-Möller et al. 2019,
// "Texture Level of Detail Strategies for Real-Time Ray Tracing", eq. 34). The random number is
// a hash of the hit, so that it does not take a dimension of the path's sampler and samples
// that hit different points decide independently.
fn hit_footprint(sets: TriangleUvSets, prim: u32, inst: u32, bary: vec3f, log2_relative_width: f32) -> HitFootprint {
    var out = no_footprint();
    if sets.has.x != 0u {
        out.log2_width.x = log2_relative_width + 0.5 * log2(uv_area(sets.set_0));
        if sets.has.y != 0u {
            out.log2_width.y = log2_relative_width + 0.5 * log2(uv_area(sets.set_1));
        }
    }
    let b = bitcast<vec2u>(bary.yz);
    var h = pcg_hash(prim ^ pcg_hash(inst));
    h = pcg_hash(h ^ b.x);
    h = pcg_hash(h ^ b.y);
    out.xi = f32(h >> 8u) * (1.0 / 16777216.0);
    return out;
}

// Samples the texture of `slot` of the material whose references are (mask, first) at the
// hit with UVs `uvs` (see `hit_uvs`) and footprint `footprint`.
fn sample_slot(mask: u32, first: u32, slot: u32, uvs: vec4f, footprint: HitFootprint) -> vec4f {
    let reference = texture_ref_of(mask, first, slot);
    let set_1 = (reference.flags & TEXREF_TEXCOORD_1) != 0u;
    let uv = select(uvs.xy, uvs.zw, set_1);
    let width = select(footprint.log2_width.x, footprint.log2_width.y, set_1);
    return texture_sample(reference, uv, TextureFootprint(width, footprint.xi));
}

// Perturbs the unit normal n by a tangent-space normal map texel (rgb in [0, 1]) with the
// given scale, in the frame (t, cross(n, t) * w, n); n is kept where there is no frame.
fn apply_normal_map(n: vec3f, tangent: vec4f, texel: vec3f, scale: f32) -> vec3f {
    // Gram-Schmidt: the interpolated tangent need not be orthogonal to the interpolated normal.
    let t_raw = tangent.xyz - n * dot(n, tangent.xyz);
    let t_len = length(t_raw);
    if t_len < 1.0e-6 {
        return n;
    }
    let t = t_raw / t_len;
    let b = cross(n, t) * select(1.0, -1.0, tangent.w < 0.0);
    let m = (texel * 2.0 - vec3f(1.0)) * vec3f(scale, scale, 1.0);
    let mapped = m.x * t + m.y * b + m.z * n;
    let len = length(mapped);
    // A texel of (0.5, 0.5, 0.5) has no direction. (One pointing into the surface is returned
    // as the formula gives it; the integrator keeps shading normals on the ray's side.)
    if !(len > 1.0e-6) {
        return n;
    }
    return mapped / len;
}

// KHR_materials_anisotropy's world direction: the tangent-space direction d (the texture's
// RG mapped to [-1, 1], or (1, 0)) rotated by the angle whose (cos, sin) is `rotation`
// (counter-clockwise from the tangent towards the bitangent), in the frame (t, cross(n, t) w)
// of the vertex tangent orthogonalised against the vertex normal n. Without a tangent (a
// primitive that has none and no UVs to generate them from) the frame is frame_from_normal's,
// a fixed but arbitrary choice. Zero where d vanishes (no direction).
fn anisotropy_world(n: vec3f, tangent: vec4f, d: vec2f, rotation: vec2f) -> vec3f {
    let r = vec2f(rotation.x * d.x - rotation.y * d.y, rotation.y * d.x + rotation.x * d.y);
    var t = tangent.xyz - n * dot(n, tangent.xyz);
    var b: vec3f;
    let t_len = length(t);
    if t_len < 1.0e-6 {
        let frame = frame_from_normal(n);
        t = frame[0];
        b = frame[1];
    } else {
        t /= t_len;
        b = cross(n, t) * select(1.0, -1.0, tangent.w < 0.0);
    }
    let direction = r.x * t + r.y * b;
    let len = length(direction);
    if !(len > 1.0e-6) {
        return vec3f(0.0);
    }
    return direction / len;
}

// The emitted radiance of triangle prim at barycentrics (bary_u, bary_v) (the weights of its
// second and third vertices); its front face emits, its back face does not.
fn emission_at(prim: u32, bary_u: f32, bary_v: f32) -> vec3f {
    let material = materials[triangle_material(prim)];
    var emission = material.emission.xyz;
    if FEATURE_TEXTURES {
        if ((material.texture_mask >> SLOT_EMISSIVE) & 1u) != 0u {
            let bary = vec3f(1.0 - bary_u - bary_v, bary_u, bary_v);
            let uvs = hit_uvs(triangle_uv_sets(prim), bary);
            emission *= sample_slot(material.texture_mask, material.first_texture, SLOT_EMISSIVE, uvs,
                no_footprint()).rgb;
        }
    }
    return emission;
}

// The interpolated tangent (xyz, handedness w) at the hit, in world space; zero where the
// scene has none. An instance moves it with its surface, and a mirroring one flips the
// bitangent's side.
fn hit_tangent(prim: u32, inst: u32, bary: vec3f) -> vec4f {
    let base = attribute_bases().w;
    if base == 0u {
        return vec4f(0.0);
    }
    let t = triangle_packed(base, prim);
    let tangent = bary.x * unpack_snorm4(t.c0) + bary.y * unpack_snorm4(t.c1) + bary.z * unpack_snorm4(t.c2);
    if FEATURE_INSTANCES && inst != NO_INSTANCE {
        // Moved to world space at the length it had, so that a tiny or huge instance scale
        // does not push it past the length tests that follow.
        let record = instance_record(inst);
        let moved = instance_vector(record, tangent.xyz);
        let moved_len = length(moved);
        let scaled = select(moved, moved * (length(tangent.xyz) / moved_len), moved_len > 0.0);
        return vec4f(scaled, tangent.w * instance_handedness(record));
    }
    return tangent;
}

// Every material parameter of leaf-order triangle prim, placed by instance inst (NO_INSTANCE:
// in world space already), at barycentrics (bary_u, bary_v) (the weights of its second and
// third vertices). geometric_normal: the triangle's unit face normal (front side) in world
// space, which stands in where the vertex normals cancel out. log2_footprint: the ray's
// footprint there, as for `hit_footprint` (NO_FOOTPRINT: base levels only). Emission always
// reads its base level, as next-event estimation does (`emission_at`), so that both strategies
// of multiple importance sampling see the same emitter.
fn surface_at(prim: u32, inst: u32, bary_u: f32, bary_v: f32, geometric_normal: vec3f,
    log2_footprint: f32) -> Surface {
    let shading = triangle_shading(prim);
    let material = materials[bitcast<u32>(shading.n0.w)];
    let bary = vec3f(1.0 - bary_u - bary_v, bary_u, bary_v);

    var n_sum = bary.x * shading.n0.xyz + bary.y * shading.n1.xyz + bary.z * shading.n2.xyz;
    if FEATURE_INSTANCES && inst != NO_INSTANCE {
        // At the length it had in mesh space, which the fallback test below reads.
        let moved = instance_normal(instance_record(inst), n_sum);
        let moved_len = length(moved);
        n_sum = select(moved, moved * (length(n_sum) / moved_len), moved_len > 0.0);
    }
    let n_len = length(n_sum);
    // A select, not a branch: the fallback costs nothing where it is not needed.
    let n = select(geometric_normal, n_sum / n_len, n_len > 1.0e-12 && n_len < 3.0e38);

    // Plain variables, not a `var` of struct type, so that what the caller leaves unused is
    // never loaded: lavapipe keeps struct-typed locals in memory.
    var base_color = material.base_color.xyz;
    var alpha = material.base_color.w;
    var emission = material.emission.xyz;
    var metallic = material.metallic;
    var roughness = material.roughness;
    var normal = n;
    var specular_color = material.specular.xyz;
    var specular = material.specular.w;
    var sheen_color = material.sheen.xyz;
    var sheen_roughness = material.sheen.w;
    var clearcoat_normal = n;
    var clearcoat = material.clearcoat;
    var clearcoat_roughness = material.clearcoat_roughness;
    var transmission = material.transmission;
    var thickness = material.thickness;
    // KHR_materials_anisotropy: direction (1, 0) in the tangent frame, rotated below.
    var anisotropy = material.anisotropy.x;
    var anisotropy_tangent = vec2f(1.0, 0.0);
    var diffuse_transmission = material.diffuse_transmission.w;
    var diffuse_transmission_color = material.diffuse_transmission.xyz;
    var iridescence = material.iridescence.x;
    // Without a thickness texture the film is as thick as the maximum.
    var iridescence_thickness = material.iridescence.w;

    // One pass per texture (and one for COLOR_0), so that the work grows with the textures a
    // material has. Inside a constant `if` (not only a zero count) so that the build without
    // textures drops the loop itself: lavapipe runs a loop body at least once, masked.
    if FEATURE_TEXTURES {
        let mask = material.texture_mask;
        let first = material.first_texture;
        // Read once for the UVs and the footprint.
        let sets = triangle_uv_sets(prim);
        let uvs = hit_uvs(sets, bary);
        let footprint = hit_footprint(sets, prim, inst, bary, log2_footprint);
        var pending = mask;
        while pending != 0u {
            let slot = firstTrailingBit(pending);
            pending &= pending - 1u;
            if slot == SLOT_VERTEX_COLOR {
                let color = hit_color(prim, bary);
                base_color *= color.rgb;
                alpha *= color.a;
                continue;
            }
            let width = select(footprint.log2_width, vec2f(NO_FOOTPRINT), slot == SLOT_EMISSIVE);
            let texel = sample_slot(mask, first, slot, uvs, HitFootprint(width, footprint.xi));
            switch slot {
                case SLOT_BASE_COLOR: {
                    base_color *= texel.rgb;
                    alpha *= texel.a;
                }
                case SLOT_METALLIC_ROUGHNESS: {
                    roughness *= texel.g;
                    metallic *= texel.b;
                }
                case SLOT_NORMAL: {
                    normal = apply_normal_map(n, hit_tangent(prim, inst, bary), texel.rgb, material.emission.w);
                }
                case SLOT_EMISSIVE: {
                    emission *= texel.rgb;
                }
                case SLOT_TRANSMISSION: {
                    transmission *= texel.r;
                }
                case SLOT_THICKNESS: {
                    thickness *= texel.g;
                }
                case SLOT_SPECULAR: {
                    specular *= texel.a;
                }
                case SLOT_SPECULAR_COLOR: {
                    specular_color *= texel.rgb;
                }
                case SLOT_CLEARCOAT: {
                    clearcoat *= texel.r;
                }
                case SLOT_CLEARCOAT_ROUGHNESS: {
                    clearcoat_roughness *= texel.g;
                }
                case SLOT_CLEARCOAT_NORMAL: {
                    clearcoat_normal = apply_normal_map(n, hit_tangent(prim, inst, bary), texel.rgb,
                        material.clearcoat_normal_scale);
                }
                case SLOT_SHEEN_COLOR: {
                    sheen_color *= texel.rgb;
                }
                case SLOT_ANISOTROPY: {
                    anisotropy_tangent = texel.rg * 2.0 - vec2f(1.0);
                    anisotropy *= texel.b;
                }
                case SLOT_DIFFUSE_TRANSMISSION: {
                    diffuse_transmission *= texel.a;
                }
                case SLOT_DIFFUSE_TRANSMISSION_COLOR: {
                    diffuse_transmission_color *= texel.rgb;
                }
                case SLOT_IRIDESCENCE: {
                    iridescence *= texel.r;
                }
                case SLOT_IRIDESCENCE_THICKNESS: {
                    iridescence_thickness = mix(material.iridescence.z, material.iridescence.w, texel.g);
                }
                default: {
                    // SLOT_SHEEN_ROUGHNESS.
                    sheen_roughness *= texel.a;
                }
            }
        }
    }
    var anisotropy_direction = vec3f(0.0);
    if FEATURE_ANISOTROPY && anisotropy > 0.0 {
        anisotropy_direction = anisotropy_world(n, hit_tangent(prim, inst, bary), anisotropy_tangent,
            material.anisotropy.yz);
        anisotropy = select(0.0, anisotropy, any(anisotropy_direction != vec3f(0.0)));
    }
    return Surface(
        base_color,
        alpha,
        emission,
        metallic,
        normal,
        roughness,
        specular_color,
        specular,
        material.attenuation.xyz,
        material.attenuation.w,
        sheen_color,
        sheen_roughness,
        clearcoat_normal,
        clearcoat,
        material.ior,
        transmission,
        thickness,
        clearcoat_roughness,
        material.alpha_cutoff,
        material.flags,
        0u,
        0u,
        anisotropy_direction,
        anisotropy,
        diffuse_transmission_color,
        diffuse_transmission,
        iridescence,
        material.iridescence.y,
        iridescence_thickness,
        0u,
    );
}
