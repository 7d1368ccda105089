//! The rows of the `tri_shading` table (shaders/lib/scene.wgsl): a header row, each
//! leaf-order triangle's shading rows, then one region per vertex attribute the scene has
//! (UV set 0, UV set 1, COLOR_0, tangents).
//!
//! The attributes live in the table, not in storage buffers of their own, because a table
//! reaches the device's image limits (4 GiB on lavapipe) where one storage binding
//! stops at maxStorageBufferRange (128 MiB there: the UVs of 5.6M triangles); and because a
//! CPU device loads a table row with one vector load per lane (shaders/lib/table.wgsl).
//! Vulkan promises only four storage images per stage, so they share the shading table
//! rather than taking tables of their own.
//!
//! The header holds each region's first row (x: UV set 0, y: UV set 1, z: COLOR_0,
//! w: tangents), 0 where the scene lacks the attribute (row 0 is the header, so no region
//! starts there). Each attribute is 24 bytes per triangle (three corners of two words),
//! packed densely: triangle t's words start at word 6t of its region, row 1.5t, so a
//! triangle spans two rows whichever its parity; one zero row after each region keeps the
//! last triangle's second read inside it.

use crate::gpu_types as g;

/// Bytes per table row.
const ROW_BYTES: usize = 16;

/// What pads a region to whole rows and its zero row after: at most two rows.
static ZEROS: [u8; 2 * ROW_BYTES] = [0; 2 * ROW_BYTES];

/// The table's rows: the header, then slices of the arrays it is made of, in order, so that
/// the upload copies each array once (`gpu::Context::upload_table_parts`).
pub struct ShadingTable<'a> {
    header: [u8; ROW_BYTES],
    rest: Vec<&'a [u8]>,
}

impl<'a> ShadingTable<'a> {
    /// The table of `shading` and the attribute arrays (UV set 0, UV set 1, COLOR_0,
    /// tangents; empty where absent), 24 bytes per triangle each.
    pub fn new(shading: &'a [g::TriangleShading], attributes: [&'a [u8]; 4]) -> Self {
        let shading: &[u8] = bytemuck::cast_slice(shading);
        let mut rest = vec![shading];
        let mut bytes = ROW_BYTES + shading.len();
        let mut header = [0u32; 4];
        for (base, region) in header.iter_mut().zip(attributes) {
            if region.is_empty() {
                continue;
            }
            *base = (bytes / ROW_BYTES) as u32;
            // To a whole row, then the one zero row the last triangle's second read may touch.
            let padded = (bytes + region.len()).next_multiple_of(ROW_BYTES) + ROW_BYTES;
            rest.push(region);
            rest.push(&ZEROS[..padded - bytes - region.len()]);
            bytes = padded;
        }
        ShadingTable {
            header: bytemuck::cast(header),
            rest,
        }
    }

    /// The rows, as slices to copy one after the other.
    pub fn parts(&self) -> Vec<&[u8]> {
        let mut out = vec![&self.header[..]];
        out.extend(self.rest.iter().copied());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads triangle t's six words from region `base` as shaders/lib/scene.wgsl
    /// `triangle_attribute` does: rows base + floor(1.5 t) and the next, the first or last
    /// three pairs by parity.
    fn read_like_the_kernel(table: &[u8], base: u32, t: u32) -> [u32; 6] {
        let row = |i: u32| -> [u32; 4] {
            let at = i as usize * ROW_BYTES;
            bytemuck::pod_read_unaligned(&table[at..at + ROW_BYTES])
        };
        let r = base + (3 * t) / 2;
        let (a, b) = (row(r), row(r + 1));
        if t % 2 == 0 {
            [a[0], a[1], a[2], a[3], b[0], b[1]]
        } else {
            [a[2], a[3], b[0], b[1], b[2], b[3]]
        }
    }

    #[test]
    fn each_triangle_reads_back_its_own_words_and_absent_regions_are_zero() {
        let shading = vec![g::TriangleShading::default(); 5];
        for triangles in [1u32, 2, 5] {
            let words =
                |tag: u32| -> Vec<u32> { (0..6 * triangles).map(|w| tag << 16 | w).collect() };
            let (uv0, colors) = (words(1), words(3));
            let attributes = [
                bytemuck::cast_slice(&uv0),
                &[],
                bytemuck::cast_slice(&colors),
                &[],
            ];
            let table = ShadingTable::new(&shading, attributes).parts().concat();
            assert_eq!(table.len() % ROW_BYTES, 0);
            let header: [u32; 4] = bytemuck::pod_read_unaligned(&table[..ROW_BYTES]);
            assert_eq!(
                header[0],
                1 + 3 * 5,
                "UVs start after the header and shading rows"
            );
            assert_eq!((header[1], header[3]), (0, 0));
            for (base, expected) in [(header[0], &uv0), (header[2], &colors)] {
                for t in 0..triangles {
                    let got = read_like_the_kernel(&table, base, t);
                    assert_eq!(got[..], expected[6 * t as usize..6 * t as usize + 6], "{t}");
                }
            }
            // The last read stays inside the table.
            let last = header[2] + (3 * (triangles - 1)) / 2 + 1;
            assert!((last as usize + 1) * ROW_BYTES <= table.len());
        }
    }
}
