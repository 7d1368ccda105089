//! The accumulation film on the device and how it is cut into bands: each band of rows is small
//! enough for one storage binding (lavapipe: 128 MiB), with its byte offset aligned as the
//! device requires, and bounded in pixels. (What keeps each submission short for a GPU's
//! watchdog is the render loop, which cuts a band's samples into parts where they would not
//! fit: see `Session::pass`.)

use crate::gpu::DeviceInfo;
use crate::gpu_types;

/// Bytes per film pixel: rgb sum and sample count, as `vec4f`.
pub const PIXEL_BYTES: u64 = 16;
/// Most pixels one band holds.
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
pub fn plan_bands(width: u32, height: u32, device: &DeviceInfo) -> Vec<Band> {
    let row_bytes = u64::from(width) * PIXEL_BYTES;
    let by_range = device.max_storage_buffer_range / row_bytes;
    let by_time = (MAX_PIXELS_PER_DISPATCH / u64::from(width)).max(1);
    let mut rows = u64::from(height).min(by_range).min(by_time).max(1);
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
const _: () = assert!(std::mem::size_of::<gpu_types::Dispatch>() == 24);
