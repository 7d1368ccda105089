//! Whether the device runs long loops to their end (see shaders/loop_probe.wgsl): decides how
//! many paths one trace-kernel invocation may take. Measured once per device and process.

use crate::gpu::{BufferBinding, Context, Pipeline};
use crate::kernels;

use super::RenderError;

/// More iterations than the 65,535 at which old llvmpipe stops an invocation's loops.
const PROBE_ITERATIONS: u32 = 1 << 20;

/// True when a loop of a million iterations runs to its end on `context`'s device.
pub fn runs_long_loops(context: &Context) -> Result<bool, RenderError> {
    let pipeline = Pipeline::new(context, &kernels::LOOP_PROBE)?;
    let words = [PROBE_ITERATIONS, 0];
    let buffer = context.upload("loop probe", bytemuck::cast_slice(&words))?;
    let group = pipeline.bind(&[BufferBinding::whole("probe", &buffer)])?;
    pipeline.dispatch(context, &group, &[], [1, 1, 1])?;
    let bytes = context.download(&buffer)?;
    let reached = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    Ok(reached == PROBE_ITERATIONS)
}
