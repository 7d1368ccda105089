//! Read-only tables of 16-byte rows held in `texture_2d<u32>` images (src/gpu/table.rs) and
//! read with textureLoad: row i is texel (i mod 2^TABLE_ROW_SHIFT, i / 2^TABLE_ROW_SHIFT).
//! Why textures and not storage buffers: a CPU device (lavapipe) fetches a texel with one
//! vector load per lane, where a storage-buffer load at an offset that varies across lanes is
//! a masked, bounds-checked scalar load per 32-bit word and lane. Measured on lavapipe, BVH
//! nodes and triangle vertices in tables made the Cornell box render 1.19× faster. Rows hold
//! raw bits (an integer format): floats and indices come back exactly, NaN patterns included.

// log2 of the texels per image row: 4096, the widest 2D image every Vulkan device supports.
const TABLE_ROW_SHIFT: u32 = 12u;

// The texel that holds row `row`.
fn table_texel(row: u32) -> vec2u {
    return vec2u(row & ((1u << TABLE_ROW_SHIFT) - 1u), row >> TABLE_ROW_SHIFT);
}
