//! Reads rows of a table texture back through the `table_test` kernel, so tests can check
//! that uploading a table and addressing its rows (shaders/lib/table.wgsl) loses no bit.

use crate::gpu::{BufferBinding, Context, GpuError, Pipeline, TableBinding};
use crate::kernels;

/// Uploads `rows` as a table texture and returns the rows at `indices`, as the kernels see them.
pub fn read_table_rows(
    context: &Context,
    rows: &[[u32; 4]],
    indices: &[u32],
) -> Result<Vec<[u32; 4]>, GpuError> {
    let pipeline = Pipeline::new(context, &kernels::TABLE_TEST)?;
    let table = context.upload_table("test table", bytemuck::cast_slice(rows))?;
    let index_buffer = context.upload("table indices", bytemuck::cast_slice(indices))?;
    let out_size = (indices.len() * 16) as u64;
    let out = context.zeroed("table rows", out_size)?;
    let group = pipeline.bind_group_with_tables(
        0,
        &[
            BufferBinding {
                name: "table_indices",
                buffer: &index_buffer,
                offset: 0,
                range: (indices.len() * 4) as u64,
            },
            BufferBinding::whole("table_rows", &out),
        ],
        &[TableBinding {
            name: "table",
            table: &table,
        }],
    )?;
    let groups = (indices.len() as u32).div_ceil(kernels::TABLE_TEST.workgroup_size[0]);
    pipeline.dispatch(context, &group, &[], [groups, 1, 1])?;
    let bytes = context.download(&out)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes[..out_size as usize]))
}
