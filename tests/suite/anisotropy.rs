//! KHR_materials_anisotropy in the renderer, on the furnace sphere of materials.rs (which has
//! neither TANGENT nor UVs, so its anisotropy follows the frame built from the normal, with a
//! warning): strength 0 renders bit for bit as the material without the extension; a white
//! anisotropic metal keeps its energy with compensation (within the BSDF test's documented
//! bound) and, without it, loses more than the isotropic metal of the same roughness, as the
//! wider alpha_t makes it; a scene that uses the extension is not warned about it.

use bounce::render::PreparedScene;
use serde_json::json;

use crate::materials::{furnace_with, render, sphere_bins};

/// A white metal of roughness 0.5 with the extension's object `anisotropy` (None: without).
fn metal(name: &str, anisotropy: Option<serde_json::Value>) -> PreparedScene {
    let mut material = json!({
        "name": name,
        "pbrMetallicRoughness": {"metallicFactor": 1.0, "roughnessFactor": 0.5}
    });
    if let Some(extension) = anisotropy {
        material["extensions"] = json!({ "KHR_materials_anisotropy": extension });
    }
    furnace_with(name, material)
}

#[test]
fn strength_zero_renders_exactly_as_without_the_extension() {
    // A dielectric with every lobe (specular layer, diffuse base) and a metal.
    for metallic in [0.0, 1.0] {
        let material = |extension: Option<serde_json::Value>| {
            let mut m = json!({
                "name": "plain",
                "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.2, 1.0],
                                         "metallicFactor": metallic, "roughnessFactor": 0.4}
            });
            if let Some(e) = extension {
                m["extensions"] = json!({ "KHR_materials_anisotropy": e });
            }
            m
        };
        let plain = furnace_with("aniso-zero-plain", material(None));
        let zero = furnace_with(
            "aniso-zero",
            material(Some(
                json!({"anisotropyStrength": 0.0, "anisotropyRotation": 1.0}),
            )),
        );
        let (a, b) = (render(&plain, 3, true), render(&zero, 3, true));
        assert!(
            a.pixels == b.pixels,
            "metallic {metallic}: strength 0 changed the image"
        );
    }
}

#[test]
fn an_anisotropic_white_metal_keeps_its_energy_and_loses_more_without_compensation() {
    let anisotropic = metal(
        "aniso-metal",
        Some(json!({"anisotropyStrength": 1.0, "anisotropyRotation": 0.5})),
    );
    assert!(
        anisotropic
            .scene
            .warnings
            .iter()
            .all(|w| !w.contains("unsupported")),
        "{:?}",
        anisotropic.scene.warnings
    );
    assert!(
        anisotropic
            .scene
            .warnings
            .iter()
            .any(|w| w
                .contains("is anisotropic but the primitive has neither TANGENT nor TEXCOORD_0")),
        "{:?}",
        anisotropic.scene.warnings
    );
    let bins = sphere_bins(&anisotropic, true, |_| 1.0);
    let worst = bins
        .iter()
        .map(|(v, s, _)| ((v - 1.0).abs() - 4.0 * s).max(0.0))
        .fold(0.0, f64::max);
    let values: Vec<String> = bins.iter().map(|b| format!("{:.4}", b.0)).collect();
    println!("compensated: bins {values:?}, worst excess over 4 sigma {worst:.4}");
    // The bound of bsdf::anisotropy's furnace (the effective-roughness table lookup).
    assert!(
        worst <= 0.04,
        "{values:?} is {worst} beyond 4% of 1 (+4 sigma)"
    );

    // Without compensation: every bin darker than the isotropic metal's by more than noise.
    let isotropic = metal("aniso-metal-isotropic", None);
    let lossy = sphere_bins(&anisotropic, false, |_| 0.0);
    let reference = sphere_bins(&isotropic, false, |_| 0.0);
    for ((a, sa, _), (i, si, _)) in lossy.iter().zip(&reference) {
        println!("single scattering: anisotropic {a:.4} +- {sa:.4}, isotropic {i:.4} +- {si:.4}");
        assert!(
            a + 4.0 * (sa * sa + si * si).sqrt() < *i,
            "anisotropic {a} +- {sa} not below isotropic {i} +- {si}"
        );
    }
}
