//! One glTF material to a [`Material`]: the core metallic-roughness properties (glTF 2.0 §3.9),
//! KHR_materials_emissive_strength, then the other extensions.

use std::path::Path;

use glam::Vec3;
use gltf::json;
use gltf::json::validation::Checked;

use super::extensions::{unit, Reader};
use super::fields::RawTextureInfo;
use super::texture_ref::{self, TextureSlot};
use super::{AlphaMode, Material};
use crate::scene::error::SceneError;

/// Converts every material of the document, in order, then appends the default material
/// (for primitives without one). Texture references hold glTF texture indices.
pub(crate) fn convert_all(
    file: &Path,
    root: &json::Root,
    warnings: &mut Vec<String>,
) -> Result<Vec<Material>, SceneError> {
    let mut out = Vec::with_capacity(root.materials.len() + 1);
    for (index, m) in root.materials.iter().enumerate() {
        let name = m
            .name
            .clone()
            .unwrap_or_else(|| format!("material {index}"));
        let material =
            convert(root, m, name.clone(), warnings).map_err(|cause| SceneError::Object {
                file: file.to_path_buf(),
                object: format!("material {index} '{name}'"),
                cause,
            })?;
        out.push(material);
    }
    out.push(Material::default());
    Ok(out)
}

/// A core texture info (typed by gltf-json) in the form extensions use.
fn core_info(info: &json::texture::Info) -> RawTextureInfo {
    RawTextureInfo {
        index: info.index.value(),
        tex_coord: info.tex_coord as usize,
        scale: 1.0,
        transform: RawTextureInfo::transform_of(info.extensions.as_ref().map(|e| &e.others)),
    }
}

fn convert(
    root: &json::Root,
    m: &json::Material,
    name: String,
    warnings: &mut Vec<String>,
) -> Result<Material, String> {
    let pbr = &m.pbr_metallic_roughness;
    let [r, g, b, alpha] = pbr.base_color_factor.0;
    let base = Vec3::new(r, g, b);
    if !base.is_finite() || !alpha.is_finite() {
        return Err(format!(
            "baseColorFactor [{r}, {g}, {b}, {alpha}] is not finite"
        ));
    }
    let emissive = Vec3::from_array(m.emissive_factor.0);
    if !emissive.is_finite() {
        return Err(format!("emissiveFactor {emissive} is not finite"));
    }
    // KHR_materials_emissive_strength: the factor multiplies emissiveFactor; default 1.
    let strength = m
        .extensions
        .as_ref()
        .and_then(|e| e.emissive_strength.as_ref())
        .map_or(1.0, |s| s.emissive_strength.0);
    if !strength.is_finite() {
        return Err(format!("emissiveStrength {strength} is not finite"));
    }
    let finite = |what: &str, x: f32| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("{what} {x} is not finite"))
        }
    };
    let alpha_mode = match m.alpha_mode {
        Checked::Valid(json::material::AlphaMode::Opaque) => AlphaMode::Opaque,
        Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask,
        Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
        Checked::Invalid => return Err("alphaMode is not OPAQUE, MASK or BLEND".into()),
    };
    let mut material = Material {
        name,
        // A reflectance above 1 would create energy; the specified range is [0, 1].
        base_color: base.clamp(Vec3::ZERO, Vec3::ONE),
        alpha: unit(alpha),
        metallic: unit(finite("metallicFactor", pbr.metallic_factor.0)?),
        roughness: unit(finite("roughnessFactor", pbr.roughness_factor.0)?),
        emission: (emissive * strength).max(Vec3::ZERO),
        alpha_mode,
        alpha_cutoff: finite("alphaCutoff", m.alpha_cutoff.map_or(0.5, |c| c.0))?.max(0.0),
        double_sided: m.double_sided,
        normal_scale: 1.0,
        ..Material::default()
    };
    let mut core = |info: RawTextureInfo, slot: TextureSlot, warnings: &mut Vec<String>| {
        let path = slot.name();
        let reference = texture_ref::resolve(root, &info, slot, path, warnings)?;
        if let Some(t) = material.textures.get_mut(slot as usize) {
            *t = reference;
        }
        Ok::<_, String>(())
    };
    if let Some(info) = &pbr.base_color_texture {
        core(core_info(info), TextureSlot::BaseColor, warnings)?;
    }
    if let Some(info) = &pbr.metallic_roughness_texture {
        core(core_info(info), TextureSlot::MetallicRoughness, warnings)?;
    }
    if let Some(info) = &m.emissive_texture {
        core(core_info(info), TextureSlot::Emissive, warnings)?;
    }
    let mut normal_scale = 1.0;
    if let Some(normal) = &m.normal_texture {
        normal_scale = finite("normalTexture.scale", normal.scale)?;
        let info = RawTextureInfo {
            index: normal.index.value(),
            tex_coord: normal.tex_coord as usize,
            scale: normal.scale,
            transform: RawTextureInfo::transform_of(normal.extensions.as_ref().map(|e| &e.others)),
        };
        core(info, TextureSlot::Normal, warnings)?;
    }
    material.normal_scale = normal_scale;
    if let Some(extensions) = &m.extensions {
        Reader {
            root,
            material: &mut material,
            warnings,
        }
        .apply(&extensions.others)?;
    }
    Ok(material)
}
