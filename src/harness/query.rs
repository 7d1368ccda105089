//! Ray queries on the device through the `bvh_query` kernel: closest and any hit for a batch
//! of rays. Tests use it to check the GPU traversal against the CPU oracle.

use crate::bvh::Ray;
use crate::gpu::{BufferBinding, Context, Pipeline};
use crate::gpu_types::{QueryHit, QueryParams, QueryRay};
use crate::kernels;

use crate::render::{GpuScene, RenderError};

/// Traces `rays` on the device; hit `prim` indices are in BVH leaf order.
pub fn trace_rays(
    context: &Context,
    scene: &GpuScene,
    rays: &[Ray],
) -> Result<Vec<QueryHit>, RenderError> {
    let pipeline = Pipeline::new(context, &kernels::BVH_QUERY)?;
    let gpu_rays: Vec<QueryRay> = rays
        .iter()
        .map(|r| QueryRay {
            origin: [r.origin.x, r.origin.y, r.origin.z, r.tmax],
            dir: [r.dir.x, r.dir.y, r.dir.z, 0.0],
        })
        .collect();
    let ray_buffer = context.upload("query rays", bytemuck::cast_slice(&gpu_rays))?;
    let hit_size = (rays.len() * std::mem::size_of::<QueryHit>()) as u64;
    let hit_buffer = context.zeroed("query hits", hit_size)?;
    let mut bindings = scene.bindings().to_vec();
    bindings.push(BufferBinding::whole("query_rays", &ray_buffer));
    bindings.push(BufferBinding::whole("query_hits", &hit_buffer));
    let group = pipeline.bind_group_with_tables(0, &bindings, &scene.table_bindings())?;
    let params = QueryParams {
        count: rays.len() as u32,
    };
    let per_group = kernels::BVH_QUERY.workgroup_size[0];
    let groups = (rays.len() as u32).div_ceil(per_group);
    pipeline.dispatch(context, &group, bytemuck::bytes_of(&params), [groups, 1, 1])?;
    let bytes = context.download(&hit_buffer)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes[..hit_size as usize]))
}
