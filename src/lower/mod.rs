//! Lowering: a loaded scene (and its environment map) turned, on the CPU, into the arrays the
//! kernels read, in their layout: geometry in BVH leaf order, materials, textures, the light
//! table with its alias sampling, the environment map's sampling tables. Nothing here touches
//! the device; `render` uploads the result.

mod emission_mean;
mod environment;
mod lights;
mod scene_arrays;
mod scene_bvh;
mod shading_table;
pub mod textures;

pub use emission_mean::emissive_texture_mean;
pub use environment::EnvironmentArrays;
pub use lights::{alias_table, LightArrays};
pub use scene_arrays::{material_features, scene_features, used_materials, SceneArrays};
pub use scene_bvh::{instance_records, scene_bvh};
pub use shading_table::ShadingTable;
