//! A buffer with its memory: `{raw, allocation, size, name}`, freed on drop.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::shared::Shared;
use super::GpuError;

pub struct Buffer {
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    /// Bytes counted against the device's memory budget (the memory requirement of a
    /// device-local buffer, 0 for staging).
    reserved: u64,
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
        // The budget is the device-local heap's; staging and readback buffers live in host
        // memory on a discrete GPU and are freed as soon as their copy is done.
        let reserved = if location == MemoryLocation::GpuOnly {
            requirements.size
        } else {
            0
        };
        if let Err(e) = shared.memory.reserve(name, reserved) {
            // SAFETY: the buffer has no memory bound and is not in use.
            unsafe { device.destroy_buffer(raw, None) };
            return Err(e);
        }
        let allocation = shared
            .allocator
            .lock()
            .ok()
            .and_then(|mut a| {
                a.as_mut().map(|a| {
                    a.allocate(&AllocationCreateDesc {
                        name,
                        requirements,
                        location,
                        linear: true,
                        allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                    })
                })
            })
            .unwrap_or_else(|| {
                Err(gpu_allocator::AllocationError::Internal(
                    "allocator unavailable".into(),
                ))
            });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: the buffer has no memory bound and is not in use.
                unsafe { device.destroy_buffer(raw, None) };
                shared.memory.release(reserved);
                return Err(match e {
                    // The driver refused what the budget allowed (other processes use the
                    // device too): the same error, with the same sizes.
                    gpu_allocator::AllocationError::OutOfMemory => out_of_memory(requirements.size),
                    e => GpuError::Allocation(format!("{name} ({size} bytes): {e}")),
                });
            }
        };
        // SAFETY: the allocation satisfies the buffer's requirements and outlives it.
        if let Err(e) =
            unsafe { device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }
        {
            // SAFETY: as above, nothing uses the buffer yet.
            unsafe { device.destroy_buffer(raw, None) };
            if let Ok(mut a) = shared.allocator.lock() {
                if let Some(a) = a.as_mut() {
                    let _ = a.free(allocation);
                }
            }
            shared.memory.release(reserved);
            return Err(GpuError::vk(&format!("binding memory of {name}"), e));
        }
        shared.name_object(raw, name);
        Ok(Buffer {
            raw,
            allocation: Some(allocation),
            reserved,
            size,
            name: name.to_string(),
            shared: shared.clone(),
        })
    }

    /// Copies `bytes` into a host-visible buffer.
    pub(crate) fn write(&mut self, bytes: &[u8]) -> Result<(), GpuError> {
        let slice = self
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| GpuError::Allocation(format!("{} is not host visible", self.name)))?;
        let dst = slice
            .get_mut(..bytes.len())
            .ok_or_else(|| GpuError::Allocation(format!("{} is too small", self.name)))?;
        dst.copy_from_slice(bytes);
        Ok(())
    }

    /// Copies a host-visible buffer's contents out.
    pub(crate) fn read(&self) -> Result<Vec<u8>, GpuError> {
        let slice = self
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| GpuError::Allocation(format!("{} is not host visible", self.name)))?;
        Ok(slice[..self.size as usize].to_vec())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: every submission that used the buffer has been waited for.
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        if let (Some(allocation), Ok(mut allocator)) =
            (self.allocation.take(), self.shared.allocator.lock())
        {
            if let Some(allocator) = allocator.as_mut() {
                let _ = allocator.free(allocation);
            }
        }
        self.shared.memory.release(self.reserved);
    }
}
