//! A test kernel for lib/shading_frame.wgsl: evaluates facing_shading_normal, onto_side,
//! volume_absorption and pbr_params on a list of inputs, so tests can compare them with their
//! closed forms. One invocation per query.
#include "lib/shading_frame.wgsl"

struct ShadingFrameQuery {
    // volume_absorption and pbr_params.
    surface: Surface,
    // pbr_params: the columns of to_world (xyz) and, in to_world_x.w, `side`.
    to_world_x: vec4f,
    to_world_y: vec4f,
    to_world_z: vec4f,
    // facing_shading_normal: xyz = the shading normal n.
    normal: vec4f,
    // facing_shading_normal: xyz = wo.
    wo: vec4f,
    // onto_side: xyz = the world direction, w = local_z.
    wi: vec4f,
    // onto_side: xyz = the geometric normal.
    n_geo: vec4f,
    // pbr_params: nonzero = front face, nonzero = energy compensation.
    front: u32,
    energy_compensation: u32,
    _pad0: u32,
    _pad1: u32,
}

struct ShadingFrameResult {
    params: PbrParams,
    // xyz: facing_shading_normal(normal, wo).
    facing_normal: vec4f,
    // xyz: onto_side(wi, wi.w, n_geo).
    on_side: vec4f,
    // xyz: volume_absorption(surface).
    absorption: vec4f,
}

struct ShadingFrameParams {
    count: u32,
}

@group(0) @binding(4) var<storage, read> shading_frame_queries: array<ShadingFrameQuery>;
@group(0) @binding(5) var<storage, read_write> shading_frame_results: array<ShadingFrameResult>;
var<immediate> shading_frame_params: ShadingFrameParams;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= shading_frame_params.count {
        return;
    }
    let q = shading_frame_queries[id.x];
    let to_world = mat3x3f(q.to_world_x.xyz, q.to_world_y.xyz, q.to_world_z.xyz);
    var r: ShadingFrameResult;
    r.params = pbr_params(q.surface, to_world, q.to_world_x.w, q.front != 0u, q.energy_compensation != 0u);
    r.facing_normal = vec4f(facing_shading_normal(q.normal.xyz, q.wo.xyz), 0.0);
    r.on_side = vec4f(onto_side(q.wi.xyz, q.wi.w, q.n_geo.xyz), 0.0);
    r.absorption = vec4f(volume_absorption(q.surface), 0.0);
    shading_frame_results[id.x] = r;
}
