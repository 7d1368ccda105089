//! Wavefront stage 1 (see lib/wavefront.wgsl): every pixel of the band that takes samples
//! starts its path for sample `dispatch.sample_index`, onto ray queue 0.
#include "lib/wavefront.wgsl"

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let pixels = band_pixels();
    let stride = groups.x * 64u;
    for (var item = id.x; item < pixels; item += stride) {
        let row = dispatch.row_start + item / frame.width;
        let column = item % frame.width;
        let adaptive = FEATURE_ADAPTIVE && (frame.flags & FLAG_ADAPTIVE) != 0u;
        if adaptive && active_mask[row * frame.width + column] == 0u {
            continue;
        }
        paths[item] = store_path(path_start(vec2u(column, row), dispatch.sample_index));
        queue_push(0u, item);
    }
}
