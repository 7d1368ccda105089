//! `#[repr(C)]` mirrors of the WGSL structs the host writes or reads, in one place. A test
//! checks each against the size and member offsets naga computes for the WGSL declaration.

use bytemuck::{Pod, Zeroable};

/// shaders/lib/scene.wgsl `BvhChild`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BvhChild {
    pub lo: [f32; 3],
    pub index: u32,
    pub hi: [f32; 3],
    pub count: u32,
}

/// shaders/lib/scene.wgsl `BvhNode`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BvhNode {
    pub a: BvhChild,
    pub b: BvhChild,
}

/// shaders/lib/scene.wgsl `TriangleVerts`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleVerts {
    pub p0: [f32; 4],
    pub p1: [f32; 4],
    pub p2: [f32; 4],
}

/// shaders/lib/scene.wgsl `TriangleShading`; `n0[3]` holds the material index's bits.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleShading {
    pub n0: [f32; 4],
    pub n1: [f32; 4],
    pub n2: [f32; 4],
}

/// shaders/lib/scene.wgsl `Material`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Material {
    pub base_color: [f32; 4],
    pub emission: [f32; 4],
}

/// shaders/trace.wgsl `FrameParams`: what stays fixed for a whole render.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct FrameParams {
    /// xyz: pinhole position; w: near-plane distance.
    pub camera_origin: [f32; 4],
    /// Half extents of the image plane at unit distance, along the image's right and up.
    pub camera_right: [f32; 4],
    pub camera_up: [f32; 4],
    pub camera_forward: [f32; 4],
    pub background: [f32; 4],
    pub width: u32,
    pub height: u32,
    pub max_bounces: u32,
    pub seed: u32,
    /// FLAG_AOVS | FLAG_ADAPTIVE | FLAG_SOBOL.
    pub flags: u32,
    /// Entries in the light table (0: no next-event estimation).
    pub light_count: u32,
    /// SAMPLING_MIS, SAMPLING_BSDF or SAMPLING_LIGHT.
    pub sampling: u32,
    /// > 0: the most any channel of one sample may contribute.
    pub clamp: f32,
    pub env: Environment,
}

/// shaders/lib/environment.wgsl `Environment`: the environment map's size, rotation and
/// selection probability (width 0: none).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Environment {
    pub width: u32,
    pub height: u32,
    pub rotation_cos: f32,
    pub rotation_sin: f32,
    pub pmf: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// `FrameParams::sampling`: next-event estimation and BSDF sampling, combined by MIS.
pub const SAMPLING_MIS: u32 = 0;
/// `FrameParams::sampling`: BSDF sampling only (paths find lights by chance).
pub const SAMPLING_BSDF: u32 = 1;
/// `FrameParams::sampling`: next-event estimation only for sampled lights.
pub const SAMPLING_LIGHT: u32 = 2;

/// `FrameParams::flags`: accumulate the first-hit AOVs.
pub const FLAG_AOVS: u32 = 1;
/// `FrameParams::flags`: skip pixels whose `active` entry is 0.
pub const FLAG_ADAPTIVE: u32 = 2;
/// `FrameParams::flags`: draw random numbers from the Owen-scrambled Sobol sampler.
pub const FLAG_SOBOL: u32 = 4;
/// `FrameParams::flags`: camera rays that escape see black, not the environment.
pub const FLAG_ENV_HIDDEN: u32 = 8;

/// shaders/trace.wgsl `Dispatch`: the immediate data of one dispatch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Dispatch {
    pub sample_index: u32,
    pub row_start: u32,
    pub row_count: u32,
    pub _pad: u32,
}

/// shaders/bvh_query.wgsl `QueryRay`: xyz origin / direction, origin.w = tmax.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct QueryRay {
    pub origin: [f32; 4],
    pub dir: [f32; 4],
}

/// shaders/bvh_query.wgsl `QueryHit`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct QueryHit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub prim: u32,
    pub any: u32,
}

/// shaders/bvh_query.wgsl `QueryParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct QueryParams {
    pub count: u32,
}

/// shaders/lib/lights.wgsl `Light`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Light {
    /// xyz: position (point, spot); w: area (area lights).
    pub position: [f32; 4],
    /// xyz: direction the light travels; w: range (0 = unlimited).
    pub direction: [f32; 4],
    /// rgb: radiance, intensity or irradiance; w: selection probability.
    pub emission: [f32; 4],
    pub kind: u32,
    pub triangle: u32,
    pub cos_inner: f32,
    pub cos_outer: f32,
}

/// shaders/lib/lights.wgsl `AliasEntry`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AliasEntry {
    pub threshold: f32,
    pub other: u32,
}

/// `Light::kind` values.
pub const LIGHT_AREA: u32 = 0;
pub const LIGHT_POINT: u32 = 1;
pub const LIGHT_SPOT: u32 = 2;
pub const LIGHT_DIRECTIONAL: u32 = 3;
pub const LIGHT_ENVIRONMENT: u32 = 4;

/// shaders/lib/gltf_bsdf.wgsl `PbrParams`: the glTF metallic-roughness material at a shading
/// point (with KHR_materials_ior and KHR_materials_specular).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct PbrParams {
    /// Linear base colour: diffuse albedo of a dielectric, F0 of a metal.
    pub base_color: [f32; 3],
    pub metallic: f32,
    /// F0 tint of the dielectric layer (specularColorFactor).
    pub specular_color: [f32; 3],
    /// Strength of the dielectric layer (specularFactor).
    pub specular: f32,
    /// Perceptual roughness; the GGX alpha is its square.
    pub roughness: f32,
    pub ior: f32,
    /// 0: the specification's single-scattering model; otherwise (the default) with
    /// multiple-scattering energy compensation.
    pub energy_compensation: u32,
    pub _pad: u32,
}

impl Default for PbrParams {
    /// The glTF defaults: white, fully metallic, fully rough, ior 1.5, specular 1; energy
    /// compensation on.
    fn default() -> PbrParams {
        PbrParams {
            base_color: [1.0; 3],
            metallic: 1.0,
            specular_color: [1.0; 3],
            specular: 1.0,
            roughness: 1.0,
            ior: 1.5,
            energy_compensation: 1,
            _pad: 0,
        }
    }
}
