//! Everything that calls Vulkan (ash): the instance and device, buffers, table textures, compute pipelines and
//! command submission. Nothing outside this module touches `ash`.

mod buffer;
mod context;
#[cfg(feature = "fault-injection")]
mod fault;
mod instance;
mod memory;
mod pipeline;
mod pipeline_cache;
mod shared;
mod table;

pub use buffer::Buffer;
pub use context::{list_devices, Context};
pub use instance::{preferred, DeviceInfo, Validation};
pub use memory::MEMORY_LIMIT_VAR;
pub use pipeline::{BindGroup, BufferBinding, Pipeline, TableBinding};
pub use table::{max_table_rows, Table, TABLE_LAYER_ROWS, TABLE_ROW_WIDTH};

use ash::vk;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no Vulkan loader found ({0}); install one with a driver, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` (lavapipe runs on the CPU)")]
    NoLoader(String),
    #[error("no Vulkan device found; install a driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe (CPU), or check VK_DRIVER_FILES / VK_ICD_FILENAMES")]
    NoDevice,
    #[error("BOUNCE_VALIDATION is set but the Khronos validation layer is not installed; install it with `apt-get install vulkan-validationlayers`")]
    NoValidationLayer,
    #[error("no device matches {0:?}; the devices are: {1}")]
    UnknownDevice(String, String),
    #[error("device {0} has no compute queue")]
    NoComputeQueue(String),
    #[error("{what}: {result}")]
    Vulkan { what: String, result: vk::Result },
    /// The device stopped working (a driver reset, or the OS watchdog ending a submission
    /// that ran too long); nothing on it can be used any more.
    #[error("the device was lost while {what} (VK_ERROR_DEVICE_LOST)")]
    DeviceLost { what: String },
    #[error("{}", memory::out_of_memory_message(what, *.size, *.in_use, *.available, device, limit_source))]
    OutOfMemory {
        what: String,
        size: u64,
        /// What the device's other buffers already hold.
        in_use: u64,
        available: u64,
        device: String,
        /// Where the figure comes from: the driver's budget, the heap, or the user's cap.
        limit_source: String,
    },
    #[error("GPU memory: {0}")]
    Allocation(String),
    #[error("{what} needs {size} bytes in one storage binding, but {device} allows at most {limit} (maxStorageBufferRange)")]
    TooLarge {
        what: String,
        size: u64,
        limit: u64,
        device: String,
    },
    #[error("{what} needs {rows} rows of 16 bytes in one texture, but {device} allows at most {limit} (its image arrays' layers and size)")]
    TableTooLarge {
        what: String,
        rows: u64,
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
        match result {
            vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost {
                what: what.to_string(),
            },
            _ => GpuError::Vulkan {
                what: what.to_string(),
                result,
            },
        }
    }
}
