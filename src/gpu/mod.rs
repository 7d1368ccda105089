//! Everything that calls Vulkan (ash): the instance and device, buffers, compute pipelines and
//! command submission. Nothing outside this module touches `ash`.

mod buffer;
mod context;
mod instance;
mod pipeline;
mod pipeline_cache;

pub use buffer::Buffer;
pub use context::{list_devices, Context};
pub use instance::{preferred, DeviceInfo, Validation};
pub use pipeline::{BindGroup, BufferBinding, Pipeline};

use ash::vk;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no Vulkan loader found ({0}); install one with a driver, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe runs on the CPU)")]
    NoLoader(String),
    #[error("no Vulkan device found; install a driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe (CPU), or check VK_DRIVER_FILES / VK_ICD_FILENAMES")]
    NoDevice,
    #[error("BOUNCE_VALIDATION is set but the Khronos validation layer is not installed; install it with `apt-get install vulkan-validationlayers`")]
    NoValidationLayer,
    #[error("no device matches --device {0:?}; the devices are: {1}")]
    UnknownDevice(String, String),
    #[error("device {0} has no compute queue")]
    NoComputeQueue(String),
    #[error("{what}: {result}")]
    Vulkan { what: String, result: vk::Result },
    #[error("GPU memory: {0}")]
    Allocation(String),
    #[error("{what} needs {size} bytes in one storage binding, but {device} allows at most {limit} (maxStorageBufferRange)")]
    TooLarge {
        what: String,
        size: u64,
        limit: u64,
        device: String,
    },
    #[error("{0}")]
    Kernel(String),
    #[error("Vulkan validation reported a problem while {during}:\n{messages}")]
    Validation { during: String, messages: String },
}

impl GpuError {
    pub(crate) fn vk(what: &str, result: vk::Result) -> GpuError {
        GpuError::Vulkan {
            what: what.to_string(),
            result,
        }
    }
}
