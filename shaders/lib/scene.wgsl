//! Scene data bound to every kernel that traces rays: the flattened BVH, the triangles in BVH
//! leaf order, their shading data and the materials. Mirrored in src/gpu_types.rs.
#include "table.wgsl"

// One child slot of a BVH2 node: its bounds and what it points at.
// count > 0: a leaf holding triangles [index, index + count) of tri_verts.
// count == 0 and index != BVH_EMPTY: an interior node, bvh_nodes[index].
// index == BVH_EMPTY: no child (only a root whose scene fits one leaf has one).
struct BvhChild {
    lo: vec3f,
    index: u32,
    hi: vec3f,
    count: u32,
}

// 64 bytes: both children's boxes, so one fetch decides which children a ray visits.
struct BvhNode {
    a: BvhChild,
    b: BvhChild,
}

// World-space vertices of one triangle; front face counter-clockwise. p0.w: 1 when the
// triangle's material is alpha-tested (MASK or BLEND with a coverage that can be below what
// the mode needs), 0 when it is opaque; the other w are unused.
struct TriangleVerts {
    p0: vec4f,
    p1: vec4f,
    p2: vec4f,
}

// Unit shading normals at the vertices; n0.w holds the material index (bitcast from u32).
struct TriangleShading {
    n0: vec4f,
    n1: vec4f,
    n2: vec4f,
}

// A glTF material's factors (metallic-roughness and the KHR_materials_* extensions) and
// where its texture references are; shaders/lib/surface.wgsl evaluates it at a hit point.
struct Material {
    // rgb: baseColorFactor (linear); a: its alpha.
    base_color: vec4f,
    // rgb: emitted radiance, emissiveFactor × emissiveStrength (front face only);
    // w: normalTexture.scale.
    emission: vec4f,
    // rgb: specularColorFactor; w: specularFactor.
    specular: vec4f,
    // rgb: attenuationColor; w: attenuationDistance (MAX_FLOAT: no absorption).
    attenuation: vec4f,
    // rgb: sheenColorFactor; w: sheenRoughnessFactor.
    sheen: vec4f,
    metallic: f32,
    roughness: f32,
    ior: f32,
    transmission: f32,
    thickness: f32,
    clearcoat: f32,
    clearcoat_roughness: f32,
    clearcoat_normal_scale: f32,
    alpha_cutoff: f32,
    // MATERIAL_* bits (shaders/lib/surface.wgsl): double sided, unlit, alpha mode.
    flags: u32,
    // Bit s set: texture slot s (SLOT_*) has a reference, texture_refs[first_texture + the
    // number of set bits below s]; bit SLOT_VERTEX_COLOR: apply COLOR_0.
    texture_mask: u32,
    first_texture: u32,
    // KHR_materials_anisotropy: x = anisotropyStrength, (y, z) = (cos, sin) of
    // anisotropyRotation; w unused.
    anisotropy: vec4f,
}

const BVH_EMPTY: u32 = 0xffffffffu;

// The BVH nodes (four rows each: a.lo|a.index, a.hi|a.count, b.lo|b.index, b.hi|b.count) and
// the triangle vertices (three rows each) are tables (lib/table.wgsl): they are what traversal
// reads most.
@group(0) @binding(0) var bvh_nodes: texture_2d<u32>;
@group(0) @binding(1) var tri_verts: texture_2d<u32>;

fn bvh_row(i: u32) -> vec4u {
    return textureLoad(bvh_nodes, table_texel(i), 0);
}

fn vert_row(i: u32) -> vec4f {
    return bitcast<vec4f>(textureLoad(tri_verts, table_texel(i), 0));
}

fn bvh_child(lo: vec4u, hi: vec4u) -> BvhChild {
    return BvhChild(bitcast<vec3f>(lo.xyz), lo.w, bitcast<vec3f>(hi.xyz), hi.w);
}

fn bvh_node(i: u32) -> BvhNode {
    let base = i * 4u;
    return BvhNode(bvh_child(bvh_row(base), bvh_row(base + 1u)), bvh_child(bvh_row(base + 2u), bvh_row(base + 3u)));
}

fn triangle_verts(i: u32) -> TriangleVerts {
    let base = i * 3u;
    return TriangleVerts(vert_row(base), vert_row(base + 1u), vert_row(base + 2u));
}
@group(0) @binding(2) var<storage, read> tri_shading: array<TriangleShading>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
