//! Material evaluation on the device through the `surface_test` kernel: `surface_at` and
//! `emission_at` at given hit points. Tests use it to check textures, vertex attributes and
//! normal mapping against what the host expects.

use crate::gpu::{BufferBinding, Context, Pipeline};
use crate::gpu_types::{Surface, SurfaceQuery};
use crate::kernels;

use crate::render::{GpuScene, RenderError};

/// Evaluates each (leaf-order triangle, bary_u, bary_v) on the device; returns the surface and
/// the emitted radiance light sampling sees there.
pub fn evaluate_surfaces(
    context: &Context,
    scene: &GpuScene,
    points: &[(u32, f32, f32)],
) -> Result<Vec<(Surface, [f32; 3])>, RenderError> {
    let pipeline = Pipeline::new(context, &kernels::SURFACE_TEST)?;
    let queries: Vec<SurfaceQuery> = points
        .iter()
        .map(|&(prim, bary_u, bary_v)| SurfaceQuery {
            prim,
            bary_u,
            bary_v,
            _pad: 0,
        })
        .collect();
    let query_buffer = context.upload("surface queries", bytemuck::cast_slice(&queries))?;
    let surface_size = (points.len() * std::mem::size_of::<Surface>()) as u64;
    let emission_size = (points.len() * 16) as u64;
    let surfaces = context.zeroed("surface results", surface_size)?;
    let emissions = context.zeroed("emission results", emission_size)?;
    let mut bindings = scene.bindings().to_vec();
    bindings.extend(scene.surface_bindings());
    bindings.push(BufferBinding::whole("surface_queries", &query_buffer));
    bindings.push(BufferBinding::whole("surface_results", &surfaces));
    bindings.push(BufferBinding::whole("emission_results", &emissions));
    let group = pipeline.bind_group_with_tables(0, &bindings, &scene.table_bindings())?;
    let count = points.len() as u32;
    let groups = count.div_ceil(kernels::SURFACE_TEST.workgroup_size[0]);
    pipeline.dispatch(context, &group, bytemuck::bytes_of(&count), [groups, 1, 1])?;
    let surfaces: Vec<Surface> =
        bytemuck::pod_collect_to_vec(&context.download(&surfaces)?[..surface_size as usize]);
    let emissions: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&context.download(&emissions)?[..emission_size as usize]);
    Ok(surfaces
        .into_iter()
        .zip(emissions)
        .map(|(s, [r, g, b, _])| (s, [r, g, b]))
        .collect())
}
