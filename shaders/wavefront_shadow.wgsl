//! Wavefront stage 4 (see lib/wavefront.wgsl): the shadow rays of this round. One that
//! arrives adds its contribution (times what thin walls on the way let through) to its path's
//! sum, and a path that ended at this round's vertex
//! adds its sample to the film.
#include "lib/wavefront.wgsl"

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    // Extend and shade have read this round's ray queue and the class queues; the next round
    // fills them again.
    if id.x == 0u {
        atomicStore(&queue_lengths[ray_queue()], 0u);
        for (var shade_class = 0u; shade_class < dispatch.classes; shade_class++) {
            atomicStore(&queue_lengths[FIRST_CLASS_QUEUE + shade_class], 0u);
        }
    }
    let count = atomicLoad(&queue_lengths[SHADOW_QUEUE]);
    let stride = groups.x * 64u;
    var rays = 0u;
    for (var slot = id.x; slot < count; slot += stride) {
        let path = queued_path(SHADOW_QUEUE, slot);
        let shadow = shadows[path];
        var st = load_path(paths[path]);
        let arrives = trace_shadow(shadow.ray);
        if any(arrives.xyz > vec3f(0.0)) {
            st.sum += shadow.contribution * arrives.xyz;
            paths[path].sum = st.sum;
        }
        if arrives.w > 0.0 {
            st.rays += u32(arrives.w);
            paths[path].rays = st.rays;
        }
        if st.done {
            add_sample(st);
            rays += st.rays;
        }
    }
    count_rays(rays);
}
