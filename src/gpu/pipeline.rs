//! Compute pipelines built from the embedded kernels: the descriptor set layout comes from the
//! bindings naga reflected (never a hand-kept table), the push-constant range from the
//! kernel's `var<immediate>` size. Also the descriptor sets that bind buffers to them.

use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::context::{memory_barrier, Context};
use super::shared::Shared;
use super::GpuError;
use crate::kernels::Kernel;

pub struct Pipeline {
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    set_layout: vk::DescriptorSetLayout,
    pub kernel: &'static Kernel,
    shared: Arc<Shared>,
}

/// One descriptor set for a pipeline, with every binding of its kernel filled.
pub struct BindGroup {
    pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
    shared: Arc<Shared>,
}

/// A buffer bound to the kernel variable `name`, from `offset` for `range` bytes.
#[derive(Clone, Copy)]
pub struct BufferBinding<'a> {
    pub name: &'static str,
    pub buffer: &'a Buffer,
    pub offset: u64,
    pub range: u64,
}

impl<'a> BufferBinding<'a> {
    /// The whole buffer.
    pub fn whole(name: &'static str, buffer: &'a Buffer) -> Self {
        BufferBinding {
            name,
            buffer,
            offset: 0,
            range: buffer.size,
        }
    }
}

impl Pipeline {
    pub fn new(context: &Context, kernel: &'static Kernel) -> Result<Pipeline, GpuError> {
        let shared = context.shared.clone();
        let device = &shared.device;
        if let Some(b) = kernel.bindings.iter().find(|b| b.group != 0) {
            return Err(GpuError::Kernel(format!(
                "{}: `{}` is in group {}; kernels use group 0 only",
                kernel.name, b.name, b.group
            )));
        }
        if kernel.immediate_size > context.info().max_push_constants_size {
            return Err(GpuError::Kernel(format!(
                "{}: {} bytes of immediates exceed the device's {}",
                kernel.name,
                kernel.immediate_size,
                context.info().max_push_constants_size
            )));
        }
        let words = ash::util::read_spv(&mut std::io::Cursor::new(kernel.spirv))
            .map_err(|e| GpuError::Kernel(format!("{}: bad SPIR-V: {e}", kernel.name)))?;
        let layout_bindings: Vec<_> = kernel
            .bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(kernel.immediate_size)];
        let ranges: &[vk::PushConstantRange] = if kernel.immediate_size > 0 {
            &ranges
        } else {
            &[]
        };
        let what = |step: &str| format!("{} kernel: {step}", kernel.name);
        // SAFETY: create infos point at locals that outlive each call; on error every object
        // created so far is destroyed before returning.
        unsafe {
            let module = device
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
                .map_err(|e| GpuError::vk(&what("creating the shader module"), e))?;
            let set_layout = match device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            ) {
                Ok(l) => l,
                Err(e) => {
                    device.destroy_shader_module(module, None);
                    return Err(GpuError::vk(&what("creating the set layout"), e));
                }
            };
            let set_layouts = [set_layout];
            let layout = match device.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&set_layouts)
                    .push_constant_ranges(ranges),
                None,
            ) {
                Ok(l) => l,
                Err(e) => {
                    device.destroy_descriptor_set_layout(set_layout, None);
                    device.destroy_shader_module(module, None);
                    return Err(GpuError::vk(&what("creating the pipeline layout"), e));
                }
            };
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            let info = [vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(layout)];
            // The process's pipeline cache; held for the call, since a cache may not be used
            // from two threads at once.
            let cache = shared.pipeline_cache.lock().ok();
            let raw_cache = cache
                .as_ref()
                .and_then(|c| c.as_ref().map(|c| c.raw))
                .unwrap_or(vk::PipelineCache::null());
            let result = device.create_compute_pipelines(raw_cache, &info, None);
            drop(cache);
            device.destroy_shader_module(module, None);
            let raw = match result {
                Ok(p) => p[0],
                Err((_, e)) => {
                    device.destroy_pipeline_layout(layout, None);
                    device.destroy_descriptor_set_layout(set_layout, None);
                    return Err(GpuError::vk(&what("creating the pipeline"), e));
                }
            };
            shared.name_object(raw, &format!("{} pipeline", kernel.name));
            let pipeline = Pipeline {
                raw,
                layout,
                set_layout,
                kernel,
                shared: shared.clone(),
            };
            context.check_validation(&what("creating the pipeline"))?;
            Ok(pipeline)
        }
    }

    /// A descriptor set binding every kernel variable to one of `bindings` (all must be given).
    pub fn bind(&self, bindings: &[BufferBinding]) -> Result<BindGroup, GpuError> {
        let device = &self.shared.device;
        let mut infos = Vec::with_capacity(self.kernel.bindings.len());
        for b in self.kernel.bindings {
            let given = bindings.iter().find(|g| g.name == b.name).ok_or_else(|| {
                GpuError::Kernel(format!(
                    "{}: nothing bound to `{}`",
                    self.kernel.name, b.name
                ))
            })?;
            infos.push((
                b.binding,
                [vk::DescriptorBufferInfo::default()
                    .buffer(given.buffer.raw)
                    .offset(given.offset)
                    .range(given.range)],
            ));
        }
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(infos.len().max(1) as u32)];
        // SAFETY: valid device and create infos; the pool is destroyed with the BindGroup.
        unsafe {
            let pool = device
                .create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default()
                        .max_sets(1)
                        .pool_sizes(&sizes),
                    None,
                )
                .map_err(|e| GpuError::vk("creating a descriptor pool", e))?;
            let layouts = [self.set_layout];
            let set = match device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            ) {
                Ok(s) => s[0],
                Err(e) => {
                    device.destroy_descriptor_pool(pool, None);
                    return Err(GpuError::vk("allocating a descriptor set", e));
                }
            };
            let writes: Vec<_> = infos
                .iter()
                .map(|(binding, info)| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(*binding)
                        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                        .buffer_info(info)
                })
                .collect();
            device.update_descriptor_sets(&writes, &[]);
            Ok(BindGroup {
                pool,
                set,
                shared: self.shared.clone(),
            })
        }
    }

    /// Records a dispatch of `groups` workgroups with `immediates` as push constants,
    /// followed by a barrier that makes its writes visible to the next dispatch.
    ///
    /// # Safety
    /// `cb` must be recording on this pipeline's device, and the bind group's buffers must
    /// stay alive until the submission completes.
    pub unsafe fn record_dispatch(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        group: &BindGroup,
        immediates: &[u8],
        groups: [u32; 3],
    ) {
        // SAFETY: guaranteed by the caller.
        unsafe {
            device.cmd_bind_pipeline(cb, vk::PipelineBindPoint::COMPUTE, self.raw);
            device.cmd_bind_descriptor_sets(
                cb,
                vk::PipelineBindPoint::COMPUTE,
                self.layout,
                0,
                &[group.set],
                &[],
            );
            if !immediates.is_empty() {
                device.cmd_push_constants(
                    cb,
                    self.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    immediates,
                );
            }
            device.cmd_dispatch(cb, groups[0], groups[1], groups[2]);
            memory_barrier(
                device,
                cb,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                ),
            );
        }
    }

    /// Submits one dispatch and waits for it; returns its wall time.
    pub fn dispatch(
        &self,
        context: &Context,
        group: &BindGroup,
        immediates: &[u8],
        groups: [u32; 3],
    ) -> Result<std::time::Duration, GpuError> {
        self.dispatch_batch(context, group, &[immediates], groups)
    }

    /// Submits one dispatch per entry of `immediates`, in order and each ordered after the
    /// previous by a barrier, in a single submission; waits and returns its wall time.
    pub fn dispatch_batch(
        &self,
        context: &Context,
        group: &BindGroup,
        immediates: &[&[u8]],
        groups: [u32; 3],
    ) -> Result<std::time::Duration, GpuError> {
        let limits = context.info().max_workgroup_count;
        if groups.iter().zip(limits).any(|(g, l)| *g > l) {
            return Err(GpuError::Kernel(format!(
                "{}: dispatch of {groups:?} workgroups exceeds the device limit {limits:?}",
                self.kernel.name
            )));
        }
        // A specialised kernel's name lists its features ("trace-no-textures-…"): messages
        // name its family.
        let family = self
            .kernel
            .name
            .split('-')
            .next()
            .unwrap_or(self.kernel.name);
        let what = format!("running the {family} kernel");
        #[cfg(feature = "fault-injection")]
        if family == "trace" && super::fault::lose_device_now() {
            return Err(context.mark_lost(&what));
        }
        context.submit(&what, |device, cb| {
            for data in immediates {
                // SAFETY: `cb` is recording; `group` outlives the waited-for submission.
                unsafe { self.record_dispatch(device, cb, group, data, groups) }
            }
        })
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: no submission using the pipeline is pending (all are waited for).
        unsafe {
            let device = &self.shared.device;
            device.destroy_pipeline(self.raw, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl Drop for BindGroup {
    fn drop(&mut self) {
        // SAFETY: no submission using the set is pending; destroying the pool frees the set.
        unsafe { self.shared.device.destroy_descriptor_pool(self.pool, None) };
    }
}
