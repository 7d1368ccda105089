//! Compute pipelines built from the embedded kernels: a descriptor set layout per binding
//! group, from the bindings naga reflected (never a hand-kept table), the push-constant range from the
//! kernel's `var<immediate>` size. Also the descriptor sets that bind buffers to them.

use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::context::{memory_barrier, Context};
use super::shared::Shared;
use super::table::Table;
use super::GpuError;
use crate::kernels::BindingKind;
use crate::kernels::Kernel;

pub struct Pipeline {
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    /// One per descriptor set (binding group) the kernel declares, group 0 first.
    set_layouts: Vec<vk::DescriptorSetLayout>,
    pub kernel: &'static Kernel,
    shared: Arc<Shared>,
}

/// One descriptor set for a pipeline: every binding of one of its kernel's groups, filled.
pub struct BindGroup {
    pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
    /// The binding group (descriptor set index) it fills.
    group: u32,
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

/// A table (a texture of rows) bound to the kernel variable `name`.
#[derive(Clone, Copy)]
pub struct TableBinding<'a> {
    pub name: &'static str,
    pub table: &'a Table,
}

fn descriptor_type(kind: BindingKind) -> vk::DescriptorType {
    match kind {
        BindingKind::ReadOnlyStorage | BindingKind::Storage => vk::DescriptorType::STORAGE_BUFFER,
        BindingKind::Texture => vk::DescriptorType::STORAGE_IMAGE,
    }
}

impl Pipeline {
    pub fn new(context: &Context, kernel: &'static Kernel) -> Result<Pipeline, GpuError> {
        let shared = context.shared.clone();
        let device = &shared.device;
        // Groups are numbered from 0; a group without bindings gets an empty set layout.
        let group_count = kernel
            .bindings
            .iter()
            .map(|b| b.group + 1)
            .max()
            .unwrap_or(1);
        if group_count > context.info().max_bound_descriptor_sets {
            return Err(GpuError::Kernel(format!(
                "{}: {group_count} binding groups exceed the device's {}",
                kernel.name,
                context.info().max_bound_descriptor_sets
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
        let layout_bindings: Vec<Vec<_>> = (0..group_count)
            .map(|group| {
                kernel
                    .bindings
                    .iter()
                    .filter(|b| b.group == group)
                    .map(|b| {
                        vk::DescriptorSetLayoutBinding::default()
                            .binding(b.binding)
                            .descriptor_type(descriptor_type(b.kind))
                            .descriptor_count(1)
                            .stage_flags(vk::ShaderStageFlags::COMPUTE)
                    })
                    .collect()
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
            let mut set_layouts = Vec::with_capacity(layout_bindings.len());
            for bindings in &layout_bindings {
                match device.create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings),
                    None,
                ) {
                    Ok(l) => set_layouts.push(l),
                    Err(e) => {
                        for l in set_layouts {
                            device.destroy_descriptor_set_layout(l, None);
                        }
                        device.destroy_shader_module(module, None);
                        return Err(GpuError::vk(&what("creating a set layout"), e));
                    }
                }
            }
            let layout = match device.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&set_layouts)
                    .push_constant_ranges(ranges),
                None,
            ) {
                Ok(l) => l,
                Err(e) => {
                    for &l in &set_layouts {
                        device.destroy_descriptor_set_layout(l, None);
                    }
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
                    for &l in &set_layouts {
                        device.destroy_descriptor_set_layout(l, None);
                    }
                    return Err(GpuError::vk(&what("creating the pipeline"), e));
                }
            };
            shared.name_object(raw, &format!("{} pipeline", kernel.name));
            let pipeline = Pipeline {
                raw,
                layout,
                set_layouts,
                kernel,
                shared: shared.clone(),
            };
            context.check_validation(&what("creating the pipeline"))?;
            Ok(pipeline)
        }
    }

    /// A descriptor set binding every variable of a kernel that uses group 0 only to one of
    /// `bindings` (all must be given).
    pub fn bind(&self, bindings: &[BufferBinding]) -> Result<BindGroup, GpuError> {
        self.bind_group(0, bindings)
    }

    /// A descriptor set binding every kernel variable of `group` to one of `bindings` (all
    /// must be given; others are ignored).
    pub fn bind_group(
        &self,
        group: u32,
        bindings: &[BufferBinding],
    ) -> Result<BindGroup, GpuError> {
        self.bind_group_with_tables(group, bindings, &[])
    }

    /// [`Pipeline::bind_group`] for a group that also declares tables (textures of rows).
    pub fn bind_group_with_tables(
        &self,
        group: u32,
        bindings: &[BufferBinding],
        tables: &[TableBinding],
    ) -> Result<BindGroup, GpuError> {
        let device = &self.shared.device;
        let set_layout = *self.set_layouts.get(group as usize).ok_or_else(|| {
            GpuError::Kernel(format!(
                "{}: has no binding group {group}",
                self.kernel.name
            ))
        })?;
        let mut infos = Vec::with_capacity(self.kernel.bindings.len());
        let mut image_infos = Vec::new();
        let nothing_bound = |name: &str| {
            GpuError::Kernel(format!("{}: nothing bound to `{name}`", self.kernel.name))
        };
        for b in self.kernel.bindings.iter().filter(|b| b.group == group) {
            if b.kind == BindingKind::Texture {
                let given = tables
                    .iter()
                    .find(|g| g.name == b.name)
                    .ok_or_else(|| nothing_bound(b.name))?;
                image_infos.push((
                    b.binding,
                    [vk::DescriptorImageInfo::default()
                        .image_view(given.table.view)
                        .image_layout(vk::ImageLayout::GENERAL)],
                ));
                continue;
            }
            let given = bindings
                .iter()
                .find(|g| g.name == b.name)
                .ok_or_else(|| nothing_bound(b.name))?;
            infos.push((
                b.binding,
                [vk::DescriptorBufferInfo::default()
                    .buffer(given.buffer.raw)
                    .offset(given.offset)
                    .range(given.range)],
            ));
        }
        let sizes = [
            vk::DescriptorPoolSize::default()
                .ty(descriptor_type(BindingKind::Storage))
                .descriptor_count(infos.len().max(1) as u32),
            vk::DescriptorPoolSize::default()
                .ty(descriptor_type(BindingKind::Texture))
                .descriptor_count(image_infos.len().max(1) as u32),
        ];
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
            let layouts = [set_layout];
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
            let mut writes: Vec<_> = infos
                .iter()
                .map(|(binding, info)| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(*binding)
                        .descriptor_type(descriptor_type(BindingKind::Storage))
                        .buffer_info(info)
                })
                .collect();
            writes.extend(image_infos.iter().map(|(binding, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(*binding)
                    .descriptor_type(descriptor_type(BindingKind::Texture))
                    .image_info(info)
            }));
            device.update_descriptor_sets(&writes, &[]);
            Ok(BindGroup {
                pool,
                set,
                group,
                shared: self.shared.clone(),
            })
        }
    }

    /// Records a dispatch of `groups` workgroups with `immediates` as push constants,
    /// followed by a barrier that makes its writes visible to the next dispatch.
    ///
    /// # Safety
    /// `cb` must be recording on this pipeline's device, `sets` must hold one bind group of
    /// each of the kernel's groups, and their buffers must stay alive until the submission
    /// completes.
    pub unsafe fn record_dispatch(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        sets: &[&BindGroup],
        immediates: &[u8],
        groups: [u32; 3],
    ) {
        // SAFETY: guaranteed by the caller.
        unsafe {
            device.cmd_bind_pipeline(cb, vk::PipelineBindPoint::COMPUTE, self.raw);
            for set in sets {
                device.cmd_bind_descriptor_sets(
                    cb,
                    vk::PipelineBindPoint::COMPUTE,
                    self.layout,
                    set.group,
                    &[set.set],
                    &[],
                );
            }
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
        self.dispatch_batch(context, &[group], &[immediates], groups)
    }

    /// Submits one dispatch per entry of `immediates`, in order and each ordered after the
    /// previous by a barrier, in a single submission, with `sets` (one bind group of each of
    /// the kernel's groups) bound; waits and returns its wall time.
    pub fn dispatch_batch(
        &self,
        context: &Context,
        sets: &[&BindGroup],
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
        let mut bound: Vec<u32> = sets.iter().map(|s| s.group).collect();
        bound.sort_unstable();
        if bound != (0..self.set_layouts.len() as u32).collect::<Vec<_>>() {
            return Err(GpuError::Kernel(format!(
                "{}: dispatched with binding groups {bound:?}, but it has {}",
                self.kernel.name,
                self.set_layouts.len()
            )));
        }
        context.submit(&what, |device, cb| {
            for data in immediates {
                // SAFETY: `cb` is recording; `sets` cover every group and outlive the
                // waited-for submission.
                unsafe { self.record_dispatch(device, cb, sets, data, groups) }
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
            for &l in &self.set_layouts {
                device.destroy_descriptor_set_layout(l, None);
            }
        }
    }
}

impl Drop for BindGroup {
    fn drop(&mut self) {
        // SAFETY: no submission using the set is pending; destroying the pool frees the set.
        unsafe { self.shared.device.destroy_descriptor_pool(self.pool, None) };
    }
}
