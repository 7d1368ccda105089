//! A read-only table of 16-byte rows held in a 2D `R32G32B32A32_UINT` storage image, which
//! kernels read with `textureLoad` (a read-only storage texture): row `i` is the texel at
//! `(i mod TABLE_ROW_WIDTH, i / TABLE_ROW_WIDTH)`; shaders/lib/table.wgsl says why
//! tables are storage images.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::instance::DeviceInfo;
use super::shared::{DeviceMemory, Shared};
use super::GpuError;

/// Texels per image row: `1 << TABLE_ROW_SHIFT` (shaders/lib/table.wgsl).
pub const TABLE_ROW_WIDTH: u32 = 1 << crate::shader_constants::TABLE_ROW_SHIFT;

const FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

pub struct Table {
    raw: vk::Image,
    pub(crate) view: vk::ImageView,
    memory: Option<DeviceMemory>,
    /// Rows held (at least one).
    rows: u64,
    shared: Arc<Shared>,
}

impl Table {
    /// Refuses a table of `rows` rows for `what` that `device`'s 2D images cannot hold
    /// (4096 × maxImageDimension2D rows), naming both figures.
    pub(crate) fn check_rows(what: &str, rows: u64, device: &DeviceInfo) -> Result<(), GpuError> {
        let limit = u64::from(device.max_image_dimension_2d) * u64::from(TABLE_ROW_WIDTH);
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

    /// An image for `rows` rows (at least one; at most `max_rows` of the device), in
    /// GENERAL layout (the one storage images are read in) once `record_upload` has run.
    pub(crate) fn new(shared: &Arc<Shared>, name: &str, rows: u64) -> Result<Table, GpuError> {
        let rows = rows.max(1);
        let width = rows.min(u64::from(TABLE_ROW_WIDTH)) as u32;
        let height = rows.div_ceil(u64::from(TABLE_ROW_WIDTH));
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
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST)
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
            shared: shared.clone(),
        };
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(FORMAT)
            .subresource_range(color_range());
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
        let full_rows = self.rows / width;
        let rest = self.rows % width;
        let mut regions = Vec::with_capacity(2);
        let extent_width = self.rows.min(width) as u32;
        if full_rows > 0 {
            regions.push(
                vk::BufferImageCopy::default()
                    .image_subresource(color_layers())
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
                    .buffer_offset(full_rows * width * 16)
                    .image_subresource(color_layers())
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
            .subresource_range(color_range())
    }
}

fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(1)
}

fn color_layers() -> vk::ImageSubresourceLayers {
    vk::ImageSubresourceLayers::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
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
        let device = DeviceInfo::for_tests("test device", "test driver");
        let limit = 4096 * u64::from(TABLE_ROW_WIDTH);
        assert!(Table::check_rows("BVH nodes", limit, &device).is_ok());
        let error = Table::check_rows("BVH nodes", limit + 1, &device).unwrap_err();
        assert_eq!(
            error.to_string(),
            "BVH nodes needs 16777217 rows of 16 bytes in one texture, but test device allows at \
             most 16777216 (4096 × maxImageDimension2D)"
        );
    }
}
