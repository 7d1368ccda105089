//! Wavefront stage 2 (see lib/wavefront.wgsl): the closest hit of every path on this round's
//! ray queue; the path joins the queue of the material class it hit (class 0 for a miss).
#include "lib/wavefront.wgsl"

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let queue = ray_queue();
    // This round's shade fills the shadow queue; the last round's shadow stage has read it.
    // (The other ray queue and the class queues were zeroed by the last round's shadow.)
    if id.x == 0u {
        atomicStore(&queue_lengths[SHADOW_QUEUE], 0u);
    }
    let count = atomicLoad(&queue_lengths[queue]);
    let stride = groups.x * 64u;
    for (var slot = id.x; slot < count; slot += stride) {
        let path = queued_path(queue, slot);
        let hit = trace_closest(paths[path].ray);
        hits[path] = hit;
        var shade_class = 0u;
        if hit.prim != BVH_MISS {
            shade_class = material_class[triangle_material(hit.prim)];
        }
        queue_push(FIRST_CLASS_QUEUE + shade_class, path);
    }
}
