//! `surface_at` on the device returns every material parameter glTF defines at a hit point:
//! each factor times the right channel of its texture (sRGB-decoded for colour), COLOR_0, the
//! normal map in the tangent frame (TANGENT, or MikkTSpace when absent, also under a mirroring
//! node), KHR_materials_anisotropy's direction in that frame, KHR_materials_diffuse_transmission's
//! factor (alpha) and colour (sRGB), KHR_materials_iridescence's strength (R) and thickness (G
//! between the minimum and maximum), and the flags; `emission_at` agrees with it.

use bounce::gpu_types::{
    Surface, ALPHA_MASK, MATERIAL_ALPHA_SHIFT, MATERIAL_DOUBLE_SIDED, MATERIAL_UNLIT,
};
use bounce::render::PreparedScene;
use serde_json::json;

use super::plane::{Plane, Texels};
use super::reference::{sample, NEAREST};
use crate::common;

/// Float rounding of a few operations on values near 1; snorm16 tangents (1/32767 steps)
/// are exact for the axis-aligned tangents used here.
const TOLERANCE: f32 = 2e-5;

/// A plane whose material uses texture 0 in every slot, with distinct factors.
fn full_material() -> Plane {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": NEAREST});
    plane.base_color_factor = [0.9, 0.8, 0.7, 0.6];
    plane.colors = Some([
        [255, 128, 64, 200],
        [200, 128, 64, 250],
        [255, 178, 114, 150],
    ]);
    let t = |extra: serde_json::Value| {
        let mut info = json!({"index": 0});
        super::plane::merge(&mut info, &extra);
        info
    };
    plane.material = json!({
        "pbrMetallicRoughness": {"metallicFactor": 0.5, "roughnessFactor": 0.8,
                                 "metallicRoughnessTexture": t(json!({}))},
        "normalTexture": t(json!({"scale": 0.7})),
        "emissiveTexture": t(json!({})),
        "emissiveFactor": [1.0, 0.5, 0.25],
        "alphaMode": "MASK",
        "alphaCutoff": 0.3,
        "doubleSided": true,
        "extensions": {
            "KHR_materials_emissive_strength": {"emissiveStrength": 4.0},
            "KHR_materials_ior": {"ior": 1.4},
            "KHR_materials_specular": {"specularFactor": 0.6, "specularColorFactor": [1.5, 1.0, 0.5],
                "specularTexture": t(json!({})), "specularColorTexture": t(json!({}))},
            "KHR_materials_transmission": {"transmissionFactor": 0.75,
                "transmissionTexture": t(json!({}))},
            "KHR_materials_volume": {"thicknessFactor": 2.0, "thicknessTexture": t(json!({})),
                "attenuationDistance": 3.0, "attenuationColor": [0.9, 0.5, 0.1]},
            "KHR_materials_clearcoat": {"clearcoatFactor": 0.9, "clearcoatRoughnessFactor": 0.4,
                "clearcoatTexture": t(json!({})), "clearcoatRoughnessTexture": t(json!({})),
                "clearcoatNormalTexture": t(json!({"scale": 1.3}))},
            "KHR_materials_sheen": {"sheenColorFactor": [0.5, 0.6, 0.7], "sheenRoughnessFactor": 0.9,
                "sheenColorTexture": t(json!({})), "sheenRoughnessTexture": t(json!({}))},
            "KHR_materials_anisotropy": {"anisotropyStrength": 0.8,
                "anisotropyRotation": ANISOTROPY_ROTATION, "anisotropyTexture": t(json!({}))},
            "KHR_materials_diffuse_transmission": {"diffuseTransmissionFactor": 0.65,
                "diffuseTransmissionColorFactor": [0.3, 0.8, 0.6],
                "diffuseTransmissionTexture": t(json!({})),
                "diffuseTransmissionColorTexture": t(json!({}))},
            "KHR_materials_iridescence": {"iridescenceFactor": 0.9, "iridescenceIor": 1.4,
                "iridescenceThicknessMinimum": 120.0, "iridescenceThicknessMaximum": 520.0,
                "iridescenceTexture": t(json!({})), "iridescenceThicknessTexture": t(json!({}))},
            "KHR_materials_unlit": {}
        }
    });
    plane.extensions_used = vec![
        "KHR_materials_emissive_strength",
        "KHR_materials_ior",
        "KHR_materials_specular",
        "KHR_materials_transmission",
        "KHR_materials_volume",
        "KHR_materials_clearcoat",
        "KHR_materials_sheen",
        "KHR_materials_anisotropy",
        "KHR_materials_diffuse_transmission",
        "KHR_materials_iridescence",
        "KHR_materials_unlit",
    ];
    plane
}

/// anisotropyRotation of `full_material`, radians.
const ANISOTROPY_ROTATION: f64 = 0.6;

/// KHR_materials_anisotropy's direction and strength: texel rg in [0, 1] to [-1, 1], rotated
/// counter-clockwise by the rotation, in the frame (t, b), normalised; strength = factor × b.
/// None where the direction vanishes.
fn anisotropy(texel: [f64; 4], t: [f64; 3], b: [f64; 3]) -> Option<([f64; 3], f64)> {
    let d = [2.0 * texel[0] - 1.0, 2.0 * texel[1] - 1.0];
    let (sin, cos) = ANISOTROPY_ROTATION.sin_cos();
    let r = [cos * d[0] - sin * d[1], sin * d[0] + cos * d[1]];
    let v: [f64; 3] = std::array::from_fn(|i| r[0] * t[i] + r[1] * b[i]);
    let len = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    (len > 1e-3).then(|| (v.map(|c| c / len), 0.8 * texel[2]))
}

/// Evaluates the surface at several points of each triangle; returns (local x, y of the
/// point, surface, emission_at).
fn evaluate(test: &str, plane: &Plane, mirror_x: bool) -> Vec<(f64, f64, Surface, [f32; 3])> {
    let dir = common::temp_dir(test);
    let prepared = PreparedScene::load(&plane.write(&dir, "plane")).unwrap();
    let bary = [
        (0.2, 0.3),
        (0.6, 0.1),
        (0.15, 0.7),
        (0.4, 0.4),
        (0.05, 0.05),
    ];
    let mut points = Vec::new();
    let mut places = Vec::new();
    for prim in 0..prepared.bvh.order.len() as u32 {
        let [p0, p1, p2] = prepared.scene.positions[prepared.bvh.order[prim as usize] as usize];
        for &(u, v) in &bary {
            let p = p0 * (1.0 - u - v) + p1 * u + p2 * v;
            let x = if mirror_x { -p.x } else { p.x };
            places.push((f64::from(x), f64::from(p.y)));
            points.push((prim, u, v));
        }
    }
    let context = common::gpu();
    let gpu_scene = prepared.upload(&context).unwrap();
    let results = bounce::harness::evaluate_surfaces(&context, &gpu_scene, &points).unwrap();
    places
        .into_iter()
        .zip(results)
        .map(|((x, y), (s, e))| (x, y, s, e))
        .collect()
}

fn close(what: &str, got: &[f32], want: &[f64]) {
    for (g, w) in got.iter().zip(want) {
        assert!(
            (f64::from(*g) - w).abs() <= f64::from(TOLERANCE),
            "{what}: {got:?}, expected {want:?}"
        );
    }
}

/// The normal glTF §3.9.3 defines: texel rgb in [0, 1] to [-1, 1], x and y scaled, in the
/// frame (t, b, n), normalised.
fn mapped(texel: [f64; 4], scale: f64, t: [f64; 3], b: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let m = [
        (2.0 * texel[0] - 1.0) * scale,
        (2.0 * texel[1] - 1.0) * scale,
        2.0 * texel[2] - 1.0,
    ];
    let v: [f64; 3] = std::array::from_fn(|i| m[0] * t[i] + m[1] * b[i] + m[2] * n[i]);
    let len = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    v.map(|c| c / len)
}

/// Checks every field against the plane's material, with the normal-map frame (t, b).
fn check_all(plane: &Plane, results: &[(f64, f64, Surface, [f32; 3])], t: [f64; 3], b: [f64; 3]) {
    let n = [0.0, 0.0, 1.0];
    for &(x, y, s, e) in results {
        let uv = plane.uv_at(0, x, y);
        let image = &plane.image;
        let lin = sample(image, &plane.sampler, uv, false);
        let srgb = sample(image, &plane.sampler, uv, true);
        let color = plane.color_at(x, y);
        let f = plane.base_color_factor.map(f64::from);
        let at = format!("({x:.3}, {y:.3})");
        close(
            &format!("base colour at {at}"),
            &s.base_color,
            &std::array::from_fn::<f64, 3, _>(|c| f[c] * srgb[c] * color[c]),
        );
        close("alpha", &[s.alpha], &[f[3] * srgb[3] * color[3]]);
        close("metallic", &[s.metallic], &[0.5 * lin[2]]);
        close("roughness", &[s.roughness], &[0.8 * lin[1]]);
        let emission: [f64; 3] = std::array::from_fn(|c| [1.0, 0.5, 0.25][c] * 4.0 * srgb[c]);
        close("emission", &s.emission, &emission);
        close("emission_at", &e, &emission);
        close("normal", &s.normal, &mapped(lin, 0.7, t, b, n));
        close(
            "clearcoat normal",
            &s.clearcoat_normal,
            &mapped(lin, 1.3, t, b, n),
        );
        close("specular", &[s.specular], &[0.6 * lin[3]]);
        close(
            "specular colour",
            &s.specular_color,
            &std::array::from_fn::<f64, 3, _>(|c| [1.5, 1.0, 0.5][c] * srgb[c]),
        );
        close("transmission", &[s.transmission], &[0.75 * lin[0]]);
        close("thickness", &[s.thickness], &[2.0 * lin[1]]);
        close("clearcoat", &[s.clearcoat], &[0.9 * lin[0]]);
        close(
            "clearcoat roughness",
            &[s.clearcoat_roughness],
            &[0.4 * lin[1]],
        );
        close(
            "sheen colour",
            &s.sheen_color,
            &std::array::from_fn::<f64, 3, _>(|c| [0.5, 0.6, 0.7][c] * srgb[c]),
        );
        close("sheen roughness", &[s.sheen_roughness], &[0.9 * lin[3]]);
        if let Some((direction, strength)) = anisotropy(lin, t, b) {
            close("anisotropy direction", &s.anisotropy_direction, &direction);
            close("anisotropy strength", &[s.anisotropy], &[strength]);
        }
        close(
            "diffuse transmission",
            &[s.diffuse_transmission],
            &[0.65 * lin[3]],
        );
        close(
            "diffuse transmission colour",
            &s.diffuse_transmission_color,
            &std::array::from_fn::<f64, 3, _>(|c| [0.3, 0.8, 0.6][c] * srgb[c]),
        );
        close("iridescence", &[s.iridescence], &[0.9 * lin[0]]);
        close("iridescence ior", &[s.iridescence_ior], &[1.4]);
        // Thickness in nanometres: the tolerance is relative.
        let thickness = 120.0 + (520.0 - 120.0) * lin[1];
        assert!(
            (f64::from(s.iridescence_thickness) - thickness).abs() < 1e-5 * thickness,
            "iridescence thickness {}, expected {thickness}",
            s.iridescence_thickness
        );
        close("ior", &[s.ior], &[1.4]);
        close("attenuation colour", &s.attenuation_color, &[0.9, 0.5, 0.1]);
        close("attenuation distance", &[s.attenuation_distance], &[3.0]);
        close("alpha cutoff", &[s.alpha_cutoff], &[0.3]);
        assert_eq!(
            s.flags,
            MATERIAL_DOUBLE_SIDED | MATERIAL_UNLIT | ALPHA_MASK << MATERIAL_ALPHA_SHIFT
        );
    }
}

#[test]
fn every_parameter_reads_its_channel_with_generated_tangents() {
    // The image upright on the square: MikkTSpace's tangent is +x, and the bitangent points
    // up the image (+y), the normal map's +Y.
    let plane = full_material();
    let results = evaluate("surface-mikk", &plane, false);
    check_all(&plane, &results, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
}

#[test]
fn mirrored_uvs_flip_the_generated_tangent() {
    // Mirrored left-right: the tangent (+u) is -x; the image's up is still +y.
    let mut plane = full_material();
    plane.uv0 = [[1.0, 1.0], [0.0, 1.0], [1.0, 0.0]];
    let results = evaluate("surface-mikk-mirrored", &plane, false);
    check_all(&plane, &results, [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
}

#[test]
fn a_tangent_attribute_sets_the_frame_and_its_handedness() {
    // TANGENT (1, 0, 0, -1): bitangent = cross(n, t) * w = -y.
    let mut plane = full_material();
    plane.tangent = Some([1.0, 0.0, 0.0, -1.0]);
    let results = evaluate("surface-tangent", &plane, false);
    check_all(&plane, &results, [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
    // Under a mirroring node (x scaled by -1) the frame is mirrored with the geometry: the
    // tangent becomes -x, the bitangent stays -y.
    plane.node = json!({"scale": [-1.0, 1.0, 1.0]});
    let results = evaluate("surface-tangent-mirrored", &plane, true);
    check_all(&plane, &results, [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
}

#[test]
fn factors_alone_without_textures_or_attributes() {
    // No UVs, colours or textures: the factors come through unchanged, the normal is the
    // vertex normal, and the defaults of absent extensions apply.
    let dir = common::temp_dir("surface-factors");
    let path = crate::closed_forms::write_quad(&dir, false, json!({}));
    let prepared = PreparedScene::load(&path).unwrap();
    let context = common::gpu();
    let gpu_scene = prepared.upload(&context).unwrap();
    let results =
        bounce::harness::evaluate_surfaces(&context, &gpu_scene, &[(0, 0.25, 0.5)]).unwrap();
    let (s, e) = results[0];
    close("base colour", &s.base_color, &[0.5, 0.5, 0.5]);
    close("emission", &s.emission, &[2.0, 3.0, 4.0]);
    close("emission_at", &e, &[2.0, 3.0, 4.0]);
    close("normal", &s.normal, &[0.0, 0.0, 1.0]);
    close(
        "metallic, roughness",
        &[s.metallic, s.roughness],
        &[1.0, 1.0],
    );
    close("ior, specular", &[s.ior, s.specular], &[1.5, 1.0]);
    assert_eq!(s.attenuation_distance, f32::MAX);
    assert_eq!((s.alpha, s.transmission, s.clearcoat), (1.0, 0.0, 0.0));
    assert_eq!(s.anisotropy, 0.0);
    assert_eq!(s.diffuse_transmission, 0.0);
    // No film, and without a thickness texture the maximum's default.
    assert_eq!(
        (s.iridescence, s.iridescence_ior, s.iridescence_thickness),
        (0.0, 1.3, 400.0)
    );
    close(
        "diffuse transmission colour",
        &s.diffuse_transmission_color,
        &[1.0, 1.0, 1.0],
    );
    assert_eq!(s.flags, 0);
}
