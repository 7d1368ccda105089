//! A test kernel: evaluates `surface_at` and `emission_at` at a list of hit points, so tests
//! can compare every material parameter with what the host expects.
#include "lib/surface.wgsl"

struct SurfaceQuery {
    prim: u32,
    bary_u: f32,
    bary_v: f32,
    _pad: u32,
}

struct SurfaceQueryParams {
    count: u32,
}

@group(0) @binding(4) var<storage, read> surface_queries: array<SurfaceQuery>;
@group(0) @binding(5) var<storage, read_write> surface_results: array<Surface>;
// rgb: emission_at at the same point (what light sampling sees).
@group(0) @binding(6) var<storage, read_write> emission_results: array<vec4f>;
var<immediate> surface_query: SurfaceQueryParams;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= surface_query.count {
        return;
    }
    let q = surface_queries[id.x];
    let v = triangle_verts(q.prim);
    let ng = normalize(cross(v.p1.xyz - v.p0.xyz, v.p2.xyz - v.p0.xyz));
    surface_results[id.x] = surface_at(q.prim, NO_INSTANCE, q.bary_u, q.bary_v, ng, NO_FOOTPRINT);
    emission_results[id.x] = vec4f(emission_at(q.prim, q.bary_u, q.bary_v), 0.0);
}
