//! A test kernel: reads rows of a table texture (lib/table.wgsl) at the given indices, so tests
//! can check that every row comes back bit for bit wherever it falls in the image.
#include "lib/table.wgsl"

@group(0) @binding(0) var table: texture_storage_2d_array<rgba32uint, read>;
@group(0) @binding(1) var<storage, read> table_indices: array<u32>;
@group(0) @binding(2) var<storage, read_write> table_rows: array<vec4u>;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= arrayLength(&table_indices) {
        return;
    }
    let row = table_indices[id.x];
    table_rows[id.x] = textureLoad(table, table_texel(row), table_layer(row));
}
