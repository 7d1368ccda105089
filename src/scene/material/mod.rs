//! glTF materials to bounce materials: the metallic-roughness model of glTF 2.0 §3.9 with its
//! factors and texture references, and the KHR_materials_* extensions bounce reads (ior,
//! specular, transmission, volume, clearcoat, sheen, anisotropy, diffuse_transmission, iridescence,
//! dispersion, unlit, emissive_strength).
//!
//! The occlusion texture is not read: it approximates the shadowing of ambient light for
//! rasterisers, which a path tracer computes.
//!
//! Adding a material extension (as KHR_materials_sheen and _anisotropy were), in order:
//! 1. extensions.rs: the name in `MATERIAL_EXTENSIONS` and a reader into [`Material`] (fields.rs
//!    reads typed JSON fields; texture slots in texture_ref.rs and SLOT_* of surface.wgsl);
//!    the new fields and their defaults in [`Material`] here.
//! 2. The GPU material: `Material` in src/gpu_types.rs and shaders/lib/scene.wgsl, filled by
//!    src/lower/scene_arrays.rs.
//! 3. shaders/lib/surface.wgsl `surface_at` into `Surface` (and gpu_types::Surface), then
//!    shaders/lib/shading_frame.wgsl `pbr_params` into `PbrParams` (gltf_bsdf.wgsl, gpu_types).
//! 4. To compile it out of scenes without it: a feature in src/kernel_features.rs and
//!    shaders/lib/features.wgsl, detected in src/lower/scene_arrays.rs (`scene_features`).
//! 5. The lobe: its own shaders/lib file keeping bsdf.wgsl's `_eval` / `_pdf` / `_sample`
//!    contract, mixed in by gltf_bsdf.wgsl or gltf_layers.wgsl.
//! 6. Tests: tests.rs here, tests/suite/{materials,layouts}.rs, tests/suite/textures/surface.rs
//!    and tests/suite/bsdf/ (through shaders/bsdf_test.wgsl); README.md's extension list.

mod convert;
pub mod dispersion;
mod extensions;
pub(crate) use extensions::MATERIAL_EXTENSIONS;
mod fields;
mod texture_ref;

#[cfg(test)]
mod tests;

use glam::Vec3;

pub(crate) use convert::convert_all;
pub use texture_ref::{TextureRef, TextureSlot, TEXTURE_SLOTS};

/// glTF 2.0 §3.9.6 `alphaMode`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AlphaMode {
    /// Alpha is ignored.
    #[default]
    Opaque,
    /// Alpha below the material's cutoff is fully transparent, else fully opaque.
    Mask,
    /// Alpha blends the surface with what is behind it.
    Blend,
}

/// One material with every parameter bounce imports. Colours are linear RGB; every value is
/// finite and within its specified range.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// baseColorFactor rgb, in [0, 1].
    pub base_color: Vec3,
    /// baseColorFactor alpha, in [0, 1].
    pub alpha: f32,
    /// metallicFactor, in [0, 1].
    pub metallic: f32,
    /// roughnessFactor (perceptual roughness), in [0, 1].
    pub roughness: f32,
    /// emissiveFactor × KHR_materials_emissive_strength (default 1), never negative.
    pub emission: Vec3,
    pub alpha_mode: AlphaMode,
    /// alphaCutoff (only meaningful for [`AlphaMode::Mask`]), >= 0.
    pub alpha_cutoff: f32,
    pub double_sided: bool,
    /// normalTexture.scale: multiplies the tangent-space x and y of the normal map.
    pub normal_scale: f32,
    /// KHR_materials_unlit: the base colour is shown as is, without lighting.
    pub unlit: bool,
    /// KHR_materials_ior, >= 1 (default 1.5).
    pub ior: f32,
    /// KHR_materials_specular specularFactor, in [0, 1].
    pub specular: f32,
    /// KHR_materials_specular specularColorFactor, >= 0 (may exceed 1).
    pub specular_color: Vec3,
    /// KHR_materials_transmission transmissionFactor, in [0, 1].
    pub transmission: f32,
    /// KHR_materials_volume thicknessFactor, >= 0 (0: a thin-walled surface).
    pub thickness: f32,
    /// KHR_materials_volume attenuationDistance, > 0 (infinite: no absorption).
    pub attenuation_distance: f32,
    /// KHR_materials_volume attenuationColor, in [0, 1].
    pub attenuation_color: Vec3,
    /// KHR_materials_clearcoat clearcoatFactor, in [0, 1].
    pub clearcoat: f32,
    /// KHR_materials_clearcoat clearcoatRoughnessFactor, in [0, 1].
    pub clearcoat_roughness: f32,
    /// KHR_materials_clearcoat clearcoatNormalTexture.scale.
    pub clearcoat_normal_scale: f32,
    /// KHR_materials_sheen sheenColorFactor, in [0, 1].
    pub sheen_color: Vec3,
    /// KHR_materials_sheen sheenRoughnessFactor, in [0, 1].
    pub sheen_roughness: f32,
    /// KHR_materials_anisotropy anisotropyStrength, in [0, 1] (0: isotropic).
    pub anisotropy_strength: f32,
    /// KHR_materials_anisotropy anisotropyRotation: radians, counter-clockwise from the
    /// tangent towards the bitangent.
    pub anisotropy_rotation: f32,
    /// KHR_materials_diffuse_transmission diffuseTransmissionFactor, in [0, 1]: the share of
    /// the light entering the diffuse base that leaves on the other side.
    pub diffuse_transmission: f32,
    /// KHR_materials_diffuse_transmission diffuseTransmissionColorFactor, in [0, 1].
    pub diffuse_transmission_color: Vec3,
    /// KHR_materials_iridescence iridescenceFactor, in [0, 1] (0: no thin film).
    pub iridescence: f32,
    /// KHR_materials_iridescence iridescenceIor: the film's index, >= 1.
    pub iridescence_ior: f32,
    /// KHR_materials_iridescence iridescenceThicknessMinimum and _Maximum, nanometres, >= 0:
    /// the film's thickness where the thickness texture reads 0 and 1 (the maximum without
    /// the texture).
    pub iridescence_thickness: [f32; 2],
    /// KHR_materials_dispersion dispersion: 20 / the Abbe number, >= 0 (0: none). It bends
    /// light of each colour by its own index inside a volume ([`dispersion::channel_iors`]).
    pub dispersion: f32,
    /// The texture of each slot (indexed by `TextureSlot as usize`), where there is one.
    pub textures: [Option<TextureRef>; TEXTURE_SLOTS],
}

impl Material {
    /// A Lambertian surface: the glTF dielectric without its specular layer (metallic 0,
    /// KHR_materials_specular factor 0), which leaves exactly base_color / pi.
    pub fn lambertian(name: &str, base_color: Vec3) -> Material {
        Material {
            name: name.to_string(),
            base_color,
            metallic: 0.0,
            specular: 0.0,
            ..Material::default()
        }
    }
}

impl Default for Material {
    /// The material of primitives without one: the glTF defaults of every property (§3.9 and
    /// each extension's schema), named "default".
    fn default() -> Material {
        Material {
            name: "default".to_string(),
            base_color: Vec3::ONE,
            alpha: 1.0,
            metallic: 1.0,
            roughness: 1.0,
            emission: Vec3::ZERO,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            normal_scale: 1.0,
            unlit: false,
            ior: 1.5,
            specular: 1.0,
            specular_color: Vec3::ONE,
            transmission: 0.0,
            thickness: 0.0,
            attenuation_distance: f32::INFINITY,
            attenuation_color: Vec3::ONE,
            clearcoat: 0.0,
            clearcoat_roughness: 0.0,
            clearcoat_normal_scale: 1.0,
            sheen_color: Vec3::ZERO,
            sheen_roughness: 0.0,
            anisotropy_strength: 0.0,
            anisotropy_rotation: 0.0,
            diffuse_transmission: 0.0,
            diffuse_transmission_color: Vec3::ONE,
            iridescence: 0.0,
            iridescence_ior: 1.3,
            iridescence_thickness: [100.0, 400.0],
            dispersion: 0.0,
            textures: [None; TEXTURE_SLOTS],
        }
    }
}

impl Material {
    /// Whether KHR_materials_anisotropy makes the GGX lobes anisotropic somewhere: the
    /// strength factor multiplies the texture's, so a zero factor leaves them isotropic.
    pub fn is_anisotropic(&self) -> bool {
        self.anisotropy_strength > 0.0
    }

    /// The texture in `slot`, if any.
    pub fn texture(&self, slot: TextureSlot) -> Option<&TextureRef> {
        self.textures.get(slot as usize).and_then(Option::as_ref)
    }
}
