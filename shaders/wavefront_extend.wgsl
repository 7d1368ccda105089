//! Wavefront stage 2 (see lib/wavefront.wgsl): the closest hit of every path on this round's
//! ray queue.
#include "lib/wavefront.wgsl"

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let queue = ray_queue();
    // Shade fills these two this round; nothing reads them in this stage.
    if id.x == 0u {
        atomicStore(&queue_lengths[queue ^ 1u], 0u);
        atomicStore(&queue_lengths[SHADOW_QUEUE], 0u);
    }
    let count = atomicLoad(&queue_lengths[queue]);
    let stride = groups.x * 64u;
    for (var slot = id.x; slot < count; slot += stride) {
        let path = queued_path(queue, slot);
        hits[path] = trace_closest(paths[path].ray);
    }
}
