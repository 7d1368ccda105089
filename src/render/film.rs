//! The accumulation film on the device and how it is cut into bands: each dispatch covers a
//! band of rows small enough for one storage binding (lavapipe: 128 MiB) and short enough for
//! a real GPU's watchdog, with its byte offset aligned as the device requires.

use crate::gpu::DeviceInfo;
use crate::gpu_types;

/// Bytes per film pixel: rgb sum and sample count, as `vec4f`.
pub const PIXEL_BYTES: u64 = 16;
/// Most pixels one dispatch covers, to keep each dispatch short on a real GPU.
pub const MAX_PIXELS_PER_DISPATCH: u64 = 1 << 20;

/// Rows [start, start + count) of the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Band {
    pub row_start: u32,
    pub row_count: u32,
}

impl Band {
    pub fn byte_offset(&self, width: u32) -> u64 {
        u64::from(self.row_start) * u64::from(width) * PIXEL_BYTES
    }

    pub fn byte_len(&self, width: u32) -> u64 {
        u64::from(self.row_count) * u64::from(width) * PIXEL_BYTES
    }

    /// The stride by which a dispatch's rows of workgroups visit the band's `groups` rows of
    /// tiles: dispatch row r shades tile row r * stride mod groups. lavapipe hands each of its
    /// threads one contiguous range of workgroups; rows in image order gave one thread the
    /// sky and the other the ground, and left a core idle for a third of the time. A stride
    /// near the golden section and coprime to the row count is a bijection whose every
    /// contiguous range of dispatch rows spreads over the whole band.
    /// (`groups` is at most 2^16, so the kernel's `r * stride` fits in a u32.)
    pub fn tile_row_stride(groups: u32) -> u32 {
        // Above 2^16 rows the kernel's product could overflow: keep image order there.
        if groups <= 2 || groups > 1 << 16 {
            return 1;
        }
        let mut stride = (f64::from(groups) * 0.618_034).round() as u32;
        while gcd(u64::from(stride), u64::from(groups)) != 1 {
            stride += 1;
        }
        stride
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The device memory of a film: radiance sums and second moments, the two AOV buffers
/// when asked for, and the adaptive mask (see `Session::new`).
pub fn device_bytes(width: u32, height: u32, aovs: bool, adaptive: bool) -> u64 {
    let pixels = u64::from(width) * u64::from(height);
    let planes = if aovs { 4 } else { 2 };
    pixels * PIXEL_BYTES * planes + if adaptive { pixels * 4 } else { 0 }
}

/// Splits the image into bands that respect the device's binding range, offset alignment
/// and workgroup-count limits.
pub fn plan_bands(width: u32, height: u32, device: &DeviceInfo, rows_per_group: u32) -> Vec<Band> {
    let row_bytes = u64::from(width) * PIXEL_BYTES;
    let by_range = device.max_storage_buffer_range / row_bytes;
    let by_time = (MAX_PIXELS_PER_DISPATCH / u64::from(width)).max(1);
    let by_groups = u64::from(device.max_workgroup_count[1]) * u64::from(rows_per_group);
    let mut rows = u64::from(height)
        .min(by_range)
        .min(by_time)
        .min(by_groups)
        .max(1);
    // Every band but the last must end on an offset the device can bind at.
    let align = device.min_storage_buffer_offset_alignment.max(1);
    let step = align / gcd(row_bytes, align);
    if rows < u64::from(height) && rows > step {
        rows -= rows % step;
    }
    let rows = rows as u32;
    (0..height)
        .step_by(rows as usize)
        .map(|row_start| Band {
            row_start,
            row_count: rows.min(height - row_start),
        })
        .collect()
}

const _: () = assert!(std::mem::size_of::<[f32; 4]>() as u64 == PIXEL_BYTES);
const _: () = assert!(std::mem::size_of::<gpu_types::Dispatch>() == 16);

#[cfg(test)]
mod tests {
    use super::Band;

    #[test]
    fn the_tile_row_stride_is_a_permutation_that_spreads_each_half_over_the_band() {
        for groups in 1..=300u32 {
            let stride = Band::tile_row_stride(groups);
            let rows: Vec<u32> = (0..groups).map(|r| r * stride % groups).collect();
            let mut sorted = rows.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..groups).collect::<Vec<_>>(), "{groups} rows");
            // The first half of the dispatch (one of two threads) covers both halves of the
            // band about equally, where image order would give it the top half alone.
            if groups >= 16 {
                let half = groups / 2;
                let top = rows[..half as usize].iter().filter(|&&r| r < half).count();
                assert!(
                    (top as f64 - f64::from(half) / 2.0).abs() <= f64::from(half) * 0.2 + 1.0,
                    "{groups} rows: {top} of the first {half} in the top half"
                );
            }
        }
        // Beyond 2^16 rows the kernel's product could overflow: image order.
        assert_eq!(Band::tile_row_stride(1 << 17), 1);
        assert!(u64::from(Band::tile_row_stride(1 << 16)) * (1 << 16) < 1 << 32);
    }
}
