//! The logical device: one compute queue, the memory allocator, a command buffer for
//! one-shot submissions, and the upload / download paths through staging buffers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::instance::{choose, DeviceInfo, Instance, Validation};
use super::memory::MemoryAccount;
use super::pipeline_cache::PipelineCache;
use super::shared::Shared;
use super::table::Table;
use super::GpuError;

/// A Vulkan device ready for compute work.
pub struct Context {
    pub(crate) shared: Arc<Shared>,
    info: DeviceInfo,
    /// Whether the device runs long loops to their end (measured once, by the caller's probe).
    long_loops: std::sync::OnceLock<bool>,
    queue: vk::Queue,
    command_pool: vk::CommandPool,
    command_buffer: vk::CommandBuffer,
    fence: vk::Fence,
}

/// Lists the devices Vulkan reports.
pub fn list_devices() -> Result<Vec<DeviceInfo>, GpuError> {
    let instance = Instance::new(Validation::from_env())?;
    Ok(instance.devices()?.into_iter().map(|(_, d)| d).collect())
}

impl Context {
    /// Opens the device picked by `selector` (see `instance::choose`), with validation as
    /// `BOUNCE_VALIDATION` asks.
    pub fn new(selector: Option<&str>) -> Result<Context, GpuError> {
        Context::with_validation(selector, Validation::from_env())
    }

    /// As [`Context::new`], with validation set explicitly (tests always validate).
    pub fn with_validation(
        selector: Option<&str>,
        validation: Validation,
    ) -> Result<Context, GpuError> {
        let instance = Instance::new(validation)?;
        let devices = instance.devices()?;
        let (physical, info) = choose(&devices, selector)?.clone();
        let memory = MemoryAccount::new(info.memory.clone().capped_by_env()?, &info.name);
        // SAFETY: plain query on a valid physical device.
        let families = unsafe {
            instance
                .raw
                .get_physical_device_queue_family_properties(physical)
        };
        let family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .ok_or_else(|| GpuError::NoComputeQueue(info.name.clone()))?
            as u32;
        let priorities = [1.0];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_info);
        // SAFETY: the create info points at locals that outlive the call.
        let device = unsafe { instance.raw.create_device(physical, &device_info, None) }
            .map_err(|e| GpuError::vk("creating the logical device", e))?;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: nothing was created on the device yet.
                unsafe { device.destroy_device(None) };
                return Err(GpuError::Allocation(format!("creating the allocator: {e}")));
            }
        };
        let debug_utils = instance
            .debug_utils
            .as_ref()
            .map(|_| ash::ext::debug_utils::Device::new(&instance.raw, &device));
        let pipeline_cache = PipelineCache::open(&device, &info);
        let shared = Arc::new(Shared {
            device,
            allocator: Mutex::new(Some(allocator)),
            debug_utils,
            pipeline_cache: Mutex::new(Some(pipeline_cache)),
            instance,
            memory,
            lost: AtomicBool::new(false),
        });
        let device = &shared.device;
        // SAFETY: valid device and family index.
        let queue = unsafe { device.get_device_queue(family, 0) };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid device; objects are destroyed in Drop.
        let (command_pool, command_buffer, fence) = unsafe {
            let pool = device
                .create_command_pool(&pool_info, None)
                .map_err(|e| GpuError::vk("creating a command pool", e))?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            let buffers = device
                .allocate_command_buffers(&alloc)
                .map_err(|e| GpuError::vk("allocating a command buffer", e))?;
            let fence = device
                .create_fence(&vk::FenceCreateInfo::default(), None)
                .map_err(|e| GpuError::vk("creating a fence", e))?;
            (pool, buffers[0], fence)
        };
        shared.name_object(queue, "bounce compute queue");
        shared.name_object(command_buffer, "bounce one-shot commands");
        let context = Context {
            shared,
            info,
            long_loops: std::sync::OnceLock::new(),
            queue,
            command_pool,
            command_buffer,
            fence,
        };
        context.check_validation("opening the device")?;
        Ok(context)
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.info
    }

    /// Whether the device runs long loops to their end: `probe`'s answer, asked once per
    /// context (it needs a kernel, which this module does not own).
    pub fn runs_long_loops<E>(&self, probe: impl FnOnce() -> Result<bool, E>) -> Result<bool, E> {
        if let Some(known) = self.long_loops.get() {
            return Ok(*known);
        }
        let answer = probe()?;
        Ok(*self.long_loops.get_or_init(|| answer))
    }

    pub fn device(&self) -> &ash::Device {
        &self.shared.device
    }

    pub fn check_validation(&self, during: &str) -> Result<(), GpuError> {
        self.shared.instance.check_validation(during)
    }

    /// Refuses, with the sizes, a render whose buffers would need more than the device's
    /// memory budget, before any of them is allocated.
    pub fn check_memory(&self, what: &str, size: u64) -> Result<(), GpuError> {
        self.shared.memory.fits(what, size)
    }

    /// Marks the device lost, as a failed submission would (see `gpu::fault`).
    #[cfg(feature = "fault-injection")]
    pub(crate) fn mark_lost(&self, what: &str) -> GpuError {
        self.note_loss(GpuError::DeviceLost {
            what: what.to_string(),
        })
    }

    /// Marks the device lost (see `Shared::lost`) when `error` says it is.
    fn note_loss(&self, error: GpuError) -> GpuError {
        if matches!(error, GpuError::DeviceLost { .. }) {
            self.shared.lost.store(true, Ordering::SeqCst);
        }
        error
    }

    /// Records commands with `record`, submits them and waits; returns the wall time from
    /// submission to completion.
    pub fn submit<F: FnOnce(&ash::Device, vk::CommandBuffer)>(
        &self,
        what: &str,
        record: F,
    ) -> Result<Duration, GpuError> {
        if self.shared.lost.load(Ordering::SeqCst) {
            return Err(GpuError::DeviceLost {
                what: what.to_string(),
            });
        }
        let result = self.submit_and_wait(what, record);
        result.map_err(|e| self.note_loss(e))
    }

    fn submit_and_wait<F: FnOnce(&ash::Device, vk::CommandBuffer)>(
        &self,
        what: &str,
        record: F,
    ) -> Result<Duration, GpuError> {
        let device = &self.shared.device;
        let cb = self.command_buffer;
        // SAFETY: the command buffer is idle (every submission is waited for) and only used here.
        unsafe {
            device
                .reset_command_buffer(cb, vk::CommandBufferResetFlags::empty())
                .map_err(|e| GpuError::vk(what, e))?;
            let begin = vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            device
                .begin_command_buffer(cb, &begin)
                .map_err(|e| GpuError::vk(what, e))?;
            record(device, cb);
            device
                .end_command_buffer(cb)
                .map_err(|e| GpuError::vk(what, e))?;
            let cbs = [cb];
            let submit = [vk::SubmitInfo::default().command_buffers(&cbs)];
            let start = Instant::now();
            device
                .queue_submit(self.queue, &submit, self.fence)
                .map_err(|e| GpuError::vk(what, e))?;
            device
                .wait_for_fences(&[self.fence], true, u64::MAX)
                .map_err(|e| GpuError::vk(what, e))?;
            let elapsed = start.elapsed();
            device
                .reset_fences(&[self.fence])
                .map_err(|e| GpuError::vk(what, e))?;
            self.check_validation(what)?;
            Ok(elapsed)
        }
    }

    /// Fails early, with the sizes, when a buffer would not fit one storage binding.
    pub fn check_binding_size(&self, name: &str, size: u64) -> Result<(), GpuError> {
        if size > self.info.max_storage_buffer_range {
            return Err(GpuError::TooLarge {
                what: name.to_string(),
                size,
                limit: self.info.max_storage_buffer_range,
                device: self.info.name.clone(),
            });
        }
        Ok(())
    }

    /// A device-local storage buffer holding `bytes` (copied through a staging buffer).
    pub fn upload(&self, name: &str, bytes: &[u8]) -> Result<Buffer, GpuError> {
        // Vulkan forbids empty buffers; keep a minimum so an empty array still binds.
        let size = (bytes.len() as u64).max(16);
        self.check_binding_size(name, size)?;
        let buffer = Buffer::new(
            &self.shared,
            name,
            size,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST
                | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        if bytes.is_empty() {
            return Ok(buffer);
        }
        let staging = self.staging(name, bytes, bytes.len() as u64)?;
        self.submit(&format!("uploading {name}"), |device, cb| {
            let region = [vk::BufferCopy::default().size(bytes.len() as u64)];
            // SAFETY: both buffers are alive until the submission completes (it is waited for).
            unsafe {
                device.cmd_copy_buffer(cb, staging.raw, buffer.raw, &region);
                transfer_to_compute_barrier(device, cb);
            }
        })?;
        Ok(buffer)
    }

    /// A table holding `rows` (16 bytes each; a partial last row is padded with zeros),
    /// copied through a staging buffer.
    pub fn upload_table(&self, name: &str, rows: &[u8]) -> Result<Table, GpuError> {
        self.upload_table_parts(name, &[rows])
    }

    /// [`Context::upload_table`] of the rows `parts` make one after the other, without
    /// concatenating them on the host first.
    pub fn upload_table_parts(&self, name: &str, parts: &[&[u8]]) -> Result<Table, GpuError> {
        let bytes: usize = parts.iter().map(|p| p.len()).sum();
        let count = bytes.div_ceil(16) as u64;
        Table::check_rows(name, count, &self.info)?;
        let table = Table::new(&self.shared, name, count)?;
        // The image has at least one texel; zeros stand in for an empty table.
        let staging = self.staging_parts(name, parts, count.max(1) * 16)?;
        self.submit(&format!("uploading {name}"), |device, cb| {
            // SAFETY: the staging buffer is alive until the submission completes.
            unsafe { table.record_upload(device, cb, &staging) }
        })?;
        Ok(table)
    }

    /// A host-visible buffer of `size` bytes holding `bytes` and zeros after them, the
    /// source of an upload of `name`.
    fn staging(&self, name: &str, bytes: &[u8], size: u64) -> Result<Buffer, GpuError> {
        self.staging_parts(name, &[bytes], size)
    }

    /// [`Context::staging`] holding `parts` one after the other.
    fn staging_parts(&self, name: &str, parts: &[&[u8]], size: u64) -> Result<Buffer, GpuError> {
        let mut staging = Buffer::new(
            &self.shared,
            &format!("{name} (staging)"),
            size,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.write_parts(parts)?;
        Ok(staging)
    }

    /// A zero-filled device-local storage buffer of `size` bytes.
    pub fn zeroed(&self, name: &str, size: u64) -> Result<Buffer, GpuError> {
        let size = size.max(16).next_multiple_of(4);
        let buffer = Buffer::new(
            &self.shared,
            name,
            size,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST
                | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        self.submit(&format!("clearing {name}"), |device, cb| {
            // SAFETY: the buffer is alive until the submission completes.
            unsafe {
                device.cmd_fill_buffer(cb, buffer.raw, 0, vk::WHOLE_SIZE, 0);
                transfer_to_compute_barrier(device, cb);
            }
        })?;
        Ok(buffer)
    }

    /// Copies `src` into `dst` on the device (the smaller size), ordered after earlier work.
    pub fn copy(&self, src: &Buffer, dst: &Buffer) -> Result<(), GpuError> {
        let size = src.size.min(dst.size);
        let what = format!("copying {} to {}", src.name, dst.name);
        self.submit(&what, |device, cb| {
            let region = [vk::BufferCopy::default().size(size)];
            // SAFETY: both buffers are alive until the submission completes.
            unsafe {
                memory_barrier(
                    device,
                    cb,
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                    ),
                    (
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_WRITE,
                    ),
                );
                device.cmd_copy_buffer(cb, src.raw, dst.raw, &region);
                transfer_to_compute_barrier(device, cb);
            }
        })?;
        Ok(())
    }

    /// Copies a device buffer back to the host.
    pub fn download(&self, buffer: &Buffer) -> Result<Vec<u8>, GpuError> {
        let staging = Buffer::new(
            &self.shared,
            &format!("{} (readback)", buffer.name),
            buffer.size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        self.submit(&format!("reading back {}", buffer.name), |device, cb| {
            let region = [vk::BufferCopy::default().size(buffer.size)];
            // SAFETY: both buffers are alive until the submission completes.
            unsafe {
                memory_barrier(
                    device,
                    cb,
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_WRITE,
                    ),
                    (
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_READ,
                    ),
                );
                device.cmd_copy_buffer(cb, buffer.raw, staging.raw, &region);
                memory_barrier(
                    device,
                    cb,
                    (
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_WRITE,
                    ),
                    (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
                );
            }
        })?;
        staging.read()
    }
}

/// Records a global memory barrier: work in `src` stages with `src_access` happens before,
/// and is visible to, work in `dst` stages with `dst_access`.
///
/// # Safety
/// `cb` must be a command buffer of `device` in the recording state.
pub(crate) unsafe fn memory_barrier(
    device: &ash::Device,
    cb: vk::CommandBuffer,
    (src, src_access): (vk::PipelineStageFlags, vk::AccessFlags),
    (dst, dst_access): (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let barrier = [vk::MemoryBarrier::default()
        .src_access_mask(src_access)
        .dst_access_mask(dst_access)];
    // SAFETY: guaranteed by the caller.
    unsafe {
        device.cmd_pipeline_barrier(
            cb,
            src,
            dst,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        );
    }
}

/// Makes transfer writes visible to compute shaders that follow.
///
/// # Safety
/// `cb` must be a command buffer of `device` in the recording state.
unsafe fn transfer_to_compute_barrier(device: &ash::Device, cb: vk::CommandBuffer) {
    // SAFETY: guaranteed by the caller.
    unsafe {
        memory_barrier(
            device,
            cb,
            (
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
            ),
            (
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        )
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        let device = &self.shared.device;
        // SAFETY: waited idle first; these objects were created by this context.
        unsafe {
            let _ = device.device_wait_idle();
            device.destroy_fence(self.fence, None);
            device.destroy_command_pool(self.command_pool, None);
        }
    }
}
