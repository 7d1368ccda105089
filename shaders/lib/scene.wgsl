//! Scene data bound to every kernel that traces rays: the flattened BVH, the triangles in BVH
//! leaf order, their shading data and the materials. Mirrored in src/gpu_types.rs.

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

// World-space vertices of one triangle; front face counter-clockwise. w is unused.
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

// Lambertian albedo (rgb) and emitted radiance (rgb, front face only). w unused.
struct Material {
    base_color: vec4f,
    emission: vec4f,
}

const BVH_EMPTY: u32 = 0xffffffffu;

@group(0) @binding(0) var<storage, read> bvh_nodes: array<BvhNode>;
@group(0) @binding(1) var<storage, read> tri_verts: array<TriangleVerts>;
@group(0) @binding(2) var<storage, read> tri_shading: array<TriangleShading>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
