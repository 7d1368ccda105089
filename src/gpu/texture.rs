//! A read-only table of 16-byte rows held in a 2D `R32G32B32A32_UINT` image, which kernels
//! read with `textureLoad` (a sampled image without a sampler): row `i` is the texel at
//! `(i mod TEXTURE_ROW_WIDTH, i / TEXTURE_ROW_WIDTH)`; shaders/lib/table.wgsl says why
//! tables are textures.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::instance::DeviceInfo;
use super::shared::{DeviceMemory, Shared};
use super::GpuError;

/// Texels per image row: `1 << TABLE_ROW_SHIFT` (shaders/lib/table.wgsl).
pub const TEXTURE_ROW_WIDTH: u32 = 1 << crate::shader_constants::TABLE_ROW_SHIFT;

const FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

pub struct Texture {
    raw: vk::Image,
    pub(crate) view: vk::ImageView,
    memory: Option<DeviceMemory>,
    pub rows: u64,
    pub name: String,
    shared: Arc<Shared>,
}

impl Texture {
    /// Refuses a table of `rows` rows for `what` that `device`'s 2D images cannot hold
    /// (4096 × maxImageDimension2D rows), naming both figures.
    pub(crate) fn check_rows(what: &str, rows: u64, device: &DeviceInfo) -> Result<(), GpuError> {
        let limit = u64::from(device.max_image_dimension_2d) * u64::from(TEXTURE_ROW_WIDTH);
        if rows > limit {
            return Err(GpuError::TextureTooLarge {
                what: what.to_string(),
                rows,
                limit,
                device: device.name.clone(),
            });
        }
        Ok(())
    }

    /// An image for `rows` rows (at least one; at most `max_rows` of the device), in
    /// SHADER_READ_ONLY_OPTIMAL layout once `record_upload` has run.
    pub(crate) fn new(shared: &Arc<Shared>, name: &str, rows: u64) -> Result<Texture, GpuError> {
        let rows = rows.max(1);
        let width = rows.min(u64::from(TEXTURE_ROW_WIDTH)) as u32;
        let height = rows.div_ceil(u64::from(TEXTURE_ROW_WIDTH));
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
            .usage(vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info; the image is destroyed in Drop.
        let raw = unsafe { device.create_image(&info, None) }
            .map_err(|e| GpuError::vk(&format!("creating image {name}"), e))?;
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { device.get_image_memory_requirements(raw) };
        let memory = match shared.allocate(name, requirements, MemoryLocation::GpuOnly, false) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: the image has no memory bound and is not in use.
                unsafe { device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        let allocation = &memory.allocation;
        // SAFETY: the allocation satisfies the image's requirements and outlives it.
        if let Err(e) =
            unsafe { device.bind_image_memory(raw, allocation.memory(), allocation.offset()) }
        {
            // SAFETY: as above, nothing uses the image yet.
            unsafe { device.destroy_image(raw, None) };
            shared.free(memory);
            return Err(GpuError::vk(&format!("binding memory of {name}"), e));
        }
        let mut texture = Texture {
            raw,
            view: vk::ImageView::null(),
            memory: Some(memory),
            rows,
            name: name.to_string(),
            shared: shared.clone(),
        };
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(FORMAT)
            .subresource_range(color_range());
        // SAFETY: the image is valid and has memory bound; the view is destroyed in Drop.
        texture.view = unsafe { device.create_image_view(&view_info, None) }
            .map_err(|e| GpuError::vk(&format!("creating the view of {name}"), e))?;
        shared.name_object(raw, name);
        Ok(texture)
    }

    /// Records the copy of `staging` (the rows, 16 bytes each, `rows` of them) into the image,
    /// with the layout transitions around it.
    ///
    /// # Safety
    /// `cb` must be recording on the texture's device, and `staging` must stay alive until the
    /// submission completes.
    pub(crate) unsafe fn record_upload(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        staging: &Buffer,
    ) {
        let width = u64::from(TEXTURE_ROW_WIDTH);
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
        let to_transfer = [vk::ImageMemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::empty())
            .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(self.raw)
            .subresource_range(color_range())];
        let to_shader = [vk::ImageMemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::SHADER_READ)
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(self.raw)
            .subresource_range(color_range())];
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

impl Drop for Texture {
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
        let limit = 4096 * u64::from(TEXTURE_ROW_WIDTH);
        assert!(Texture::check_rows("BVH nodes", limit, &device).is_ok());
        let error = Texture::check_rows("BVH nodes", limit + 1, &device).unwrap_err();
        assert_eq!(
            error.to_string(),
            "BVH nodes needs 16777217 rows of 16 bytes in one texture, but test device allows at \
             most 16777216 (4096 × maxImageDimension2D)"
        );
    }
}
