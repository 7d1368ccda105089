//! A buffer with its memory: `{raw, allocation, size, name}`, freed on drop.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::shared::{DeviceMemory, Shared};
use super::GpuError;

pub struct Buffer {
    pub(crate) raw: vk::Buffer,
    memory: Option<DeviceMemory>,
    pub size: u64,
    pub name: String,
    shared: Arc<Shared>,
}

impl Buffer {
    pub(crate) fn new(
        shared: &Arc<Shared>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer, GpuError> {
        let device = &shared.device;
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let out_of_memory = |size| {
            shared
                .memory
                .out_of_memory(name, size, shared.memory.in_use())
        };
        // SAFETY: valid device and create info; the buffer is destroyed in Drop.
        let raw = unsafe { device.create_buffer(&info, None) }.map_err(|e| match e {
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => out_of_memory(size),
            e => GpuError::vk(&format!("creating buffer {name}"), e),
        })?;
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { device.get_buffer_memory_requirements(raw) };
        let bound = shared.allocate_bound(name, requirements, location, true, |a| {
            // SAFETY: the allocation satisfies the buffer's requirements and outlives it.
            unsafe { device.bind_buffer_memory(raw, a.memory(), a.offset()) }
        });
        let memory = match bound {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: the buffer has no memory bound and is not in use.
                unsafe { device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        shared.name_object(raw, name);
        Ok(Buffer {
            raw,
            memory: Some(memory),
            size,
            name: name.to_string(),
            shared: shared.clone(),
        })
    }

    /// Copies `parts`, one after the other, into the start of a host-visible buffer; the rest
    /// of it becomes zeros. (Spares the caller concatenating large arrays first.)
    pub(crate) fn write_parts(&mut self, parts: &[&[u8]]) -> Result<(), GpuError> {
        let size = self.size as usize;
        let total: usize = parts.iter().map(|p| p.len()).sum();
        let slice = self
            .memory
            .as_mut()
            .and_then(|m| m.allocation.mapped_slice_mut())
            .ok_or_else(|| GpuError::Allocation(format!("{} is not host visible", self.name)))?;
        let dst = slice
            .get_mut(..size)
            .filter(|dst| total <= dst.len())
            .ok_or_else(|| GpuError::Allocation(format!("{} is too small", self.name)))?;
        let (mut head, tail) = dst.split_at_mut(total);
        for part in parts {
            let (now, rest) = head.split_at_mut(part.len());
            now.copy_from_slice(part);
            head = rest;
        }
        tail.fill(0);
        Ok(())
    }

    /// Copies a host-visible buffer's contents out.
    pub(crate) fn read(&self) -> Result<Vec<u8>, GpuError> {
        let slice = self
            .memory
            .as_ref()
            .and_then(|m| m.allocation.mapped_slice())
            .ok_or_else(|| GpuError::Allocation(format!("{} is not host visible", self.name)))?;
        Ok(slice[..self.size as usize].to_vec())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: every submission that used the buffer has been waited for.
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        if let Some(memory) = self.memory.take() {
            self.shared.free(memory);
        }
    }
}
