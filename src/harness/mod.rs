//! Kernel test harnesses: the device-side ray queries, surface evaluation and table reads that
//! the tests check against the CPU, the wavefront shape of the path tracer (measured against
//! the trace kernel), the CPU twin of the Sobol sampler, and the generator and temporary
//! directories every test uses. Built only with the
//! `test-harness` feature (the test builds turn it on), so the shipped library and binary
//! carry neither this code nor the test kernels.

pub mod gltf_doc;
mod query;
pub mod sobol;
mod surface_query;
mod table_query;
mod test_support;
mod wavefront;

pub use query::trace_rays;
pub use surface_query::evaluate_surfaces;
pub use table_query::read_table_rows;
pub use test_support::{temp_dir, Rng, TempDir, TempFile};
pub use wavefront::{Wavefront, WavefrontOptions};
