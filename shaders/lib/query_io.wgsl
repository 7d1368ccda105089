// The rays and hit records of the ray query kernels: shaders/bvh_query.wgsl (bounce's BVH) and
// the driver ray-query probe (examples/ray_query_probe.rs). Mirrored in src/gpu_types.rs.
struct QueryRay {
    // xyz: origin, w: tmax.
    origin: vec4f,
    dir: vec4f,
}

struct QueryHit {
    t: f32,
    u: f32,
    v: f32,
    prim: u32,
    // 1 when trace_any found an occluder.
    any: u32,
    // The instance hit (NO_INSTANCE: none, or a one-level scene).
    inst: u32,
}

struct QueryParams {
    count: u32,
}
