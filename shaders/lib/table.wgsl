//! Read-only tables of 16-byte rows held in `texture_storage_2d_array<rgba32uint, read>` images
//! (src/gpu/table.rs) and read with textureLoad: row i is texel (i mod 2^TABLE_ROW_SHIFT,
//! (i / 2^TABLE_ROW_SHIFT) mod 2^TABLE_LAYER_SHIFT) of layer i / 2^(TABLE_ROW_SHIFT +
//! TABLE_LAYER_SHIFT). Rows hold raw bits (an integer format): floats and indices come back
//! exactly, NaN patterns included.
//!
//! Why layers: one 2D image holds 4096 × maxImageDimension2D rows (64M on lavapipe), which a
//! scene of 21M unique triangles (three rows of vertices each) already fills; the layers of an
//! array hold as many as the device's image limits allow (256M rows on lavapipe, whose
//! maxResourceSize is 4 GiB; src/gpu/table.rs `max_table_rows`).
//!
//! Why images and not storage buffers: a CPU device (lavapipe) loads a texel with one vector
//! load per lane, where a storage-buffer load at an offset that varies across lanes is a
//! masked, bounds-checked scalar load per 32-bit word and lane. Measured on lavapipe, BVH
//! nodes and triangle vertices in tables made the Cornell box render 1.19× faster.
//!
//! Why storage images and not sampled ones: lavapipe reads both through a function call, but
//! a sampled image's fetch takes a level of detail per lane, so it loads each lane's mip
//! level size and offset before the texel; a storage image has one level. Measured on
//! lavapipe (Mesa 25.0.7) against sampled images: 0.81 of the time on the Cornell box, 0.83 on
//! the sky-lit outdoor scene, with identical images.

// log2 of the texels per image row: 4096, the widest 2D image every Vulkan device supports.
const TABLE_ROW_SHIFT: u32 = 12u;

// log2 of the image rows per layer: 256, so every table past 1M rows spans layers (and the
// tests that render large scenes read across layer boundaries).
const TABLE_LAYER_SHIFT: u32 = 8u;

// The texel that holds row `row`, in its layer (`table_layer`).
fn table_texel(row: u32) -> vec2u {
    let y = (row >> TABLE_ROW_SHIFT) & ((1u << TABLE_LAYER_SHIFT) - 1u);
    return vec2u(row & ((1u << TABLE_ROW_SHIFT) - 1u), y);
}

// The layer that holds row `row`.
fn table_layer(row: u32) -> u32 {
    return row >> (TABLE_ROW_SHIFT + TABLE_LAYER_SHIFT);
}
