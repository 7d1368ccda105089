//! `#[repr(C)]` mirrors of the WGSL structs the host writes or reads, in one place. A test
//! checks each against the size and member offsets naga computes for the WGSL declaration.

use bytemuck::{Pod, Zeroable};

/// shaders/lib/scene.wgsl `BvhPackedNode`: the BVH module's packed node, as uploaded.
pub use crate::bvh::PackedNode as BvhPackedNode;

/// shaders/lib/scene.wgsl `TriangleVerts`; `p0[3]` is [`TRIANGLE_ALPHA_TESTED`] or
/// [`TRIANGLE_OPAQUE`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleVerts {
    pub p0: [f32; 4],
    pub p1: [f32; 4],
    pub p2: [f32; 4],
}

/// `TriangleVerts::p0[3]`: traversal runs the alpha test (shaders/lib/alpha.wgsl) on the
/// triangle's hits.
pub const TRIANGLE_ALPHA_TESTED: f32 = 1.0;
/// `TriangleVerts::p0[3]`: every hit on the triangle counts.
pub const TRIANGLE_OPAQUE: f32 = 0.0;

/// shaders/lib/scene.wgsl `TriangleShading`; `n0[3]` holds the material index's bits.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleShading {
    pub n0: [f32; 4],
    pub n1: [f32; 4],
    pub n2: [f32; 4],
}

/// shaders/lib/scene.wgsl `Material`: a material's factors and where its texture
/// references start in `texture_refs`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Material {
    /// rgb: baseColorFactor; a: its alpha.
    pub base_color: [f32; 4],
    /// rgb: emissive factor × strength; w: normalTexture.scale.
    pub emission: [f32; 4],
    /// rgb: specularColorFactor; w: specularFactor.
    pub specular: [f32; 4],
    /// rgb: attenuationColor; w: attenuationDistance (`f32::MAX`: no absorption).
    pub attenuation: [f32; 4],
    /// rgb: sheenColorFactor; w: sheenRoughnessFactor.
    pub sheen: [f32; 4],
    pub metallic: f32,
    pub roughness: f32,
    pub ior: f32,
    pub transmission: f32,
    pub thickness: f32,
    pub clearcoat: f32,
    pub clearcoat_roughness: f32,
    pub clearcoat_normal_scale: f32,
    pub alpha_cutoff: f32,
    /// MATERIAL_* bits.
    pub flags: u32,
    /// Bit s: texture slot s has a reference; bit [`SLOT_VERTEX_COLOR`]: apply COLOR_0.
    pub texture_mask: u32,
    /// Index of the material's first reference in `texture_refs`.
    pub first_texture: u32,
    /// KHR_materials_anisotropy: x = anisotropyStrength, (y, z) = (cos, sin) of
    /// anisotropyRotation; w unused.
    pub anisotropy: [f32; 4],
    /// KHR_materials_diffuse_transmission: rgb = diffuseTransmissionColorFactor, w =
    /// diffuseTransmissionFactor.
    pub diffuse_transmission: [f32; 4],
    /// KHR_materials_iridescence: iridescenceFactor, iridescenceIor,
    /// iridescenceThicknessMinimum, iridescenceThicknessMaximum (nanometres).
    pub iridescence: [f32; 4],
    /// KHR_materials_dispersion: xyz = the index of refraction of the red, green and blue
    /// channels (scene::channel_iors), w = dispersion (0: the material does not disperse).
    pub dispersion: [f32; 4],
}

// `Material::texture_mask` bits (SLOT_* of each texture slot, and SLOT_VERTEX_COLOR above
// them when the scene has COLOR_0); `Material::flags` bits (double-sided, unlit) and the
// alpha mode (ALPHA_*) stored from MATERIAL_ALPHA_SHIFT. Defined in shaders/lib/surface.wgsl.
pub use crate::shader_constants::{
    ALPHA_BLEND, ALPHA_MASK, ALPHA_OPAQUE, MATERIAL_ALPHA_SHIFT, MATERIAL_DOUBLE_SIDED,
    MATERIAL_UNLIT, SLOT_VERTEX_COLOR,
};

/// shaders/lib/textures.wgsl `TextureRef`: uv' = (transform_u · (uv, 1), transform_v · (uv, 1)).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TextureRef {
    pub transform_u: [f32; 3],
    /// Index into `texture_headers`.
    pub texture: u32,
    pub transform_v: [f32; 3],
    /// TEXREF_* bits.
    pub flags: u32,
}

// `TextureRef::flags`: sample with UV set 1 (TEXCOORD_1); decode the texels' rgb from sRGB.
// Defined in shaders/lib/textures.wgsl.
pub use crate::shader_constants::{TEXREF_SRGB, TEXREF_TEXCOORD_1};

/// shaders/lib/textures.wgsl `TextureHeader`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TextureHeader {
    pub width: u32,
    pub height: u32,
    /// Index of texel (0, 0) of the base level in its page; the mip chain follows it.
    pub offset: u32,
    /// Bits 0-1: page; 2-3: wrap S; 4-5: wrap T (WRAP_*); TEXTURE_NEAREST,
    /// TEXTURE_MIN_NEAREST, TEXTURE_MIP_NEAREST; the last mip level at TEXTURE_LEVELS_SHIFT.
    pub flags: u32,
}

// `TextureHeader::flags`: the wrap modes, nearest filtering instead of bilinear (magnified,
// minified), the nearest mip level instead of two, and the chain's length.
// Defined in shaders/lib/textures.wgsl.
pub use crate::shader_constants::{
    TEXTURE_LEVELS_MASK, TEXTURE_LEVELS_SHIFT, TEXTURE_MIN_NEAREST, TEXTURE_MIP_NEAREST,
    TEXTURE_NEAREST, WRAP_CLAMP_TO_EDGE, WRAP_MIRRORED_REPEAT, WRAP_REPEAT,
};
/// The number of texel page bindings (`texels_0` ..).
pub const TEXEL_PAGES: usize = 4;

/// shaders/lib/surface.wgsl `TriangleTexcoords`: one UV set at a triangle's three corners.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleTexcoords {
    pub c0: [f32; 2],
    pub c1: [f32; 2],
    pub c2: [f32; 2],
}

/// shaders/lib/surface.wgsl `TrianglePacked`: four 16-bit normalised values per corner
/// (unorm for colours, snorm for tangents), two per word, the first in the low half.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TrianglePacked {
    pub c0: [u32; 2],
    pub c1: [u32; 2],
    pub c2: [u32; 2],
}

/// shaders/lib/surface.wgsl `Surface`: the material evaluated at a hit point (read back by
/// the surface test kernel).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Surface {
    pub base_color: [f32; 3],
    pub alpha: f32,
    pub emission: [f32; 3],
    pub metallic: f32,
    pub normal: [f32; 3],
    pub roughness: f32,
    pub specular_color: [f32; 3],
    pub specular: f32,
    pub attenuation_color: [f32; 3],
    pub attenuation_distance: f32,
    pub sheen_color: [f32; 3],
    pub sheen_roughness: f32,
    pub clearcoat_normal: [f32; 3],
    pub clearcoat: f32,
    pub ior: f32,
    pub transmission: f32,
    pub thickness: f32,
    pub clearcoat_roughness: f32,
    pub alpha_cutoff: f32,
    pub flags: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    /// KHR_materials_anisotropy: unit world direction of the stretched width, and strength.
    pub anisotropy_direction: [f32; 3],
    pub anisotropy: f32,
    /// KHR_materials_diffuse_transmission: colour and factor, textures applied.
    pub diffuse_transmission_color: [f32; 3],
    pub diffuse_transmission: f32,
    /// KHR_materials_iridescence: strength, the film's index and thickness (nanometres),
    /// textures applied.
    pub iridescence: f32,
    pub iridescence_ior: f32,
    pub iridescence_thickness: f32,
    pub _pad2: u32,
}

/// shaders/surface_test.wgsl `SurfaceQuery`: a hit point to evaluate.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SurfaceQuery {
    /// Leaf-order triangle.
    pub prim: u32,
    pub bary_u: f32,
    pub bary_v: f32,
    pub _pad: u32,
}

/// shaders/lib/path.wgsl `FrameParams`: what stays fixed for a whole render.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct FrameParams {
    /// xyz: pinhole position (perspective) or the view rectangle's centre (orthographic);
    /// w: near-plane distance.
    pub camera_origin: [f32; 4],
    /// xyz: half extents of the image along its right and up, at unit distance (perspective)
    /// or in world units (orthographic); right w: the thin lens's radius (0: a pinhole), up w:
    /// the focus distance. See shaders/lib/camera.wgsl and `Camera::gpu_vectors`.
    pub camera_right: [f32; 4],
    pub camera_up: [f32; 4],
    /// xyz: the viewing direction; w: 1 for an orthographic camera.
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

// `FrameParams::sampling` (MIS, BSDF sampling only, light sampling only) and
// `FrameParams::flags` (AOVs, adaptive sampling, the Sobol sampler, a hidden environment,
// no energy compensation). Defined in shaders/lib/path.wgsl.
pub use crate::shader_constants::{
    FLAG_ADAPTIVE, FLAG_AOVS, FLAG_ENV_HIDDEN, FLAG_NO_ENERGY_COMPENSATION, FLAG_NO_TEXTURE_LOD,
    FLAG_SOBOL, SAMPLING_BSDF, SAMPLING_LIGHT, SAMPLING_MIS,
};

/// shaders/trace.wgsl `Dispatch`: the immediate data of one dispatch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Dispatch {
    pub sample_index: u32,
    pub row_start: u32,
    /// The most paths one invocation takes from the band's queue.
    pub paths_per_invocation: u32,
    /// The pixels of the band (in row order) this dispatch covers: [item_start, item_end).
    pub item_start: u32,
    pub item_end: u32,
    /// The band's queue counter it counts in; a band's consecutive dispatches alternate.
    pub slot: u32,
}

/// One instance of a two-level scene: `INSTANCE_ROWS` rows of the node table, after the
/// nodes' rows (shaders/lib/scene.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct InstanceRecord {
    /// Rows of the affine map from world to mesh space.
    pub mesh_from_world: [[f32; 4]; 3],
    /// The node index of the root of the instance's mesh tree.
    pub root: u32,
    /// [`INSTANCE_MIRRORED`] where the transform mirrors.
    pub flags: u32,
    pub _pad: [u32; 2],
    /// Rows of the affine map from mesh to world space.
    pub world_from_mesh: [[f32; 4]; 3],
    /// Rows of the normal matrix (xyz; w is 0).
    pub normal_from_mesh: [[f32; 4]; 3],
}

pub use crate::shader_constants::{INSTANCE_MIRRORED, INSTANCE_ROWS, NO_INSTANCE};

// The record is exactly the rows the kernels step over per instance.
const _: () = assert!(std::mem::size_of::<InstanceRecord>() == INSTANCE_ROWS as usize * 16);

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
    /// The instance hit; u32::MAX for none (a one-level scene).
    pub inst: u32,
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
    /// xyz: direction the light travels; w: range (0 = unlimited), or for area lights 1 when
    /// the emission is textured.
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

// `Light::kind` values. Defined in shaders/lib/lights.wgsl.
pub use crate::shader_constants::{
    LIGHT_AREA, LIGHT_DIRECTIONAL, LIGHT_ENVIRONMENT, LIGHT_POINT, LIGHT_SPOT,
};

/// shaders/lib/gltf_bsdf.wgsl `PbrParams`: the glTF metallic-roughness material at a shading
/// point (with KHR_materials_ior, _specular, _transmission, _volume, _sheen, _clearcoat,
/// _anisotropy, _diffuse_transmission and _iridescence).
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
    /// KHR_materials_transmission factor.
    pub transmission: f32,
    /// KHR_materials_sheen colour (0: no sheen) and roughness.
    pub sheen_color: [f32; 3],
    pub sheen_roughness: f32,
    /// Unit clearcoat normal in the local shading frame, and KHR_materials_clearcoat factor.
    pub clearcoat_normal: [f32; 3],
    pub clearcoat: f32,
    pub clearcoat_roughness: f32,
    /// Relative index of refraction seen from wo (ior entering a volume, 1 / ior leaving).
    pub eta: f32,
    /// Nonzero: thin-walled transmission (no volume, no bending).
    pub thin_walled: u32,
    /// Nonzero: a smooth thin wall whose straight-through transmission the path tracer takes
    /// as a pass through the surface; the BSDF leaves it out.
    pub pass_through: u32,
    /// KHR_materials_anisotropy: unit direction in the local frame (z = 0) and strength
    /// (0: isotropic).
    pub anisotropy_direction: [f32; 3],
    pub anisotropy: f32,
    /// KHR_materials_diffuse_transmission colour, and the share of the diffuse base that is
    /// transmitted (0: none).
    pub diffuse_transmission_color: [f32; 3],
    pub diffuse_transmission: f32,
    /// KHR_materials_iridescence strength (0: no film), the film's index and its thickness in
    /// nanometres.
    pub iridescence: f32,
    pub iridescence_ior: f32,
    pub iridescence_thickness: f32,
    pub _pad: u32,
}

impl Default for PbrParams {
    /// The glTF defaults: white, fully metallic, fully rough, ior 1.5, specular 1, no
    /// transmission, sheen, clearcoat, anisotropy or diffuse transmission, thin-walled; energy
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
            transmission: 0.0,
            sheen_color: [0.0; 3],
            sheen_roughness: 0.0,
            clearcoat_normal: [0.0, 0.0, 1.0],
            clearcoat: 0.0,
            clearcoat_roughness: 0.0,
            eta: 1.5,
            thin_walled: 1,
            pass_through: 0,
            anisotropy_direction: [1.0, 0.0, 0.0],
            anisotropy: 0.0,
            diffuse_transmission_color: [1.0; 3],
            diffuse_transmission: 0.0,
            iridescence: 0.0,
            iridescence_ior: 1.3,
            iridescence_thickness: 400.0,
            _pad: 0,
        }
    }
}
