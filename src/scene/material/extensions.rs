//! The KHR_materials_* extensions bounce reads, from each material's extension JSON. Defaults
//! and ranges are those of each extension's JSON schema; values outside a range are clamped.

use glam::Vec3;
use gltf::json::{self, Value};

use super::fields::Fields;
use super::texture_ref::{self, TextureSlot};
use super::Material;

/// The material extensions read here (KHR_materials_emissive_strength is read with the core
/// properties).
pub(crate) const MATERIAL_EXTENSIONS: &[&str] = &[
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_materials_anisotropy",
    "KHR_materials_diffuse_transmission",
    "KHR_materials_iridescence",
    "KHR_materials_dispersion",
    "KHR_materials_unlit",
];

/// Where material properties and texture references are read into.
pub(super) struct Reader<'a> {
    pub root: &'a json::Root,
    pub material: &'a mut Material,
    pub warnings: &'a mut Vec<String>,
}

impl Reader<'_> {
    /// Reads the texture info `key` of `fields` into `slot`; returns its `scale` (normal maps).
    fn texture(&mut self, fields: &Fields, key: &str, slot: TextureSlot) -> Result<f32, String> {
        let Some(info) = fields.texture(key)? else {
            return Ok(1.0);
        };
        let path = fields.path_of(key);
        let reference = texture_ref::resolve(self.root, &info, slot, &path, self.warnings)?;
        if let Some(t) = self.material.textures.get_mut(slot as usize) {
            *t = reference;
        }
        Ok(info.scale)
    }

    /// Applies every supported extension object among `others`.
    pub(super) fn apply(&mut self, others: &serde_json::Map<String, Value>) -> Result<(), String> {
        for (name, value) in others {
            // Others are named once by the document's extensionsUsed warning.
            if !MATERIAL_EXTENSIONS.contains(&name.as_str()) {
                continue;
            }
            let fields = Fields::of(value, name)?;
            match name.as_str() {
                "KHR_materials_ior" => self.ior(&fields)?,
                "KHR_materials_specular" => self.specular(&fields)?,
                "KHR_materials_transmission" => self.transmission(&fields)?,
                "KHR_materials_volume" => self.volume(&fields)?,
                "KHR_materials_clearcoat" => self.clearcoat(&fields)?,
                "KHR_materials_sheen" => self.sheen(&fields)?,
                "KHR_materials_anisotropy" => self.anisotropy(&fields)?,
                "KHR_materials_diffuse_transmission" => self.diffuse_transmission(&fields)?,
                "KHR_materials_iridescence" => self.iridescence(&fields)?,
                "KHR_materials_dispersion" => self.dispersion(&fields)?,
                "KHR_materials_unlit" => self.material.unlit = true,
                _ => {}
            }
        }
        Ok(())
    }

    fn ior(&mut self, f: &Fields) -> Result<(), String> {
        // Below 1 has no physical meaning for a dielectric surrounded by air.
        self.material.ior = f.number("ior", 1.5)?.max(1.0);
        Ok(())
    }

    fn specular(&mut self, f: &Fields) -> Result<(), String> {
        self.material.specular = unit(f.number("specularFactor", 1.0)?);
        self.material.specular_color = f.vec3("specularColorFactor", Vec3::ONE)?.max(Vec3::ZERO);
        self.texture(f, "specularTexture", TextureSlot::Specular)?;
        self.texture(f, "specularColorTexture", TextureSlot::SpecularColor)?;
        Ok(())
    }

    fn transmission(&mut self, f: &Fields) -> Result<(), String> {
        self.material.transmission = unit(f.number("transmissionFactor", 0.0)?);
        self.texture(f, "transmissionTexture", TextureSlot::Transmission)?;
        Ok(())
    }

    fn volume(&mut self, f: &Fields) -> Result<(), String> {
        self.material.thickness = f.number("thicknessFactor", 0.0)?.max(0.0);
        self.texture(f, "thicknessTexture", TextureSlot::Thickness)?;
        // The schema's default is +Infinity (no absorption), which JSON cannot spell.
        let distance = match f.number("attenuationDistance", 0.0)? {
            d if d > 0.0 => d,
            _ => f32::INFINITY,
        };
        self.material.attenuation_distance = distance;
        self.material.attenuation_color = f
            .vec3("attenuationColor", Vec3::ONE)?
            .clamp(Vec3::ZERO, Vec3::ONE);
        Ok(())
    }

    fn clearcoat(&mut self, f: &Fields) -> Result<(), String> {
        self.material.clearcoat = unit(f.number("clearcoatFactor", 0.0)?);
        self.material.clearcoat_roughness = unit(f.number("clearcoatRoughnessFactor", 0.0)?);
        self.texture(f, "clearcoatTexture", TextureSlot::Clearcoat)?;
        self.texture(
            f,
            "clearcoatRoughnessTexture",
            TextureSlot::ClearcoatRoughness,
        )?;
        self.material.clearcoat_normal_scale =
            self.texture(f, "clearcoatNormalTexture", TextureSlot::ClearcoatNormal)?;
        Ok(())
    }

    fn sheen(&mut self, f: &Fields) -> Result<(), String> {
        self.material.sheen_color = f
            .vec3("sheenColorFactor", Vec3::ZERO)?
            .clamp(Vec3::ZERO, Vec3::ONE);
        self.material.sheen_roughness = unit(f.number("sheenRoughnessFactor", 0.0)?);
        self.texture(f, "sheenColorTexture", TextureSlot::SheenColor)?;
        self.texture(f, "sheenRoughnessTexture", TextureSlot::SheenRoughness)?;
        Ok(())
    }

    fn anisotropy(&mut self, f: &Fields) -> Result<(), String> {
        self.material.anisotropy_strength = unit(f.number("anisotropyStrength", 0.0)?);
        self.material.anisotropy_rotation = f.number("anisotropyRotation", 0.0)?;
        self.texture(f, "anisotropyTexture", TextureSlot::Anisotropy)?;
        Ok(())
    }

    fn diffuse_transmission(&mut self, f: &Fields) -> Result<(), String> {
        self.material.diffuse_transmission = unit(f.number("diffuseTransmissionFactor", 0.0)?);
        self.material.diffuse_transmission_color = f
            .vec3("diffuseTransmissionColorFactor", Vec3::ONE)?
            .clamp(Vec3::ZERO, Vec3::ONE);
        self.texture(
            f,
            "diffuseTransmissionTexture",
            TextureSlot::DiffuseTransmission,
        )?;
        self.texture(
            f,
            "diffuseTransmissionColorTexture",
            TextureSlot::DiffuseTransmissionColor,
        )?;
        Ok(())
    }

    fn iridescence(&mut self, f: &Fields) -> Result<(), String> {
        self.material.iridescence = unit(f.number("iridescenceFactor", 0.0)?);
        // The schema's minimum for the film's index is 1; thicknesses are not negative.
        self.material.iridescence_ior = f.number("iridescenceIor", 1.3)?.max(1.0);
        let thickness = [
            f.number("iridescenceThicknessMinimum", 100.0)?.max(0.0),
            f.number("iridescenceThicknessMaximum", 400.0)?.max(0.0),
        ];
        self.material.iridescence_thickness = thickness;
        self.texture(f, "iridescenceTexture", TextureSlot::Iridescence)?;
        self.texture(
            f,
            "iridescenceThicknessTexture",
            TextureSlot::IridescenceThickness,
        )?;
        Ok(())
    }

    fn dispersion(&mut self, f: &Fields) -> Result<(), String> {
        // 20 / Abbe number; the schema's minimum is 0 (no dispersion), with no maximum.
        self.material.dispersion = f.number("dispersion", 0.0)?.max(0.0);
        Ok(())
    }
}

/// Clamps to [0, 1], the range of every factor so named in the schemas.
pub(super) fn unit(x: f32) -> f32 {
    x.clamp(0.0, 1.0)
}
