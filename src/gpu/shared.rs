//! What every device object needs to free itself: the logical device, the allocator, the
//! pipeline cache and the memory account, shared by the context, its buffers and its
//! pipelines through an `Arc`, and destroyed when the last of them goes.

use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::instance::Instance;
use super::memory::MemoryAccount;
use super::pipeline_cache::PipelineCache;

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
