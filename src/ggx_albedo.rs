//! The GGX albedo tables that the energy compensation of shaders/lib/gltf_bsdf.wgsl reads
//! (through shaders/lib/ggx_albedo.wgsl) from the storage buffer `ggx_albedo_table`: every
//! kernel that includes the glTF BSDF binds `gpu_table()` there. The values are generated and
//! checked by tests/suite/bsdf/albedo_table.rs.

mod table;

pub use table::{GGX_ALBEDO, GGX_ALBEDO_AVERAGE, SIZE};

/// The name of the storage buffer the kernels declare for the table.
pub const BINDING: &str = "ggx_albedo_table";

/// The buffer's contents in the layout ggx_albedo.wgsl reads: per roughness row, for each
/// interval between neighbouring cos theta nodes, (E, E_s) at both ends; then per roughness
/// row the averages (E, E_s, E_s / E, 0); then the sheen section of crate::sheen_albedo.
pub fn gpu_table() -> Vec<[f32; 4]> {
    let mut out = Vec::with_capacity(SIZE * SIZE + crate::sheen_albedo::SIZE.pow(2));
    for row in GGX_ALBEDO.chunks_exact(SIZE) {
        for pair in row.windows(2) {
            out.push([pair[0][0], pair[0][1], pair[1][0], pair[1][1]]);
        }
    }
    out.extend(GGX_ALBEDO_AVERAGE.iter().map(|[a, b, c]| [*a, *b, *c, 0.0]));
    out.extend(crate::sheen_albedo::gpu_section());
    out
}
