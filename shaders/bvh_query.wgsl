//! A test kernel: traces a buffer of rays through the scene BVH, closest hit and any hit, so
//! tests can compare the GPU traversal with the CPU oracle (neither applies alpha tests).
#include "lib/scene.wgsl"
#include "lib/bvh.wgsl"
#include "lib/alpha_opaque.wgsl"
#include "lib/query_io.wgsl"

@group(0) @binding(4) var<storage, read> query_rays: array<QueryRay>;
@group(0) @binding(5) var<storage, read_write> query_hits: array<QueryHit>;
var<immediate> query: QueryParams;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= query.count {
        return;
    }
    let q = query_rays[id.x];
    let ray = Ray(q.origin.xyz, q.dir.xyz, q.origin.w);
    let hit = trace_closest(ray);
    query_hits[id.x] = QueryHit(hit.t, hit.u, hit.v, hit.prim, u32(trace_any(ray)), hit.inst);
}
