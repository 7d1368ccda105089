//! Texture references of a material: which texture, which UV set, the KHR_texture_transform
//! matrix, and what the slot means (which channels, and whether they are sRGB-encoded colour).

use gltf::json;

use super::fields::{Fields, RawTextureInfo};
use crate::shader_constants as slot;

/// The texture slots of a material, numbered by the kernels' `SLOT_*` constants (their bit
/// in the device's texture mask).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureSlot {
    /// baseColorTexture: sRGB rgb, linear alpha.
    BaseColor = slot::SLOT_BASE_COLOR as isize,
    /// metallicRoughnessTexture: roughness in G, metallic in B.
    MetallicRoughness = slot::SLOT_METALLIC_ROUGHNESS as isize,
    /// normalTexture: tangent-space normal in rgb.
    Normal = slot::SLOT_NORMAL as isize,
    /// emissiveTexture: sRGB rgb.
    Emissive = slot::SLOT_EMISSIVE as isize,
    /// KHR_materials_transmission transmissionTexture: R.
    Transmission = slot::SLOT_TRANSMISSION as isize,
    /// KHR_materials_volume thicknessTexture: G.
    Thickness = slot::SLOT_THICKNESS as isize,
    /// KHR_materials_specular specularTexture: A.
    Specular = slot::SLOT_SPECULAR as isize,
    /// KHR_materials_specular specularColorTexture: sRGB rgb.
    SpecularColor = slot::SLOT_SPECULAR_COLOR as isize,
    /// KHR_materials_clearcoat clearcoatTexture: R.
    Clearcoat = slot::SLOT_CLEARCOAT as isize,
    /// KHR_materials_clearcoat clearcoatRoughnessTexture: G.
    ClearcoatRoughness = slot::SLOT_CLEARCOAT_ROUGHNESS as isize,
    /// KHR_materials_clearcoat clearcoatNormalTexture: tangent-space normal in rgb.
    ClearcoatNormal = slot::SLOT_CLEARCOAT_NORMAL as isize,
    /// KHR_materials_sheen sheenColorTexture: sRGB rgb.
    SheenColor = slot::SLOT_SHEEN_COLOR as isize,
    /// KHR_materials_sheen sheenRoughnessTexture: A.
    SheenRoughness = slot::SLOT_SHEEN_ROUGHNESS as isize,
    /// KHR_materials_anisotropy anisotropyTexture: direction in RG, strength in B.
    Anisotropy = slot::SLOT_ANISOTROPY as isize,
    /// KHR_materials_diffuse_transmission diffuseTransmissionTexture: A.
    DiffuseTransmission = slot::SLOT_DIFFUSE_TRANSMISSION as isize,
    /// KHR_materials_diffuse_transmission diffuseTransmissionColorTexture: sRGB rgb.
    DiffuseTransmissionColor = slot::SLOT_DIFFUSE_TRANSMISSION_COLOR as isize,
    /// KHR_materials_iridescence iridescenceTexture: R.
    Iridescence = slot::SLOT_IRIDESCENCE as isize,
    /// KHR_materials_iridescence iridescenceThicknessTexture: G.
    IridescenceThickness = slot::SLOT_IRIDESCENCE_THICKNESS as isize,
}

/// How many texture slots a material has: the kernels number them from 0 and put the
/// vertex-colour bit of the texture mask just above them.
pub const TEXTURE_SLOTS: usize = slot::SLOT_VERTEX_COLOR as usize;

// `Material::textures[slot as usize]` indexes by slot number, so ALL must list every slot in
// number order: checked when the crate compiles, against the kernels' numbers.
const _: () = {
    let mut i = 0;
    while i < TEXTURE_SLOTS {
        assert!(TextureSlot::ALL[i] as usize == i);
        i += 1;
    }
};

impl TextureSlot {
    pub const ALL: [TextureSlot; TEXTURE_SLOTS] = [
        TextureSlot::BaseColor,
        TextureSlot::MetallicRoughness,
        TextureSlot::Normal,
        TextureSlot::Emissive,
        TextureSlot::Transmission,
        TextureSlot::Thickness,
        TextureSlot::Specular,
        TextureSlot::SpecularColor,
        TextureSlot::Clearcoat,
        TextureSlot::ClearcoatRoughness,
        TextureSlot::ClearcoatNormal,
        TextureSlot::SheenColor,
        TextureSlot::SheenRoughness,
        TextureSlot::Anisotropy,
        TextureSlot::DiffuseTransmission,
        TextureSlot::DiffuseTransmissionColor,
        TextureSlot::Iridescence,
        TextureSlot::IridescenceThickness,
    ];

    /// The property name in glTF JSON.
    pub fn name(self) -> &'static str {
        match self {
            TextureSlot::BaseColor => "baseColorTexture",
            TextureSlot::MetallicRoughness => "metallicRoughnessTexture",
            TextureSlot::Normal => "normalTexture",
            TextureSlot::Emissive => "emissiveTexture",
            TextureSlot::Transmission => "transmissionTexture",
            TextureSlot::Thickness => "thicknessTexture",
            TextureSlot::Specular => "specularTexture",
            TextureSlot::SpecularColor => "specularColorTexture",
            TextureSlot::Clearcoat => "clearcoatTexture",
            TextureSlot::ClearcoatRoughness => "clearcoatRoughnessTexture",
            TextureSlot::ClearcoatNormal => "clearcoatNormalTexture",
            TextureSlot::SheenColor => "sheenColorTexture",
            TextureSlot::SheenRoughness => "sheenRoughnessTexture",
            TextureSlot::Anisotropy => "anisotropyTexture",
            TextureSlot::DiffuseTransmission => "diffuseTransmissionTexture",
            TextureSlot::DiffuseTransmissionColor => "diffuseTransmissionColorTexture",
            TextureSlot::Iridescence => "iridescenceTexture",
            TextureSlot::IridescenceThickness => "iridescenceThicknessTexture",
        }
    }

    /// Whether the slot holds sRGB-encoded colour, decoded to linear when sampled. The same
    /// image may serve a colour slot and a data slot: the decoding belongs to the reference.
    pub fn is_srgb(self) -> bool {
        matches!(
            self,
            TextureSlot::BaseColor
                | TextureSlot::Emissive
                | TextureSlot::SpecularColor
                | TextureSlot::SheenColor
                | TextureSlot::DiffuseTransmissionColor
        )
    }
}

/// A material's use of a texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into `Scene::textures`.
    pub texture: u32,
    /// The UV set: 0 (TEXCOORD_0) or 1 (TEXCOORD_1).
    pub texcoord: u32,
    /// KHR_texture_transform as a 2x3 matrix, rows for u' and v':
    /// `u' = t[0][0] u + t[0][1] v + t[0][2]`, likewise v' with row 1.
    pub transform: [[f32; 3]; 2],
    /// Decode sRGB to linear when sampling (see [`TextureSlot::is_srgb`]).
    pub srgb: bool,
}

pub(crate) const IDENTITY: [[f32; 3]; 2] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

impl TextureRef {
    /// Applies the transform to a UV pair.
    pub fn transform_uv(&self, uv: [f32; 2]) -> [f32; 2] {
        let [r0, r1] = self.transform;
        [
            r0[0] * uv[0] + r0[1] * uv[1] + r0[2],
            r1[0] * uv[0] + r1[1] * uv[1] + r1[2],
        ]
    }
}

/// The KHR_texture_transform matrix T · R · S of the extension's specification: offset
/// (translation), rotation (radians, counter-clockwise in UV space, which is clockwise in the
/// image since v points down) and scale.
pub(crate) fn transform_matrix(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> [[f32; 3]; 2] {
    let (sin, cos) = rotation.sin_cos();
    [
        [cos * scale[0], sin * scale[1], offset[0]],
        [-sin * scale[0], cos * scale[1], offset[1]],
    ]
}

/// Resolves a texture info object to a reference to glTF texture `info.index` (remapped to
/// `Scene::textures` later). `Ok(None)` (with a warning) when bounce cannot use it.
pub(super) fn resolve(
    root: &json::Root,
    info: &RawTextureInfo,
    slot: TextureSlot,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<Option<TextureRef>, String> {
    if info.index >= root.textures.len() {
        return Err(format!(
            "{path} refers to texture {}, which does not exist",
            info.index
        ));
    }
    let mut texcoord = info.tex_coord;
    let mut transform = IDENTITY;
    if let Some(value) = &info.transform {
        let fields = Fields::of(value, &format!("{path}.extensions.KHR_texture_transform"))?;
        let offset = fields.vec2("offset", [0.0, 0.0])?;
        let rotation = fields.number("rotation", 0.0)?;
        let scale = fields.vec2("scale", [1.0, 1.0])?;
        transform = transform_matrix(offset, rotation, scale);
        // The extension's texCoord, when present, overrides the texture info's.
        if let Some(set) = fields.index("texCoord")? {
            texcoord = set;
        }
    }
    if texcoord > 1 {
        warnings.push(format!(
            "{path} uses TEXCOORD_{texcoord}; bounce reads TEXCOORD_0 and TEXCOORD_1 only, so the texture is ignored"
        ));
        return Ok(None);
    }
    Ok(Some(TextureRef {
        texture: info.index as u32,
        texcoord: texcoord as u32,
        transform,
        srgb: slot.is_srgb(),
    }))
}
