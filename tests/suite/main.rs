//! The integration suite: one test binary, GPU tests on whichever Vulkan device is found
//! (lavapipe in CI) with validation on; any validation message fails the test that caused it.

#[path = "../common/mod.rs"]
mod common;

mod animation;
mod anisotropy;
mod assets;
mod bsdf;
mod bvh_gpu;
mod camera_options;
mod cli_errors;
mod closed_forms;
mod cornell;
mod corrupt_state;
mod defaults;
mod denoise;
mod determinism;
mod device_faults;
mod dispersion;
mod environment;
mod furnace;
mod fuzz;
mod instancing;
mod layouts;
mod lights;
mod materials;
mod pipeline_cache;
mod progressive;
mod sampler;
mod shader_errors;
mod shading_frame;
mod specialisation;
mod submission_bound;
mod tables;
mod textures;
mod variants;
mod viewer;
mod wavefront;
mod write_failures;
