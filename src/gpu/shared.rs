//! What every device object needs to free itself: the logical device, the allocator, the
//! pipeline cache and the memory account, shared by the context, its buffers and its
//! pipelines through an `Arc`, and destroyed when the last of them goes.

use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

use super::instance::Instance;
use super::memory::MemoryAccount;
use super::pipeline_cache::PipelineCache;
use super::GpuError;

/// Memory bound to a buffer or image: the allocation, and the bytes counted against the
/// device's budget for it (device-local memory only).
pub(crate) struct DeviceMemory {
    pub allocation: Allocation,
    pub reserved: u64,
}

/// What buffers and pipelines need to free themselves: shared, destroyed last.
pub(crate) struct Shared {
    pub device: ash::Device,
    pub allocator: Mutex<Option<Allocator>>,
    pub debug_utils: Option<ash::ext::debug_utils::Device>,
    /// Taken (saved and destroyed) on drop.
    pub pipeline_cache: Mutex<Option<PipelineCache>>,
    pub instance: Instance,
    /// What the buffers hold, against the device's budget.
    pub memory: MemoryAccount,
    /// Set once a submission reported VK_ERROR_DEVICE_LOST: a lost device stays lost, so
    /// every later submission fails at once with the same error.
    pub lost: AtomicBool,
}

impl Shared {
    /// Gives a Vulkan object a debug name (shown by validation messages and capture tools).
    pub fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        if let (Some(debug_utils), Ok(name)) = (&self.debug_utils, std::ffi::CString::new(name)) {
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(handle)
                .object_name(&name);
            // SAFETY: the handle belongs to this device; naming is purely informational.
            let _ = unsafe { debug_utils.set_debug_utils_object_name(&info) };
        }
    }

    /// Memory for the object `name` with `requirements` at `location`, checked against the
    /// budget first. `linear`: for a buffer or a linear image (gpu-allocator keeps them apart
    /// from optimally tiled images).
    fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> Result<DeviceMemory, GpuError> {
        // The budget is the device-local heap's; staging and readback buffers live in host
        // memory on a discrete GPU and are freed as soon as their copy is done.
        let reserved = if location == MemoryLocation::GpuOnly {
            requirements.size
        } else {
            0
        };
        self.memory.reserve(name, reserved)?;
        let mut guard = self.allocator.lock().ok();
        let allocation = match guard.as_mut().and_then(|g| g.as_mut()) {
            Some(allocator) => allocator.allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            }),
            None => Err(gpu_allocator::AllocationError::Internal(
                "allocator unavailable".into(),
            )),
        };
        drop(guard);
        allocation
            .map(|allocation| DeviceMemory {
                allocation,
                reserved,
            })
            .map_err(|e| {
                self.memory.release(reserved);
                match e {
                    // The driver refused what the budget allowed (other processes use the
                    // device too): the same error, with the same sizes.
                    gpu_allocator::AllocationError::OutOfMemory => {
                        self.memory
                            .out_of_memory(name, requirements.size, self.memory.in_use())
                    }
                    e => GpuError::Allocation(format!("{name} ({} bytes): {e}", requirements.size)),
                }
            })
    }

    /// Memory from `allocate`, bound to its object by `bind` (`vkBindBufferMemory` or
    /// `vkBindImageMemory`). When binding fails the memory is freed again; on any error the
    /// caller still holds its unbound object and destroys it.
    pub fn allocate_bound(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        bind: impl FnOnce(&Allocation) -> Result<(), vk::Result>,
    ) -> Result<DeviceMemory, GpuError> {
        let memory = self.allocate(name, requirements, location, linear)?;
        if let Err(e) = bind(&memory.allocation) {
            self.free(memory);
            return Err(GpuError::vk(&format!("binding memory of {name}"), e));
        }
        Ok(memory)
    }

    /// Returns memory from `allocate_bound` (its object destroyed).
    pub fn free(&self, memory: DeviceMemory) {
        if let Ok(mut allocator) = self.allocator.lock() {
            if let Some(allocator) = allocator.as_mut() {
                let _ = allocator.free(memory.allocation);
            }
        }
        self.memory.release(memory.reserved);
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // Every buffer and pipeline holds an Arc<Shared>, so none is left.
        if let Ok(mut allocator) = self.allocator.lock() {
            allocator.take();
        }
        if let Some(cache) = self.pipeline_cache.get_mut().ok().and_then(Option::take) {
            cache.close(&self.device);
        }
        // SAFETY: all child objects are gone (see above) and the device is idle.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
        }
    }
}
