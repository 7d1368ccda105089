//! glTF materials to bounce materials: base colour and emission factors (no textures yet).

use std::path::Path;

use glam::Vec3;
use gltf::json;

use super::error::SceneError;
use super::Material;

/// The material used by primitives without one: glTF 2.0 §3.9.1 defaults
/// (baseColorFactor 1, emissiveFactor 0).
pub(crate) fn default_material() -> Material {
    Material {
        name: "default".to_string(),
        base_color: Vec3::ONE,
        emission: Vec3::ZERO,
    }
}

/// Converts every material of the document, in order, then appends [`default_material`].
/// Textures are not read yet; a warning says which materials lose one.
pub(crate) fn convert_all(
    file: &Path,
    root: &json::Root,
    warnings: &mut Vec<String>,
) -> Result<Vec<Material>, SceneError> {
    let mut out = root
        .materials
        .iter()
        .enumerate()
        .map(|(index, m)| convert(file, index, m))
        .collect::<Result<Vec<_>, _>>()?;
    let textured = root
        .materials
        .iter()
        .filter(|m| {
            m.pbr_metallic_roughness.base_color_texture.is_some() || m.emissive_texture.is_some()
        })
        .count();
    if textured > 0 {
        warnings.push(format!(
            "textures are not supported yet: {textured} material(s) use their factors alone"
        ));
    }
    // An emissive texture usually masks most of the surface; without it the whole surface
    // glows with emissiveFactor, which is worth calling out.
    let masked: Vec<String> = root
        .materials
        .iter()
        .zip(&out)
        .filter(|(m, converted)| m.emissive_texture.is_some() && converted.emission != Vec3::ZERO)
        .map(|(_, converted)| format!("'{}'", converted.name))
        .collect();
    if !masked.is_empty() {
        warnings.push(format!(
            "material(s) {} have an emissive texture; they emit emissiveFactor over the whole surface",
            masked.join(", ")
        ));
    }
    out.push(default_material());
    Ok(out)
}

fn convert(file: &Path, index: usize, m: &json::Material) -> Result<Material, SceneError> {
    let name = m
        .name
        .clone()
        .unwrap_or_else(|| format!("material {index}"));
    let fail = |cause: String| SceneError::Object {
        file: file.to_path_buf(),
        object: format!("material {index} '{name}'"),
        cause,
    };
    let [r, g, b, _alpha] = m.pbr_metallic_roughness.base_color_factor.0;
    let base = Vec3::new(r, g, b);
    if !base.is_finite() {
        return Err(fail(format!("baseColorFactor {base} is not finite")));
    }
    let emissive = Vec3::from_array(m.emissive_factor.0);
    if !emissive.is_finite() {
        return Err(fail(format!("emissiveFactor {emissive} is not finite")));
    }
    // KHR_materials_emissive_strength: the factor multiplies emissiveFactor; default 1.
    let strength = m
        .extensions
        .as_ref()
        .and_then(|e| e.emissive_strength.as_ref())
        .map_or(1.0, |s| s.emissive_strength.0);
    if !strength.is_finite() {
        return Err(fail(format!("emissiveStrength {strength} is not finite")));
    }
    Ok(Material {
        name,
        // A Lambertian albedo above 1 would create energy; the spec's range is [0, 1].
        base_color: base.clamp(Vec3::ZERO, Vec3::ONE),
        emission: (emissive * strength).max(Vec3::ZERO),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn materials(json_materials: &str) -> Result<Vec<Material>, SceneError> {
        let text = format!(r#"{{"asset":{{"version":"2.0"}},"materials":{json_materials}}}"#);
        let root: json::Root = json::deserialize::from_str(&text).unwrap();
        convert_all(Path::new("m.gltf"), &root, &mut Vec::new())
    }

    #[test]
    fn factors_strength_clamping_and_default() {
        let m = materials(
            r#"[{"name":"lamp","pbrMetallicRoughness":{"baseColorFactor":[2,0.5,-1,1]},
                 "emissiveFactor":[1,0.5,0],
                 "extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":4}}},
                {}]"#,
        )
        .unwrap();
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].name, "lamp");
        assert_eq!(m[0].base_color, Vec3::new(1.0, 0.5, 0.0));
        assert_eq!(m[0].emission, Vec3::new(4.0, 2.0, 0.0));
        assert_eq!(m[1].name, "material 1");
        assert_eq!(m[1].base_color, Vec3::ONE);
        assert_eq!(m[1].emission, Vec3::ZERO);
        assert_eq!(m[2], default_material());
    }

    #[test]
    fn textured_materials_are_reported() {
        let text = r#"{"asset":{"version":"2.0"},"materials":[
            {"name":"glow","emissiveFactor":[1,1,1],"emissiveTexture":{"index":0}},
            {"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}, {}]}"#;
        let root: json::Root = json::deserialize::from_str(text).unwrap();
        let mut warnings = Vec::new();
        convert_all(Path::new("m.gltf"), &root, &mut warnings).unwrap();
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(warnings[0].contains("2 material(s)"));
        assert!(warnings[1].contains("'glow'") && !warnings[1].contains("material 1"));
    }

    #[test]
    fn negative_emission_is_clamped() {
        let m = materials(
            r#"[{"emissiveFactor":[1,1,1],
                 "extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":-2}}}]"#,
        )
        .unwrap();
        assert_eq!(m[0].emission, Vec3::ZERO);
    }

    #[test]
    fn non_finite_factors_are_rejected() {
        // 1e39 overflows f32 to infinity when the JSON number is narrowed.
        let err = materials(r#"[{"name":"hot","emissiveFactor":[1e39,0,0]}]"#).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with("m.gltf: material 0 'hot': emissiveFactor"),
            "{msg}"
        );
        assert!(msg.contains("not finite"), "{msg}");
        let err = materials(r#"[{"pbrMetallicRoughness":{"baseColorFactor":[0,-1e39,0,1]}}]"#)
            .unwrap_err();
        assert!(err.to_string().contains("baseColorFactor"), "{err}");
    }
}
