//! Wavefront stage 3 (see lib/wavefront.wgsl), one dispatch per material class: every path on
//! the class's queue scatters at its hit. A path that goes on joins the next round's ray
//! queue; its light sample joins the shadow queue; a path that ended with no shadow test
//! pending adds its sample now.
#include "lib/wavefront.wgsl"

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let queue = FIRST_CLASS_QUEUE + dispatch.material_class;
    let count = atomicLoad(&queue_lengths[queue]);
    let next_queue = ray_queue() ^ 1u;
    let stride = groups.x * 64u;
    var rays = 0u;
    for (var slot = id.x; slot < count; slot += stride) {
        let path = queued_path(queue, slot);
        let next = path_scatter(load_path(paths[path]), hits[path]);
        if next.shadow.pending {
            shadows[path] = StoredShadow(next.shadow.ray, next.shadow.contribution);
            queue_push(SHADOW_QUEUE, path);
        } else if next.state.done {
            add_sample(next.state);
            rays += next.state.rays;
        }
        if !next.state.done {
            queue_push(next_queue, path);
        }
        if !next.state.done || next.shadow.pending {
            paths[path] = store_path(next.state);
        }
    }
    count_rays(rays);
}
