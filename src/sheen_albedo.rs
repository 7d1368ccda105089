//! The directional-albedo table of the KHR_materials_sheen lobe (shaders/lib/sheen.wgsl),
//! which scales the base beneath the sheen. It travels in the sheen section of the buffer
//! `ggx_albedo_table`, after the GGX tables (ggx_albedo::gpu_table appends it), so kernels
//! need no binding of their own. The values are generated and checked by
//! tests/suite/bsdf/sheen_table.rs.

mod table;

pub use table::{SHEEN_ALBEDO, SIZE};

/// The sheen section in the layout sheen.wgsl reads: per roughness interval j and cos theta
/// interval i, the cell's corners (E(i, j), E(i + 1, j), E(i, j + 1), E(i + 1, j + 1)).
pub fn gpu_section() -> Vec<[f32; 4]> {
    let at = |i: usize, j: usize| SHEEN_ALBEDO[j * SIZE + i];
    let mut out = Vec::with_capacity((SIZE - 1) * (SIZE - 1));
    for j in 0..SIZE - 1 {
        for i in 0..SIZE - 1 {
            out.push([at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    out
}
