//! Material conversion: core factors, every extension, texture references and transforms.

use std::path::Path;

use glam::Vec3;
use gltf::json;

use super::texture_ref::{transform_matrix, IDENTITY};
use super::*;
use crate::scene::error::SceneError;

/// A document with `textures` textures (image 0 each) and the given materials.
fn convert_with(
    json_materials: &str,
    textures: usize,
) -> Result<(Vec<Material>, Vec<String>), SceneError> {
    let texture_list = vec![r#"{"source":0}"#; textures].join(",");
    let text = format!(
        r#"{{"asset":{{"version":"2.0"}},"images":[{{"uri":"a.png"}}],
            "textures":[{texture_list}],"materials":{json_materials}}}"#
    );
    let root: json::Root = json::deserialize::from_str(&text).unwrap();
    let mut warnings = Vec::new();
    let materials = convert_all(Path::new("m.gltf"), &root, &mut warnings)?;
    Ok((materials, warnings))
}

fn materials(json_materials: &str) -> Result<Vec<Material>, SceneError> {
    convert_with(json_materials, 0).map(|(m, _)| m)
}

/// Panics unless `json_materials` is refused with an error containing `cause`.
fn assert_refused(json_materials: &str, cause: &str) {
    let err = materials(json_materials).unwrap_err().to_string();
    assert!(err.contains(cause), "{err}");
}

#[test]
fn factors_strength_clamping_and_default() {
    let m = materials(
        r#"[{"name":"lamp","pbrMetallicRoughness":{"baseColorFactor":[2,0.5,-1,0.25],
                 "metallicFactor":0.25,"roughnessFactor":1.5},
             "emissiveFactor":[1,0.5,0],"alphaMode":"MASK","alphaCutoff":0.75,"doubleSided":true,
             "extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":4}}},
            {}]"#,
    )
    .unwrap();
    assert_eq!(m.len(), 3);
    assert_eq!(m[0].name, "lamp");
    assert_eq!(m[0].base_color, Vec3::new(1.0, 0.5, 0.0));
    assert_eq!(m[0].alpha, 0.25);
    assert_eq!((m[0].metallic, m[0].roughness), (0.25, 1.0));
    assert_eq!(m[0].emission, Vec3::new(4.0, 2.0, 0.0));
    assert_eq!(m[0].alpha_mode, AlphaMode::Mask);
    assert_eq!(m[0].alpha_cutoff, 0.75);
    assert!(m[0].double_sided);
    // An empty material has the glTF defaults, as has the appended default material.
    assert_eq!(m[1].name, "material 1");
    assert_eq!(
        m[1],
        Material {
            name: "material 1".into(),
            ..Material::default()
        }
    );
    assert_eq!(m[2], Material::default());
    assert_eq!((m[2].metallic, m[2].roughness, m[2].ior), (1.0, 1.0, 1.5));
    assert_eq!(m[2].attenuation_distance, f32::INFINITY);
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
    let err =
        materials(r#"[{"pbrMetallicRoughness":{"baseColorFactor":[0,-1e39,0,1]}}]"#).unwrap_err();
    assert!(err.to_string().contains("baseColorFactor"), "{err}");
    let err = materials(r#"[{"extensions":{"KHR_materials_ior":{"ior":1e40}}}]"#).unwrap_err();
    assert!(
        err.to_string()
            .contains("KHR_materials_ior.ior (1e40) is not finite"),
        "{err}"
    );
}

#[test]
fn every_extension_is_read_with_its_textures() {
    let (m, warnings) = convert_with(
        r#"[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0},
                                    "metallicRoughnessTexture":{"index":1,"texCoord":1}},
             "normalTexture":{"index":2,"scale":0.5},
             "emissiveTexture":{"index":3},
             "occlusionTexture":{"index":4},
             "extensions":{
               "KHR_materials_ior":{"ior":1.33},
               "KHR_materials_specular":{"specularFactor":0.5,"specularColorFactor":[2,1,0.5],
                  "specularTexture":{"index":5},"specularColorTexture":{"index":6}},
               "KHR_materials_transmission":{"transmissionFactor":0.9,
                  "transmissionTexture":{"index":7}},
               "KHR_materials_volume":{"thicknessFactor":0.1,"thicknessTexture":{"index":8},
                  "attenuationDistance":2,"attenuationColor":[0.5,0.25,1]},
               "KHR_materials_clearcoat":{"clearcoatFactor":1,"clearcoatRoughnessFactor":0.3,
                  "clearcoatTexture":{"index":9},"clearcoatRoughnessTexture":{"index":10},
                  "clearcoatNormalTexture":{"index":11,"scale":2}},
               "KHR_materials_sheen":{"sheenColorFactor":[0.2,0.4,0.6],"sheenRoughnessFactor":0.7,
                  "sheenColorTexture":{"index":0,"texCoord":1},"sheenRoughnessTexture":{"index":1}},
               "KHR_materials_anisotropy":{"anisotropyStrength":0.6,"anisotropyRotation":1.25,
                  "anisotropyTexture":{"index":4,"texCoord":1}},
               "KHR_materials_diffuse_transmission":{"diffuseTransmissionFactor":0.4,
                  "diffuseTransmissionColorFactor":[0.9,0.5,0.1],
                  "diffuseTransmissionTexture":{"index":3,"texCoord":1},
                  "diffuseTransmissionColorTexture":{"index":10}},
               "KHR_materials_iridescence":{"iridescenceFactor":0.8,"iridescenceIor":1.45,
                  "iridescenceThicknessMinimum":150,"iridescenceThicknessMaximum":600,
                  "iridescenceTexture":{"index":2},"iridescenceThicknessTexture":{"index":5,"texCoord":1}},
               "KHR_materials_dispersion":{"dispersion":0.36},
               "KHR_materials_unlit":{}}}]"#,
        12,
    )
    .unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let m = &m[0];
    assert_eq!(m.ior, 1.33);
    assert_eq!(
        (m.specular, m.specular_color),
        (0.5, Vec3::new(2.0, 1.0, 0.5))
    );
    assert_eq!(m.transmission, 0.9);
    assert_eq!(m.thickness, 0.1);
    assert_eq!(m.attenuation_distance, 2.0);
    assert_eq!(m.attenuation_color, Vec3::new(0.5, 0.25, 1.0));
    assert_eq!((m.clearcoat, m.clearcoat_roughness), (1.0, 0.3));
    assert_eq!(m.clearcoat_normal_scale, 2.0);
    assert_eq!(m.sheen_color, Vec3::new(0.2, 0.4, 0.6));
    assert_eq!(m.sheen_roughness, 0.7);
    assert_eq!((m.anisotropy_strength, m.anisotropy_rotation), (0.6, 1.25));
    assert!(m.is_anisotropic());
    assert_eq!(
        (m.diffuse_transmission, m.diffuse_transmission_color),
        (0.4, Vec3::new(0.9, 0.5, 0.1))
    );
    assert_eq!(
        (m.iridescence, m.iridescence_ior, m.iridescence_thickness),
        (0.8, 1.45, [150.0, 600.0])
    );
    assert_eq!(m.dispersion, 0.36);
    assert!(m.unlit);
    assert_eq!(m.normal_scale, 0.5);
    // Every slot got its texture (the occlusion texture is not read); colour slots decode sRGB.
    let expected: [(TextureSlot, u32, u32); TEXTURE_SLOTS] = [
        (TextureSlot::BaseColor, 0, 0),
        (TextureSlot::MetallicRoughness, 1, 1),
        (TextureSlot::Normal, 2, 0),
        (TextureSlot::Emissive, 3, 0),
        (TextureSlot::Transmission, 7, 0),
        (TextureSlot::Thickness, 8, 0),
        (TextureSlot::Specular, 5, 0),
        (TextureSlot::SpecularColor, 6, 0),
        (TextureSlot::Clearcoat, 9, 0),
        (TextureSlot::ClearcoatRoughness, 10, 0),
        (TextureSlot::ClearcoatNormal, 11, 0),
        (TextureSlot::SheenColor, 0, 1),
        (TextureSlot::SheenRoughness, 1, 0),
        (TextureSlot::Anisotropy, 4, 1),
        (TextureSlot::DiffuseTransmission, 3, 1),
        (TextureSlot::DiffuseTransmissionColor, 10, 0),
        (TextureSlot::Iridescence, 2, 0),
        (TextureSlot::IridescenceThickness, 5, 1),
    ];
    for (slot, texture, texcoord) in expected {
        let r = m.texture(slot).unwrap_or_else(|| panic!("{slot:?}"));
        assert_eq!((r.texture, r.texcoord), (texture, texcoord), "{slot:?}");
        assert_eq!(r.srgb, slot.is_srgb(), "{slot:?}");
        assert_eq!(r.transform, IDENTITY);
    }
    let srgb: Vec<_> = TextureSlot::ALL.iter().filter(|s| s.is_srgb()).collect();
    assert_eq!(
        srgb,
        [
            &TextureSlot::BaseColor,
            &TextureSlot::Emissive,
            &TextureSlot::SpecularColor,
            &TextureSlot::SheenColor,
            &TextureSlot::DiffuseTransmissionColor
        ]
    );
}

#[test]
fn texture_transform_on_core_and_extension_textures() {
    let (m, _) = convert_with(
        r#"[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0,"texCoord":0,
               "extensions":{"KHR_texture_transform":{"offset":[0,1],"rotation":1.5707963,
                                                      "scale":[0.5,0.5],"texCoord":1}}}},
             "extensions":{"KHR_materials_clearcoat":{"clearcoatTexture":{"index":0,
               "extensions":{"KHR_texture_transform":{"scale":[2,3]}}}}}}]"#,
        1,
    )
    .unwrap();
    let base = m[0].texture(TextureSlot::BaseColor).unwrap();
    // The extension's texCoord overrides the texture info's.
    assert_eq!(base.texcoord, 1);
    // The extension's example: the lower-left quadrant of the image, rotated: the UV square's
    // corners land on (0, 1), (0, 0.5), (0.5, 0.5) and (0.5, 1).
    let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let expected = [[0.0, 1.0], [0.0, 0.5], [0.5, 0.5], [0.5, 1.0]];
    for (c, e) in corners.iter().zip(expected) {
        let t = base.transform_uv(*c);
        assert!(
            (t[0] - e[0]).abs() < 1e-6 && (t[1] - e[1]).abs() < 1e-6,
            "{c:?} -> {t:?}, expected {e:?}"
        );
    }
    let coat = m[0].texture(TextureSlot::Clearcoat).unwrap();
    assert_eq!(coat.transform, [[2.0, 0.0, 0.0], [0.0, 3.0, 0.0]]);
    // T * R * S applies the scale first, then the rotation, then the offset.
    let t = transform_matrix([0.25, -0.5], 0.0, [2.0, 4.0]);
    assert_eq!(t, [[2.0, 0.0, 0.25], [0.0, 4.0, -0.5]]);
}

#[test]
fn bad_extension_data_is_an_error_naming_the_property() {
    let err = convert_with(
        r#"[{"extensions":{"KHR_materials_sheen":{"sheenColorTexture":{"index":3}}}}]"#,
        1,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains(
            "KHR_materials_sheen.sheenColorTexture refers to texture 3, which does not exist"
        ),
        "{err}"
    );
    assert_refused(
        r#"[{"extensions":{"KHR_materials_volume":{"attenuationColor":[1,1]}}}]"#,
        "KHR_materials_volume.attenuationColor is not an array of 3 numbers",
    );
    assert_refused(
        r#"[{"extensions":{"KHR_materials_anisotropy":{"anisotropyRotation":[]}}}]"#,
        "KHR_materials_anisotropy.anisotropyRotation is not a number",
    );
    let m = materials(r#"[{"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":3}}}]"#)
        .unwrap();
    assert_eq!(
        m[0].anisotropy_strength, 1.0,
        "clamped to the schema's range"
    );
    let m = materials(
        r#"[{"extensions":{"KHR_materials_diffuse_transmission":{"diffuseTransmissionFactor":-1,
             "diffuseTransmissionColorFactor":[2,0.5,-1]}}}]"#,
    )
    .unwrap();
    assert_eq!(
        (m[0].diffuse_transmission, m[0].diffuse_transmission_color),
        (0.0, Vec3::new(1.0, 0.5, 0.0)),
        "clamped to the schema's ranges"
    );
    let m = materials(
        r#"[{"extensions":{"KHR_materials_iridescence":{"iridescenceFactor":2,"iridescenceIor":0.5,
             "iridescenceThicknessMinimum":-5}}}]"#,
    )
    .unwrap();
    assert_eq!(
        (
            m[0].iridescence,
            m[0].iridescence_ior,
            m[0].iridescence_thickness
        ),
        (1.0, 1.0, [0.0, 400.0]),
        "clamped to the schema's ranges, the maximum's default"
    );
    let m = materials(r#"[{"extensions":{"KHR_materials_iridescence":{}}}]"#).unwrap();
    assert_eq!(
        (
            m[0].iridescence,
            m[0].iridescence_ior,
            m[0].iridescence_thickness
        ),
        (0.0, 1.3, [100.0, 400.0]),
        "the schema's defaults"
    );
    let m =
        materials(r#"[{"extensions":{"KHR_materials_dispersion":{"dispersion":-2}}}]"#).unwrap();
    assert_eq!(m[0].dispersion, 0.0, "clamped to the schema's minimum");
    let m = materials(r#"[{"extensions":{"KHR_materials_dispersion":{}}}]"#).unwrap();
    assert_eq!(m[0].dispersion, 0.0, "the schema's default: none");
    assert_refused(
        r#"[{"extensions":{"KHR_materials_dispersion":{"dispersion":"x"}}}]"#,
        "KHR_materials_dispersion.dispersion is not a number",
    );
    let m = materials(r#"[{"extensions":{"KHR_materials_diffuse_transmission":{}}}]"#).unwrap();
    assert_eq!(
        (m[0].diffuse_transmission, m[0].diffuse_transmission_color),
        (0.0, Vec3::ONE),
        "the schema's defaults"
    );
    assert_refused(r#"[{"extensions":{"KHR_materials_diffuse_transmission":{"diffuseTransmissionColorFactor":[1]}}}]"#, "KHR_materials_diffuse_transmission.diffuseTransmissionColorFactor is not an array of 3 numbers");
    assert_refused(
        r#"[{"extensions":{"KHR_materials_specular":{"specularFactor":"x"}}}]"#,
        "KHR_materials_specular.specularFactor is not a number",
    );
}

#[test]
fn unsupported_uv_sets_drop_the_texture_with_a_warning() {
    let (m, warnings) = convert_with(
        r#"[{"emissiveTexture":{"index":0,"texCoord":2},"emissiveFactor":[1,1,1]}]"#,
        1,
    )
    .unwrap();
    assert!(m[0].texture(TextureSlot::Emissive).is_none());
    assert_eq!(warnings.len(), 1);
    assert!(
        warnings[0].contains("emissiveTexture uses TEXCOORD_2"),
        "{warnings:?}"
    );
}
