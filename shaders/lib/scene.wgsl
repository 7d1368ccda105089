//! Scene data bound to every kernel that traces rays: the flattened BVH, the triangles in BVH
//! leaf order, their shading data and the materials. Mirrored in src/gpu_types.rs.
#include "table.wgsl"

// One child slot of a BVH2 node, as traversal uses it: its bounds and what it points at.
// count > 0: a leaf holding triangles [index, index + count) of tri_verts.
// count == 0 and index != BVH_EMPTY: an interior node, bvh_nodes[index].
// index == BVH_EMPTY: no child (only a root whose scene fits one leaf has one).
struct BvhChild {
    lo: vec3f,
    index: u32,
    hi: vec3f,
    count: u32,
}

// Both children's boxes, so one node step decides which children a ray visits.
struct BvhNode {
    a: BvhChild,
    b: BvhChild,
}

// A node as stored, two table rows (src/bvh/packed.rs documents the layout and is the CPU
// twin of bvh_node): both children's boxes on a grid local to the node, 8 bits per plane, and
// the one index that the depth-first order does not imply.
struct BvhPackedNode {
    origin: vec3f,
    // Bits 0-23: the grid's biased exponents (x, y, z); 24-27, 28-31: the children's counts.
    info: u32,
    // Per axis: bits 0-7 a's low plane, 8-15 b's low, 16-23 a's high, 24-31 b's high.
    planes: vec3u,
    index: u32,
}

// The count that marks an empty child slot, and the largest leaf count.
const BVH_COUNT_EMPTY: u32 = 15u;
const BVH_MAX_COUNT: u32 = 14u;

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
    // KHR_materials_diffuse_transmission: rgb = diffuseTransmissionColorFactor, w =
    // diffuseTransmissionFactor.
    diffuse_transmission: vec4f,
    // KHR_materials_iridescence: iridescenceFactor, iridescenceIor, iridescenceThicknessMinimum,
    // iridescenceThicknessMaximum (nanometres).
    iridescence: vec4f,
    // KHR_materials_dispersion: xyz = the index of refraction of the red, green and blue
    // channels, w = dispersion (0: the material does not disperse).
    dispersion: vec4f,
}

const BVH_EMPTY: u32 = 0xffffffffu;

// The BVH nodes (two rows each, see BvhPackedNode), the triangle vertices and their shading
// data (three rows each) are tables (lib/table.wgsl): traversal reads the first two most,
// and every hit reads all three, each lane at its own offset. The shading table also holds
// the vertex attributes (src/lower/shading_table.rs): row 0 is a header with the first row
// of each attribute's region (x: UV set 0, y: UV set 1, z: COLOR_0, w: tangents; 0: the
// scene has none), the triangles' shading rows follow, then the regions.
@group(0) @binding(0) var bvh_nodes: texture_storage_2d_array<rgba32uint, read>;
@group(0) @binding(1) var tri_verts: texture_storage_2d_array<rgba32uint, read>;
@group(0) @binding(2) var tri_shading: texture_storage_2d_array<rgba32uint, read>;

fn bvh_row(i: u32) -> vec4u {
    return textureLoad(bvh_nodes, table_texel(i), table_layer(i));
}

fn vert_row(i: u32) -> vec4f {
    return bitcast<vec4f>(textureLoad(tri_verts, table_texel(i), table_layer(i)));
}

fn bvh_packed_node(i: u32) -> BvhPackedNode {
    let r0 = bvh_row(2u * i);
    let r1 = bvh_row(2u * i + 1u);
    return BvhPackedNode(bitcast<vec3f>(r0.xyz), r0.w, r1.xyz, r1.w);
}

// 1 ..= BVH_MAX_COUNT: a leaf.
fn bvh_is_leaf_count(count: u32) -> bool {
    return count - 1u < BVH_MAX_COUNT;
}

// A child slot from its count, index and quantised planes (q_lo, q_hi) on the node's grid.
// q * step is exact, so the planes come out as on the CPU whether or not multiply and add
// are fused.
fn bvh_unpack_child(p: BvhPackedNode, step: vec3f, count: u32, index: u32, q_lo: vec3u, q_hi: vec3u) -> BvhChild {
    let empty = count == BVH_COUNT_EMPTY;
    let lo = p.origin + vec3f(q_lo) * step;
    let hi = p.origin + vec3f(q_hi) * step;
    return BvhChild(lo, select(index, BVH_EMPTY, empty), hi, select(count, 0u, empty));
}

// Node i, decoded as PackedNode::unpack does: child a, when interior, is node i + 1, when a
// leaf starts at index; child b is index when a is interior, node i + 1 when b is interior
// behind a leaf, and the triangles right after a's when both are leaves.
fn bvh_node(i: u32) -> BvhNode {
    let p = bvh_packed_node(i);
    let ca = (p.info >> 24u) & 15u;
    let cb = p.info >> 28u;
    let a_index = select(p.index, i + 1u, ca == 0u);
    let both_leaves = bvh_is_leaf_count(ca) && bvh_is_leaf_count(cb);
    let b_index = select(select(p.index, p.index + ca, both_leaves), i + 1u, cb == 0u && ca != 0u);
    // The grid steps 2^e: f32s with the stored biased exponents and no mantissa.
    let step = bitcast<vec3f>(((vec3u(p.info) >> vec3u(0u, 8u, 16u)) & vec3u(255u)) << vec3u(23u));
    let byte = vec3u(255u);
    let a = bvh_unpack_child(p, step, ca, a_index, p.planes & byte, (p.planes >> vec3u(16u)) & byte);
    let b = bvh_unpack_child(p, step, cb, b_index, (p.planes >> vec3u(8u)) & byte, p.planes >> vec3u(24u));
    return BvhNode(a, b);
}

// Shading row i (after the header row).
fn shading_row(i: u32) -> vec4f {
    return bitcast<vec4f>(textureLoad(tri_shading, table_texel(i + 1u), table_layer(i + 1u)));
}

// The first rows of the attribute regions (the header; 0: absent). Every lane reads the
// same row.
fn attribute_bases() -> vec4u {
    return textureLoad(tri_shading, table_texel(0u), table_layer(0u));
}

// One triangle's 24 bytes of a vertex attribute: two words per corner.
struct TriangleWords {
    c0: vec2u,
    c1: vec2u,
    c2: vec2u,
}

// Triangle t of the attribute region starting at row `base`: its words start at word 6t,
// row 1.5t, so it spans that row and the next, from their first or last three pairs.
fn triangle_attribute(base: u32, t: u32) -> TriangleWords {
    let row = base + ((3u * t) >> 1u);
    let a = textureLoad(tri_shading, table_texel(row), table_layer(row));
    let b = textureLoad(tri_shading, table_texel(row + 1u), table_layer(row + 1u));
    let odd = (t & 1u) != 0u;
    return TriangleWords(select(a.xy, a.zw, odd), select(a.zw, b.xy, odd), select(b.xy, b.zw, odd));
}

fn triangle_shading(i: u32) -> TriangleShading {
    let base = i * 3u;
    return TriangleShading(shading_row(base), shading_row(base + 1u), shading_row(base + 2u));
}

// The material index of triangle i (TriangleShading.n0.w), one row read.
fn triangle_material(i: u32) -> u32 {
    return bitcast<u32>(shading_row(i * 3u).w);
}

fn triangle_verts(i: u32) -> TriangleVerts {
    let base = i * 3u;
    return TriangleVerts(vert_row(base), vert_row(base + 1u), vert_row(base + 2u));
}
@group(0) @binding(3) var<storage, read> materials: array<Material>;

// Two-level scenes (src/bvh/instances.rs): node 0 is a marker, its first child node 1 (the
// top level's root) and its second empty, a root no one-level tree has; its free index field
// is the row of bvh_nodes where the instance records start, after the nodes' rows. Each record
// (mirrored by InstanceRecord in src/gpu_types.rs) is INSTANCE_ROWS rows, in top-level leaf
// order: three rows of the mesh-from-world map (row i: x_i = dot(r.xyz, p) + r.w), one with
// its tree's root node and INSTANCE_* flags, three of world-from-mesh, three of the normal
// matrix (the inverse transpose of world-from-mesh's linear part, in xyz).
const INSTANCE_ROWS: u32 = 10u;
// The instance's transform mirrors (negative determinant): its triangles' winding is reversed
// in world space, so the front face's normal is the negated cross product.
const INSTANCE_MIRRORED: u32 = 1u;
// Hit.inst of a triangle that belongs to no instance (every triangle of a one-level scene).
const NO_INSTANCE: u32 = 0xffffffffu;

// The row of instance inst's record (the marker node's index field locates the first).
fn instance_record(inst: u32) -> u32 {
    return bvh_row(1u).w + inst * INSTANCE_ROWS;
}

fn instance_row(record: u32, row: u32) -> vec4f {
    return bitcast<vec4f>(bvh_row(record + row));
}

// (root node, flags) of the instance whose record starts at `record`.
fn instance_info(record: u32) -> vec2u {
    return bvh_row(record + 3u).xy;
}

// Point p of a mesh in world space, placed by the instance whose record starts at `record`.
fn instance_point(record: u32, p: vec3f) -> vec3f {
    let p4 = vec4f(p, 1.0);
    return vec3f(dot(instance_row(record, 4u), p4), dot(instance_row(record, 5u), p4), dot(instance_row(record, 6u), p4));
}

// Direction d in world space (tangents: they move with the surface).
fn instance_vector(record: u32, d: vec3f) -> vec3f {
    return vec3f(dot(instance_row(record, 4u).xyz, d), dot(instance_row(record, 5u).xyz, d), dot(instance_row(record, 6u).xyz, d));
}

// Normal n in world space, unnormalised.
fn instance_normal(record: u32, n: vec3f) -> vec3f {
    return vec3f(dot(instance_row(record, 7u).xyz, n), dot(instance_row(record, 8u).xyz, n), dot(instance_row(record, 9u).xyz, n));
}

// -1 where the instance mirrors, else 1.
fn instance_handedness(record: u32) -> f32 {
    return select(1.0, -1.0, (instance_info(record).y & INSTANCE_MIRRORED) != 0u);
}
