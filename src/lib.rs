//! bounce: a physically based path tracer for glTF scenes, running as a Vulkan compute shader.
//!
//! The stages, each usable alone: [`scene`] imports glTF into flat arrays, [`bvh`] builds and
//! traverses the acceleration structure on the CPU, [`render`] uploads it and runs the
//! [`kernels`] on a [`gpu`] device (the BSDF's tables in [`ggx_albedo`] and [`sheen_albedo`]),
//! and [`output`] writes the image ([`denoise`] optionally denoises it, [`viewer`] streams
//! it to a running image viewer); [`record`] is what a render's files say about it, for
//! `resume` and `merge`. The binary (`src/main.rs`, `src/cli/`) wires them
//! together for the command line.

pub mod bvh;
pub mod bytes;
pub mod denoise;
pub mod film;
pub mod ggx_albedo;
pub mod gpu;
pub mod gpu_types;
#[cfg(any(test, feature = "test-harness"))]
pub mod harness;
pub mod kernel_features;
pub mod kernel_variants;
pub mod kernels;
pub mod lower;
pub mod output;
pub mod record;
pub mod render;
pub mod scene;
pub mod shader_constants;
// Shared with build.rs, which uses the parts the library does not (assembling from files).
#[allow(dead_code)]
mod shader_build;
pub mod sheen_albedo;
pub mod viewer;
