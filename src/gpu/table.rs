//! A read-only table of 16-byte rows held in a 2D-array `R32G32B32A32_UINT` storage image,
//! which kernels read with `textureLoad` (a read-only storage texture): row `i` is the texel at
//! `(i mod TABLE_ROW_WIDTH, (i / TABLE_ROW_WIDTH) mod LAYER_HEIGHT)` of layer
//! `i / TABLE_LAYER_ROWS`; shaders/lib/table.wgsl says why tables are storage images in
//! layers.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::instance::DeviceInfo;
use super::shared::{DeviceMemory, Shared};
use super::GpuError;

/// Texels per image row: `1 << TABLE_ROW_SHIFT` (shaders/lib/table.wgsl).
pub const TABLE_ROW_WIDTH: u32 = 1 << crate::shader_constants::TABLE_ROW_SHIFT;

/// Image rows per layer: `1 << TABLE_LAYER_SHIFT` (at most 4096, which every device's 2D
/// images reach).
const LAYER_HEIGHT: u32 = 1 << crate::shader_constants::TABLE_LAYER_SHIFT;

/// Table rows per layer.
pub const TABLE_LAYER_ROWS: u64 = TABLE_ROW_WIDTH as u64 * LAYER_HEIGHT as u64;

pub(super) const FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;
pub(super) const USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::from_raw(
    vk::ImageUsageFlags::STORAGE.as_raw() | vk::ImageUsageFlags::TRANSFER_DST.as_raw(),
);

pub struct Table {
    raw: vk::Image,
    pub(crate) view: vk::ImageView,
    memory: Option<DeviceMemory>,
    /// Rows held (at least one).
    rows: u64,
    /// Layers of the image (at least one).
    layers: u32,
    shared: Arc<Shared>,
}

/// The most rows a table on `device` holds: TABLE_LAYER_ROWS a layer, as many layers and
/// bytes as its table images may have.
pub fn max_table_rows(device: &DeviceInfo) -> u64 {
    (u64::from(device.max_table_layers) * TABLE_LAYER_ROWS).min(device.max_table_bytes / 16)
}

impl Table {
    /// Refuses a table of `rows` rows for `what` that `device` cannot hold
    /// ([`max_table_rows`]), naming both figures.
    pub(crate) fn check_rows(what: &str, rows: u64, device: &DeviceInfo) -> Result<(), GpuError> {
        let limit = max_table_rows(device);
        if rows > limit {
            return Err(GpuError::TableTooLarge {
                what: what.to_string(),
                rows,
                limit,
                device: device.name.clone(),
            });
        }
        Ok(())
    }

    /// An image for `rows` rows (at least one; at most what `check_rows` allows), in
    /// GENERAL layout (the one storage images are read in) once `record_upload` has run. A
    /// table of one layer is only as wide and high as its rows need.
    pub(crate) fn new(shared: &Arc<Shared>, name: &str, rows: u64) -> Result<Table, GpuError> {
        let rows = rows.max(1);
        let layers = rows.div_ceil(TABLE_LAYER_ROWS) as u32;
        let width = rows.min(u64::from(TABLE_ROW_WIDTH)) as u32;
        let height = rows
            .div_ceil(u64::from(TABLE_ROW_WIDTH))
            .min(u64::from(LAYER_HEIGHT));
        let device = &shared.device;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(FORMAT)
            .extent(vk::Extent3D {
                width,
                height: height as u32,
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(layers)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(USAGE)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info; the image is destroyed in Drop.
        let raw = unsafe { device.create_image(&info, None) }
            .map_err(|e| GpuError::vk(&format!("creating image {name}"), e))?;
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { device.get_image_memory_requirements(raw) };
        let bound =
            shared.allocate_bound(name, requirements, MemoryLocation::GpuOnly, false, |a| {
                // SAFETY: the allocation satisfies the image's requirements and outlives it.
                unsafe { device.bind_image_memory(raw, a.memory(), a.offset()) }
            });
        let memory = match bound {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: the image has no memory bound and is not in use.
                unsafe { device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let mut table = Table {
            raw,
            view: vk::ImageView::null(),
            memory: Some(memory),
            rows,
            layers,
            shared: shared.clone(),
        };
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D_ARRAY)
            .format(FORMAT)
            .subresource_range(color_range(layers));
        // SAFETY: the image is valid and has memory bound; the view is destroyed in Drop.
        table.view = unsafe { device.create_image_view(&view_info, None) }
            .map_err(|e| GpuError::vk(&format!("creating the view of {name}"), e))?;
        shared.name_object(raw, name);
        Ok(table)
    }

    /// Records the copy of `staging` (the rows, 16 bytes each, `rows` of them) into the image,
    /// with the layout transitions around it.
    ///
    /// # Safety
    /// `cb` must be recording on the table's device, and `staging` must stay alive until the
    /// submission completes.
    pub(crate) unsafe fn record_upload(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        staging: &Buffer,
    ) {
        let width = u64::from(TABLE_ROW_WIDTH);
        let extent_width = self.rows.min(width) as u32;
        // Per layer: its whole image rows, then the partial one the last layer may end with.
        let mut regions = Vec::with_capacity(self.layers as usize + 1);
        for layer in 0..self.layers {
            let first = u64::from(layer) * TABLE_LAYER_ROWS;
            let rows = (self.rows - first).min(TABLE_LAYER_ROWS);
            let (full_rows, rest) = (rows / width, rows % width);
            if full_rows > 0 {
                regions.push(
                    vk::BufferImageCopy::default()
                        .buffer_offset(first * 16)
                        .image_subresource(color_layer(layer))
                        .image_extent(vk::Extent3D {
                            width: extent_width,
                            height: full_rows as u32,
                            depth: 1,
                        }),
                );
            }
            if rest > 0 {
                regions.push(
                    vk::BufferImageCopy::default()
                        .buffer_offset((first + full_rows * width) * 16)
                        .image_subresource(color_layer(layer))
                        .image_offset(vk::Offset3D {
                            x: 0,
                            y: full_rows as i32,
                            z: 0,
                        })
                        .image_extent(vk::Extent3D {
                            width: rest as u32,
                            height: 1,
                            depth: 1,
                        }),
                );
            }
        }
        let to_transfer = [self.transition(
            (vk::ImageLayout::UNDEFINED, vk::AccessFlags::empty()),
            (
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
            ),
        )];
        let to_shader = [self.transition(
            (
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
            ),
            (vk::ImageLayout::GENERAL, vk::AccessFlags::SHADER_READ),
        )];
        // SAFETY: guaranteed by the caller.
        unsafe {
            device.cmd_pipeline_barrier(
                cb,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &to_transfer,
            );
            if !regions.is_empty() {
                device.cmd_copy_buffer_to_image(
                    cb,
                    staging.raw,
                    self.raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &regions,
                );
            }
            device.cmd_pipeline_barrier(
                cb,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &to_shader,
            );
        }
    }
}

impl Table {
    /// The barrier that moves the whole image from one (layout, access) to another.
    fn transition(
        &self,
        (old_layout, src_access): (vk::ImageLayout, vk::AccessFlags),
        (new_layout, dst_access): (vk::ImageLayout, vk::AccessFlags),
    ) -> vk::ImageMemoryBarrier<'static> {
        vk::ImageMemoryBarrier::default()
            .src_access_mask(src_access)
            .dst_access_mask(dst_access)
            .old_layout(old_layout)
            .new_layout(new_layout)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(self.raw)
            .subresource_range(color_range(self.layers))
    }
}

fn color_range(layers: u32) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(layers)
}

fn color_layer(layer: u32) -> vk::ImageSubresourceLayers {
    vk::ImageSubresourceLayers::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .base_array_layer(layer)
        .layer_count(1)
}

impl Drop for Table {
    fn drop(&mut self) {
        // SAFETY: every submission that used the image has been waited for.
        unsafe {
            if self.view != vk::ImageView::null() {
                self.shared.device.destroy_image_view(self.view, None);
            }
            self.shared.device.destroy_image(self.raw, None);
        }
        if let Some(memory) = self.memory.take() {
            self.shared.free(memory);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_the_device_cannot_hold_is_refused_with_both_figures() {
        // 256 layers and 2 GiB, the least any device allows: the bytes bound first.
        let mut device = DeviceInfo::for_tests("test device", "test driver");
        let limit = (1 << 31) / 16;
        assert!(Table::check_rows("BVH nodes", limit, &device).is_ok());
        let error = Table::check_rows("BVH nodes", limit + 1, &device).unwrap_err();
        assert_eq!(
            error.to_string(),
            "BVH nodes needs 134217729 rows of 16 bytes in one texture, but test device allows at \
             most 134217728 (its image arrays' layers and size)"
        );
        // With more bytes, the layers.
        device.max_table_bytes = 1 << 40;
        let limit = 256 * TABLE_LAYER_ROWS;
        assert!(Table::check_rows("BVH nodes", limit, &device).is_ok());
        assert!(Table::check_rows("BVH nodes", limit + 1, &device).is_err());
    }
}
