//! Measures the driver's ray-query traversal (VK_KHR_ray_query over acceleration structures
//! the driver builds) against bounce's own BVH kernel on the same rays, on the same device.
//!
//!     cargo run --release --example ray_query_probe -- [SCENE.gltf] [RAYS]
//!
//! Both kernels trace every ray twice, closest hit and any hit, as `bvh_query` does, and write
//! the same hit records; the probe reports rays/s for each and how often their closest hits
//! name different triangles. The rays start on random points of random triangles and leave
//! in cosine-distributed directions: the shape of a path tracer's bounce rays.

use std::ffi::CStr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use bounce::gpu::{BufferBinding, Context, Pipeline};
use bounce::gpu_types::{QueryHit, QueryParams, QueryRay};
use bounce::kernels;
use bounce::render::PreparedScene;

/// The probe's kernel; the ray and hit structs come from `QUERY_IO`, which `bvh_query` shares.
const RAY_QUERY_KERNEL: &str = r#"

@group(0) @binding(0) var scene_tlas: acceleration_structure;
@group(0) @binding(1) var<storage, read> query_rays: array<QueryRay>;
@group(0) @binding(2) var<storage, read_write> query_hits: array<QueryHit>;
var<immediate> query: QueryParams;

const RAY_FLAG_OPAQUE: u32 = 1u;
const RAY_FLAG_TERMINATE_ON_FIRST_HIT: u32 = 4u;
const MISS: u32 = 0xffffffffu;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= query.count {
        return;
    }
    let q = query_rays[id.x];
    var closest: ray_query;
    rayQueryInitialize(&closest, scene_tlas, RayDesc(RAY_FLAG_OPAQUE, 0xffu, 0.0, q.origin.w, q.origin.xyz, q.dir.xyz));
    rayQueryProceed(&closest);
    let c = rayQueryGetCommittedIntersection(&closest);
    var hit = QueryHit(q.origin.w, 0.0, 0.0, MISS, 0u, MISS);
    if c.kind != RAY_QUERY_INTERSECTION_NONE {
        hit = QueryHit(c.t, c.barycentrics.x, c.barycentrics.y, c.primitive_index, 0u, MISS);
    }
    var any: ray_query;
    rayQueryInitialize(&any, scene_tlas, RayDesc(RAY_FLAG_OPAQUE | RAY_FLAG_TERMINATE_ON_FIRST_HIT, 0xffu, 0.0, q.origin.w, q.origin.xyz, q.dir.xyz));
    rayQueryProceed(&any);
    hit.any = u32(rayQueryGetCommittedIntersection(&any).kind != RAY_QUERY_INTERSECTION_NONE);
    query_hits[id.x] = hit;
}
"#;

const QUERY_IO: &str = include_str!("../shaders/lib/query_io.wgsl");

fn ray_query_spirv() -> Result<Vec<u32>> {
    let source = format!("enable wgpu_ray_query;\n{QUERY_IO}{RAY_QUERY_KERNEL}");
    let module = naga::front::wgsl::parse_str(&source)
        .map_err(|e| anyhow!("{}", e.emit_to_string(&source)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::IMMEDIATES | naga::valid::Capabilities::RAY_QUERY,
    )
    .validate(&module)
    .map_err(|e| anyhow!("{}", e.emit_to_string(&source)))?;
    let options = naga::back::spv::Options {
        lang_version: (1, 4),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: naga::ShaderStage::Compute,
        entry_point: "main".into(),
    };
    Ok(naga::back::spv::write_vec(
        &module,
        &info,
        &options,
        Some(&pipeline),
    )?)
}

/// A small xorshift generator: the probe's rays need no quality beyond "spread out".
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn bounce_rays(verts: &[bounce::gpu_types::TriangleVerts], count: usize) -> Vec<QueryRay> {
    use glam::Vec3;
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let v3 = |p: [f32; 4]| Vec3::new(p[0], p[1], p[2]);
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for t in verts {
        for p in [t.p0, t.p1, t.p2] {
            lo = lo.min(v3(p));
            hi = hi.max(v3(p));
        }
    }
    let offset = (hi - lo).length() * 1e-5;
    let mut rays = Vec::with_capacity(count);
    while rays.len() < count {
        let t = &verts[((rng.next() * verts.len() as f32) as usize).min(verts.len() - 1)];
        let (p0, p1, p2) = (v3(t.p0), v3(t.p1), v3(t.p2));
        let n = (p1 - p0).cross(p2 - p0);
        if n.length_squared() == 0.0 {
            continue;
        }
        let n = n.normalize() * if rng.next() < 0.5 { 1.0 } else { -1.0 };
        let (mut a, mut b) = (rng.next(), rng.next());
        if a + b > 1.0 {
            (a, b) = (1.0 - a, 1.0 - b);
        }
        let p = p0 + a * (p1 - p0) + b * (p2 - p0) + n * offset;
        let (tangent, bitangent) = n.any_orthonormal_pair();
        let (r, phi) = (rng.next().sqrt(), rng.next() * std::f32::consts::TAU);
        let d = tangent * (r * phi.cos()) + bitangent * (r * phi.sin()) + n * (1.0 - r * r).sqrt();
        rays.push(QueryRay {
            origin: [p.x, p.y, p.z, 1e30],
            dir: [d.x, d.y, d.z, 0.0],
        });
    }
    rays
}

struct Gpu {
    _entry: ash::Entry,
    _instance: ash::Instance,
    device: ash::Device,
    accel: ash::khr::acceleration_structure::Device,
    queue: vk::Queue,
    pool: vk::CommandPool,
    memory_type: u32,
    name: String,
}

struct Buf {
    raw: vk::Buffer,
    memory: vk::DeviceMemory,
    size: u64,
}

impl Gpu {
    fn new() -> Result<Gpu> {
        // SAFETY: the create infos point at locals that outlive each call; every handle is used
        // on this one thread.
        unsafe {
            let entry = ash::Entry::load()?;
            let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
            let instance = entry.create_instance(
                &vk::InstanceCreateInfo::default().application_info(&app),
                None,
            )?;
            let physical = *instance
                .enumerate_physical_devices()?
                .first()
                .ok_or_else(|| anyhow!("no Vulkan device"))?;
            let props = instance.get_physical_device_properties(physical);
            let name = props.device_name_as_c_str()?.to_string_lossy().into_owned();
            let extensions = instance.enumerate_device_extension_properties(physical)?;
            let wanted: [&CStr; 3] = [
                ash::khr::acceleration_structure::NAME,
                ash::khr::ray_query::NAME,
                ash::khr::deferred_host_operations::NAME,
            ];
            for w in wanted {
                if !extensions
                    .iter()
                    .any(|e| e.extension_name_as_c_str() == Ok(w))
                {
                    bail!("{name} lacks {}", w.to_string_lossy());
                }
            }
            let names: Vec<_> = wanted.iter().map(|n| n.as_ptr()).collect();
            let family = instance
                .get_physical_device_queue_family_properties(physical)
                .iter()
                .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
                .ok_or_else(|| anyhow!("no compute queue"))? as u32;
            let priorities = [1.0];
            let queues = [vk::DeviceQueueCreateInfo::default()
                .queue_family_index(family)
                .queue_priorities(&priorities)];
            let mut v12 = vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);
            let mut accel_features = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default()
                .acceleration_structure(true);
            let mut rq_features = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
            let info = vk::DeviceCreateInfo::default()
                .queue_create_infos(&queues)
                .enabled_extension_names(&names)
                .push_next(&mut v12)
                .push_next(&mut accel_features)
                .push_next(&mut rq_features);
            let device = instance.create_device(physical, &info, None)?;
            let accel = ash::khr::acceleration_structure::Device::new(&instance, &device);
            let queue = device.get_device_queue(family, 0);
            let pool = device.create_command_pool(
                &vk::CommandPoolCreateInfo::default().queue_family_index(family),
                None,
            )?;
            let mem = instance.get_physical_device_memory_properties(physical);
            let want =
                vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
            let memory_type = (0..mem.memory_type_count)
                .find(|&i| mem.memory_types[i as usize].property_flags.contains(want))
                .ok_or_else(|| anyhow!("no host-visible memory"))?;
            Ok(Gpu {
                _entry: entry,
                _instance: instance,
                device,
                accel,
                queue,
                pool,
                memory_type,
                name,
            })
        }
    }

    fn buffer(&self, size: u64, usage: vk::BufferUsageFlags, data: Option<&[u8]>) -> Result<Buf> {
        // SAFETY: the memory is bound once, mapped for `size` bytes, and `data` fits in it.
        unsafe {
            let size = size.max(16);
            let usage = usage | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
            let raw = self.device.create_buffer(
                &vk::BufferCreateInfo::default().size(size).usage(usage),
                None,
            )?;
            let req = self.device.get_buffer_memory_requirements(raw);
            let mut flags = vk::MemoryAllocateFlagsInfo::default()
                .flags(vk::MemoryAllocateFlags::DEVICE_ADDRESS);
            let memory = self.device.allocate_memory(
                &vk::MemoryAllocateInfo::default()
                    .allocation_size(req.size)
                    .memory_type_index(self.memory_type)
                    .push_next(&mut flags),
                None,
            )?;
            self.device.bind_buffer_memory(raw, memory, 0)?;
            let ptr = self
                .device
                .map_memory(memory, 0, size, vk::MemoryMapFlags::empty())?
                as *mut u8;
            match data {
                Some(bytes) => std::ptr::copy_nonoverlapping(bytes.as_ptr(), ptr, bytes.len()),
                None => std::ptr::write_bytes(ptr, 0, size as usize),
            }
            self.device.unmap_memory(memory);
            Ok(Buf { raw, memory, size })
        }
    }

    fn read(&self, buf: &Buf) -> Result<Vec<u8>> {
        // SAFETY: no submission is pending (each is waited for), so the host may read the memory.
        unsafe {
            let ptr =
                self.device
                    .map_memory(buf.memory, 0, buf.size, vk::MemoryMapFlags::empty())?
                    as *const u8;
            let bytes = std::slice::from_raw_parts(ptr, buf.size as usize).to_vec();
            self.device.unmap_memory(buf.memory);
            Ok(bytes)
        }
    }

    fn address(&self, buf: &Buf) -> vk::DeviceAddress {
        // SAFETY: the buffer was created with SHADER_DEVICE_ADDRESS on memory allocated with it.
        unsafe {
            self.device
                .get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(buf.raw))
        }
    }

    /// Records with `record`, submits, waits; returns the wall time.
    fn run(&self, record: impl FnOnce(vk::CommandBuffer)) -> Result<Duration> {
        // SAFETY: the command buffer is recorded, submitted and waited for before it is freed.
        unsafe {
            let cb = self.device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(self.pool)
                    .command_buffer_count(1),
            )?[0];
            self.device
                .begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default())?;
            record(cb);
            self.device.end_command_buffer(cb)?;
            let fence = self
                .device
                .create_fence(&vk::FenceCreateInfo::default(), None)?;
            let start = Instant::now();
            let cbs = [cb];
            self.device.queue_submit(
                self.queue,
                &[vk::SubmitInfo::default().command_buffers(&cbs)],
                fence,
            )?;
            self.device.wait_for_fences(&[fence], true, u64::MAX)?;
            let took = start.elapsed();
            self.device.destroy_fence(fence, None);
            self.device.free_command_buffers(self.pool, &cbs);
            Ok(took)
        }
    }

    /// Builds a bottom-level structure over the triangle soup and a top level with one
    /// identity instance of it; returns the top level (and what must stay alive).
    fn build_tlas(
        &self,
        verts: &[bounce::gpu_types::TriangleVerts],
    ) -> Result<(vk::AccelerationStructureKHR, Vec<Buf>, Duration)> {
        // SAFETY: the instance record is plain data read as bytes; the buffers it and the
        // builds refer to are returned to the caller, which keeps them alive.
        unsafe {
            let input = vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR;
            let vertex_buffer = self.buffer(
                std::mem::size_of_val(verts) as u64,
                input,
                Some(bytemuck::cast_slice(verts)),
            )?;
            let triangles = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
                .vertex_format(vk::Format::R32G32B32_SFLOAT)
                .vertex_data(vk::DeviceOrHostAddressConstKHR {
                    device_address: self.address(&vertex_buffer),
                })
                .vertex_stride(16)
                .max_vertex(verts.len() as u32 * 3 - 1)
                .index_type(vk::IndexType::NONE_KHR);
            let geometry = [vk::AccelerationStructureGeometryKHR::default()
                .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
                .geometry(vk::AccelerationStructureGeometryDataKHR { triangles })
                .flags(vk::GeometryFlagsKHR::OPAQUE)];
            let (blas, blas_buffers) = self.build_level(
                vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
                &geometry,
                verts.len() as u32,
            )?;
            let blas_address = self.accel.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default()
                    .acceleration_structure(blas.0),
            );
            let instance = vk::AccelerationStructureInstanceKHR {
                transform: vk::TransformMatrixKHR {
                    matrix: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                },
                instance_custom_index_and_mask: vk::Packed24_8::new(0, 0xff),
                instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(
                    0,
                    vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE.as_raw() as u8,
                ),
                acceleration_structure_reference: vk::AccelerationStructureReferenceKHR {
                    device_handle: blas_address,
                },
            };
            let instance_bytes = std::slice::from_raw_parts(
                (&instance as *const vk::AccelerationStructureInstanceKHR).cast::<u8>(),
                std::mem::size_of::<vk::AccelerationStructureInstanceKHR>(),
            );
            let instance_buffer =
                self.buffer(instance_bytes.len() as u64, input, Some(instance_bytes))?;
            let instances = vk::AccelerationStructureGeometryInstancesDataKHR::default().data(
                vk::DeviceOrHostAddressConstKHR {
                    device_address: self.address(&instance_buffer),
                },
            );
            let geometry = [vk::AccelerationStructureGeometryKHR::default()
                .geometry_type(vk::GeometryTypeKHR::INSTANCES)
                .geometry(vk::AccelerationStructureGeometryDataKHR { instances })];
            let (tlas, tlas_buffers) =
                self.build_level(vk::AccelerationStructureTypeKHR::TOP_LEVEL, &geometry, 1)?;
            let mut keep = vec![vertex_buffer, instance_buffer];
            keep.extend(blas_buffers);
            keep.extend(tlas_buffers);
            Ok((tlas.0, keep, blas.1 + tlas.1))
        }
    }

    fn build_level(
        &self,
        ty: vk::AccelerationStructureTypeKHR,
        geometry: &[vk::AccelerationStructureGeometryKHR],
        primitives: u32,
    ) -> Result<((vk::AccelerationStructureKHR, Duration), Vec<Buf>)> {
        // SAFETY: storage and scratch are sized by the driver's own query and outlive the build,
        // which is waited for.
        unsafe {
            let mut build = vk::AccelerationStructureBuildGeometryInfoKHR::default()
                .ty(ty)
                .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
                .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
                .geometries(geometry);
            let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
            self.accel.get_acceleration_structure_build_sizes(
                vk::AccelerationStructureBuildTypeKHR::DEVICE,
                &build,
                &[primitives],
                &mut sizes,
            );
            let storage = self.buffer(
                sizes.acceleration_structure_size,
                vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR,
                None,
            )?;
            let scratch = self.buffer(
                sizes.build_scratch_size + 256,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                None,
            )?;
            let structure = self.accel.create_acceleration_structure(
                &vk::AccelerationStructureCreateInfoKHR::default()
                    .buffer(storage.raw)
                    .size(sizes.acceleration_structure_size)
                    .ty(ty),
                None,
            )?;
            build = build.dst_acceleration_structure(structure).scratch_data(
                vk::DeviceOrHostAddressKHR {
                    device_address: self.address(&scratch).next_multiple_of(256),
                },
            );
            let ranges = [
                vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(primitives)
            ];
            let took = self.run(|cb| {
                self.accel
                    .cmd_build_acceleration_structures(cb, &[build], &[&ranges]);
                let barrier = [vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR)
                    .dst_access_mask(vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR)];
                self.device.cmd_pipeline_barrier(
                    cb,
                    vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                    vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR
                        | vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::DependencyFlags::empty(),
                    &barrier,
                    &[],
                    &[],
                );
            })?;
            Ok(((structure, took), vec![storage, scratch]))
        }
    }

    /// A compute pipeline over `bindings` (binding number, descriptor type) with 4 bytes of
    /// push constants.
    fn pipeline(
        &self,
        spirv: &[u32],
        bindings: &[(u32, vk::DescriptorType)],
    ) -> Result<(vk::Pipeline, vk::PipelineLayout, vk::DescriptorSetLayout)> {
        // SAFETY: the create infos point at locals that outlive each call.
        unsafe {
            let layout_bindings: Vec<_> = bindings
                .iter()
                .map(|&(b, ty)| {
                    vk::DescriptorSetLayoutBinding::default()
                        .binding(b)
                        .descriptor_type(ty)
                        .descriptor_count(1)
                        .stage_flags(vk::ShaderStageFlags::COMPUTE)
                })
                .collect();
            let set_layout = self.device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            )?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .size(4)];
            let set_layouts = [set_layout];
            let layout = self.device.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&set_layouts)
                    .push_constant_ranges(&ranges),
                None,
            )?;
            let module = self
                .device
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(spirv), None)?;
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            let pipeline = self
                .device
                .create_compute_pipelines(
                    vk::PipelineCache::null(),
                    &[vk::ComputePipelineCreateInfo::default()
                        .stage(stage)
                        .layout(layout)],
                    None,
                )
                .map_err(|(_, e)| e)?[0];
            Ok((pipeline, layout, set_layout))
        }
    }

    fn descriptor_set(
        &self,
        set_layout: vk::DescriptorSetLayout,
        buffers: &[(u32, &Buf)],
        tlas: Option<(u32, vk::AccelerationStructureKHR)>,
    ) -> Result<vk::DescriptorSet> {
        // SAFETY: the writes name live buffers and the structure, with infos that outlive the call.
        unsafe {
            let sizes = [
                vk::DescriptorPoolSize::default()
                    .ty(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(8),
                vk::DescriptorPoolSize::default()
                    .ty(vk::DescriptorType::ACCELERATION_STRUCTURE_KHR)
                    .descriptor_count(1),
            ];
            let pool = self.device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1)
                    .pool_sizes(&sizes),
                None,
            )?;
            let layouts = [set_layout];
            let set = self.device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )?[0];
            let infos: Vec<_> = buffers
                .iter()
                .map(|(b, buf)| {
                    (
                        *b,
                        [vk::DescriptorBufferInfo::default()
                            .buffer(buf.raw)
                            .range(vk::WHOLE_SIZE)],
                    )
                })
                .collect();
            let mut writes: Vec<_> = infos
                .iter()
                .map(|(b, info)| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(*b)
                        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                        .buffer_info(info)
                })
                .collect();
            let structures = tlas.map(|(_, s)| [s]);
            let mut as_write = structures.as_ref().map(|s| {
                vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(s)
            });
            if let (Some((binding, _)), Some(w)) = (tlas, as_write.as_mut()) {
                let mut write = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::ACCELERATION_STRUCTURE_KHR)
                    .push_next(w);
                write.descriptor_count = 1;
                writes.push(write);
            }
            self.device.update_descriptor_sets(&writes, &[]);
            Ok(set)
        }
    }

    fn dispatch(
        &self,
        (pipeline, layout, _): (vk::Pipeline, vk::PipelineLayout, vk::DescriptorSetLayout),
        set: vk::DescriptorSet,
        count: u32,
    ) -> Result<Duration> {
        // SAFETY: `cb` is recording; the pipeline, set and push range match one another.
        self.run(|cb| unsafe {
            self.device
                .cmd_bind_pipeline(cb, vk::PipelineBindPoint::COMPUTE, pipeline);
            self.device.cmd_bind_descriptor_sets(
                cb,
                vk::PipelineBindPoint::COMPUTE,
                layout,
                0,
                &[set],
                &[],
            );
            let params = QueryParams { count };
            self.device.cmd_push_constants(
                cb,
                layout,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&params),
            );
            self.device.cmd_dispatch(cb, count.div_ceil(64), 1, 1);
        })
    }
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let scene = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box.gltf").into());
    let count: u32 = args
        .next()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1 << 20);
    let prepared = PreparedScene::load(&scene).with_context(|| scene.display().to_string())?;
    let arrays = &prepared.arrays;
    let rays = bounce_rays(&arrays.verts, count as usize);
    let gpu = Gpu::new()?;
    println!(
        "device {}, scene {} ({} triangles), {count} rays, closest + any hit each",
        gpu.name,
        scene.display(),
        arrays.verts.len()
    );
    // bounce's side runs through its own backend (its BVH reads nodes and vertices from
    // table textures), on a second logical device of the same physical device.
    let context = Context::new(None)?;
    let gpu_scene = prepared.upload(&context)?;
    let bvh_pipeline = Pipeline::new(&context, &kernels::BVH_QUERY)?;
    let ray_bytes: &[u8] = bytemuck::cast_slice(&rays);
    let hit_size = (rays.len() * std::mem::size_of::<QueryHit>()) as u64;
    let bvh_rays = context.upload("query rays", ray_bytes)?;
    let bvh_hits = context.zeroed("query hits", hit_size)?;
    let mut bindings = gpu_scene.bindings().to_vec();
    bindings.push(BufferBinding::whole("query_rays", &bvh_rays));
    bindings.push(BufferBinding::whole("query_hits", &bvh_hits));
    let bvh_group =
        bvh_pipeline.bind_group_with_tables(0, &bindings, &gpu_scene.table_bindings())?;
    let params = QueryParams { count };
    let groups = count.div_ceil(kernels::BVH_QUERY.workgroup_size[0]);

    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let ray_buffer = gpu.buffer(ray_bytes.len() as u64, storage, Some(ray_bytes))?;
    let rq_hits = gpu.buffer(hit_size, storage, None)?;
    let sb = vk::DescriptorType::STORAGE_BUFFER;
    let (tlas, _keep, build_time) = gpu.build_tlas(&arrays.verts)?;
    let rq_pipeline = gpu.pipeline(
        &ray_query_spirv()?,
        &[
            (0, vk::DescriptorType::ACCELERATION_STRUCTURE_KHR),
            (1, sb),
            (2, sb),
        ],
    )?;
    let rq_set = gpu.descriptor_set(
        rq_pipeline.2,
        &[(1, &ray_buffer), (2, &rq_hits)],
        Some((0, tlas)),
    )?;
    println!("driver acceleration structure build: {build_time:.2?}");

    let (mut bvh_times, mut rq_times) = (vec![], vec![]);
    for _ in 0..5 {
        bvh_times.push(bvh_pipeline.dispatch(
            &context,
            &bvh_group,
            bytemuck::bytes_of(&params),
            [groups, 1, 1],
        )?);
        rq_times.push(gpu.dispatch(rq_pipeline, rq_set, count)?);
    }
    let rays_per_s = |d: Duration| 2.0 * f64::from(count) / d.as_secs_f64() / 1e6;
    let (bvh, rq) = (median(bvh_times), median(rq_times));
    println!(
        "bounce BVH:      {bvh:.2?}  {:.2} M rays/s",
        rays_per_s(bvh)
    );
    println!("driver ray query: {rq:.2?}  {:.2} M rays/s", rays_per_s(rq));
    println!(
        "ray query / BVH time: {:.3}",
        rq.as_secs_f64() / bvh.as_secs_f64()
    );

    let a: Vec<QueryHit> =
        bytemuck::pod_collect_to_vec(&context.download(&bvh_hits)?[..hit_size as usize]);
    let b: Vec<QueryHit> = bytemuck::pod_collect_to_vec(&gpu.read(&rq_hits)?[..hit_size as usize]);
    let prim_differs = a.iter().zip(&b).filter(|(x, y)| x.prim != y.prim).count();
    let any_differs = a.iter().zip(&b).filter(|(x, y)| x.any != y.any).count();
    let misses = a.iter().filter(|x| x.prim == u32::MAX).count();
    println!(
        "closest hit names another triangle for {prim_differs} rays, any hit differs for {any_differs}; {misses} rays miss"
    );
    // SAFETY: a plain wait on the live device.
    unsafe { gpu.device.device_wait_idle()? };
    Ok(())
}
