//! Scenes whose image is known exactly: an emissive quad seen from its front and its back
//! (emission is one-sided by winding, also under a mirroring node transform), through an
//! orthographic camera at two distances, and out of focus through a thin lens; the automatic
//! camera framing a scene that has none, and a 4K render whose film spans many bands.

use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::render::{self, PreparedScene, RenderSettings};
use serde_json::json;

use crate::common;

/// A unit quad in the z = 0 plane, counter-clockwise seen from +z, emitting (2, 3, 4), seen by
/// a camera on the +z axis; `node` is merged into the quad's node (e.g. a scale).
fn emissive_quad(test: &str, flip_winding: bool, node: serde_json::Value) -> PreparedScene {
    let dir = common::temp_dir(test);
    PreparedScene::load(&write_quad(&dir, flip_winding, node)).unwrap()
}

/// Writes the quad scene of `emissive_quad` into `dir`; returns its path.
pub fn write_quad(
    dir: &std::path::Path,
    flip_winding: bool,
    node: serde_json::Value,
) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let positions = common::z_square(&mut doc, 1.0, 0.0, true);
    let winding = if flip_winding {
        [0, 2, 1, 0, 3, 2]
    } else {
        [0, 1, 2, 0, 2, 3]
    };
    let indices = doc.indices(&winding, UNSIGNED_SHORT);
    let mut quad_node = json!({"mesh": 0, "name": "quad"});
    if let (Some(target), Some(extra)) = (quad_node.as_object_mut(), node.as_object()) {
        target.extend(extra.clone());
    }
    let rest = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [quad_node, {"camera": 0, "translation": [0.0, 0.0, 3.0]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"name": "quad", "primitives": [{"attributes": {"POSITION": positions}, "indices": indices, "material": 0}]}],
        "materials": [{
            "name": "light",
            "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0]},
            "emissiveFactor": [0.5, 0.75, 1.0],
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}
        }]
    });
    write_value(dir, "quad", &doc, &rest, Container::ExternalBin)
}

/// The centre pixel of a 9x9 render with no bounces (only emission seen directly).
fn centre(prepared: &PreparedScene) -> [f32; 4] {
    let settings = RenderSettings {
        width: Some(9),
        height: Some(9),
        spp: 4,
        max_bounces: 0,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, prepared, &settings, &mut render::Quiet).unwrap();
    image.get(4, 4)
}

#[test]
fn emission_comes_from_the_front_face_only() {
    let front = centre(&emissive_quad("quad-front", false, json!({})));
    assert_eq!(&front[..3], &[2.0, 3.0, 4.0], "front face");
    let back = centre(&emissive_quad("quad-back", true, json!({})));
    assert_eq!(&back[..3], &[0.0, 0.0, 0.0], "back face");
}

#[test]
fn a_mirroring_transform_keeps_the_front_face() {
    // Scale -1 in x mirrors the quad onto itself, reversing the winding of the transformed
    // vertices: the importer must swap it back so the same side still emits.
    let front = centre(&emissive_quad(
        "quad-mirror",
        false,
        json!({"scale": [-1.0, 1.0, 1.0]}),
    ));
    assert_eq!(&front[..3], &[2.0, 3.0, 4.0]);
    let back = centre(&emissive_quad(
        "quad-mirror-back",
        true,
        json!({"scale": [-1.0, 1.0, 1.0]}),
    ));
    assert_eq!(&back[..3], &[0.0, 0.0, 0.0]);
}

/// A 16x16 render of the emissive quad (2x2, emitting (2, 3, 4)) seen from `distance` along +z
/// through `camera` (a glTF camera object), emission only.
fn quad_through(test: &str, camera: serde_json::Value, distance: f32) -> bounce::output::Image {
    let dir = common::temp_dir(test);
    let path = write_quad(&dir, false, json!({}));
    let mut gltf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    gltf["cameras"] = json!([camera]);
    gltf["nodes"][1]["translation"] = json!([0.0, 0.0, distance]);
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    let prepared = PreparedScene::load(&path).unwrap();
    let settings = RenderSettings {
        width: Some(16),
        height: Some(16),
        spp: 16,
        max_bounces: 0,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

#[test]
fn an_orthographic_image_of_a_plane_does_not_change_with_distance() {
    // A view rectangle of 2.5 x 2.5 over 16 pixels: pixel i spans x in
    // [-1.25 + i / 6.4, -1.25 + (i + 1) / 6.4], so pixels 2..=13 lie wholly on the quad
    // ([-1, 1]), pixels 0 and 15 wholly off it, and 1 and 14 cross its edge with 0.4 of
    // their width on it.
    let ortho = json!({"type": "orthographic",
                       "orthographic": {"xmag": 1.25, "ymag": 1.25, "znear": 0.01, "zfar": 100.0}});
    let near = quad_through("ortho-near", ortho.clone(), 3.0);
    let far = quad_through("ortho-far", ortho, 30.0);
    for y in 0..16 {
        for x in 0..16 {
            let p = near.get(x, y);
            let inside = |i: u32| (2..=13).contains(&i);
            let outside = |i: u32| i == 0 || i == 15;
            if inside(x) && inside(y) {
                assert_eq!(&p[..3], &[2.0, 3.0, 4.0], "pixel ({x}, {y}) is on the quad");
            } else if outside(x) || outside(y) {
                assert_eq!(&p[..3], &[0.0; 3], "pixel ({x}, {y}) is off the quad");
            } else {
                // A pixel the edge crosses: 0.4 of it lies on the quad across that edge (0.16
                // at a corner), estimated from 16 stratified samples.
                let fraction = |i: u32| if inside(i) { 1.0 } else { 0.4 };
                let expected = fraction(x) * fraction(y);
                let covered = p[0] / 2.0;
                assert!(
                    (covered - expected).abs() <= 0.15,
                    "pixel ({x}, {y}) is {covered} covered, not {expected}"
                );
            }
            assert_eq!(p, far.get(x, y), "pixel ({x}, {y}) moved with the distance");
        }
    }
    // Through a perspective camera the same move shrinks the quad: the test can tell.
    let persp = json!({"type": "perspective",
                       "perspective": {"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.01}});
    let near = quad_through("persp-near", persp.clone(), 3.0);
    let far = quad_through("persp-far", persp, 30.0);
    assert_ne!(near.pixels, far.pixels);
}

/// A 64x16 image of the emissive quad stretched into the half-plane x > 0 (x in [0, 10],
/// y in [-10, 10]), seen head on from 2 units through a thin lens of radius `aperture` focused
/// at `focus`; the image spans x in [-0.3, 0.3] on the quad's plane. Returns the coverage of
/// each column (emission 2 in red, averaged over the rows).
fn edge_through_lens(test: &str, aperture: f32, focus: f32) -> Vec<f64> {
    let dir = common::temp_dir(test);
    let path = write_quad(
        &dir,
        false,
        json!({"translation": [5.0, 0.0, 0.0], "scale": [5.0, 10.0, 1.0]}),
    );
    let prepared = PreparedScene::load(&path).unwrap();
    let (width, height) = (64u32, 16u32);
    let settings = RenderSettings {
        width: Some(width),
        height: Some(height),
        spp: 64,
        max_bounces: 0,
        camera_overrides: render::CameraOverrides {
            look: Some(render::LookAt {
                from: glam::Vec3::new(0.0, 0.0, 2.0),
                at: glam::Vec3::ZERO,
                up: glam::Vec3::Y,
            }),
            // Half the image height at the quad is 2 * tan(yfov / 2) = 0.075, so its half
            // width (aspect 4) is 0.3.
            yfov: Some(2.0 * 0.0375f32.atan()),
            aperture,
            focus_distance: Some(focus),
        },
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    (0..width)
        .map(|x| {
            (0..height)
                .map(|y| f64::from(image.get(x, y)[0]) / 2.0)
                .sum::<f64>()
                / f64::from(height)
        })
        .collect()
}

/// The fraction of a disk of unit radius centred at `s` that lies in x > 0.
fn disk_edge_fraction(s: f64) -> f64 {
    let s = s.clamp(-1.0, 1.0);
    0.5 + (s * (1.0 - s * s).sqrt() + s.asin()) / std::f64::consts::PI
}

#[test]
fn a_thin_lens_blurs_a_point_into_its_circle_of_confusion() {
    // Rays from a lens of radius A through the point of the plane of focus (distance f) meet
    // a plane at distance d in a uniform disk of radius R = A |f - d| / f around where the
    // pinhole ray meets it: each column sees that fraction of its disk on the emitting side.
    let (aperture, focus, depth) = (0.1f64, 1.0f64, 2.0f64);
    let radius = aperture * (focus - depth).abs() / focus;
    let columns = edge_through_lens("lens-blur", aperture as f32, focus as f32);
    let dx = 0.6 / columns.len() as f64;
    let centre = |i: usize| -0.3 + (i as f64 + 0.5) * dx;
    for (i, covered) in columns.iter().enumerate() {
        // The column's mean over its width (the pixel filter), by the midpoint rule.
        let expected = (0..100)
            .map(|k| {
                disk_edge_fraction((centre(i) + ((k as f64 + 0.5) / 100.0 - 0.5) * dx) / radius)
            })
            .sum::<f64>()
            / 100.0;
        assert!(
            (covered - expected).abs() < 0.06,
            "column {i} at x = {:.4}: {covered:.3} covered, the circle of confusion gives {expected:.3}",
            centre(i)
        );
    }
    // The blur's width from the whole image: the edge's line spread has variance R^2 / 4 for
    // a disk, plus dx^2 / 12 from the pixel filter, and that variance is the integral of
    // 2 |x| times the shortfall from a sharp step.
    let blur_radius = |columns: &[f64]| {
        let m2: f64 = columns
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let x = centre(i);
                2.0 * x.abs() * if x > 0.0 { 1.0 - v } else { v } * dx
            })
            .sum();
        (4.0 * (m2 - dx * dx / 12.0)).max(0.0).sqrt()
    };
    let measured = blur_radius(&columns);
    assert!(
        (measured / radius - 1.0).abs() < 0.05,
        "circle of confusion of radius {measured:.4}, expected {radius:.4}"
    );
    // Focused on the plane, the same lens leaves the edge sharp.
    let sharp = edge_through_lens("lens-sharp", aperture as f32, depth as f32);
    assert!(
        blur_radius(&sharp) < 0.1 * radius,
        "{}",
        blur_radius(&sharp)
    );
}

#[test]
fn a_scene_without_a_camera_is_framed() {
    let text = std::fs::read_to_string(common::scene_path("furnace.gltf")).unwrap();
    let mut gltf: serde_json::Value = serde_json::from_str(&text).unwrap();
    for node in gltf["nodes"].as_array_mut().unwrap() {
        node.as_object_mut().unwrap().remove("camera");
    }
    gltf.as_object_mut().unwrap().remove("cameras");
    gltf["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.5, 0.5, 0.5, 1.0]);
    let dir = common::temp_dir("auto-camera");
    let path = dir.join("furnace.gltf");
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    let prepared = PreparedScene::load(&path).unwrap();
    assert!(prepared.scene.cameras.is_empty());
    let settings = RenderSettings {
        width: Some(32),
        spp: 4,
        background: [1.0; 3],
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    // 16:9 without a camera aspect ratio; the sphere in the middle, background at the corners.
    assert_eq!((image.width, image.height), (32, 18));
    assert_eq!(image.get(16, 9)[0], 0.5, "centre");
    assert_eq!(image.get(0, 0)[0], 1.0, "corner");
    // The sphere fits: the middle row's ends still see the background.
    assert_eq!(image.get(0, 9)[0], 1.0);
    assert_eq!(image.get(31, 9)[0], 1.0);
}

#[test]
fn the_loop_probe_finds_the_loop_limit_of_old_lavapipe() {
    // llvmpipe in Mesa 22.3 stops an invocation's loops after 65,535 iterations in all; the
    // Mesa 25 one does not. On the first the trace kernel must take one path per invocation
    // (the 4K film test below fails otherwise), on the second it may take many.
    let context = common::gpu();
    let info = context.info();
    let expected = match info.mesa_version() {
        Some(version) if info.name.starts_with("llvmpipe") && version < (23, 0) => false,
        Some(version) if info.name.starts_with("llvmpipe") && version >= (25, 0) => true,
        _ => {
            println!("skipped: no measured expectation for {}", info.describe());
            return;
        }
    };
    assert_eq!(render::runs_long_loops(&context).unwrap(), expected);
}

#[test]
fn a_4k_film_is_complete_across_bands() {
    // A white sphere in a white furnace is 1 everywhere, so any band the dispatch loop
    // missed or misplaced shows up as a pixel that is not exactly 1.
    let prepared = PreparedScene::load(&common::scene_path("furnace.gltf")).unwrap();
    let settings = RenderSettings {
        width: Some(3840),
        height: Some(2160),
        spp: 1,
        max_bounces: 1,
        background: [1.0; 3],
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let bands = render::plan_bands(3840, 2160, context.info());
    assert!(
        bands.len() > 1,
        "4K should need several bands, got {bands:?}"
    );
    let (image, stats) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    // Nothing has measured the device before the first sample, so each band's first sample
    // is cut into parts, each its own submission.
    assert!(
        stats.dispatches as usize > bands.len(),
        "{} dispatches for {} bands",
        stats.dispatches,
        bands.len()
    );
    assert_eq!(stats.batches, stats.dispatches);
    let wrong: Vec<(usize, [f32; 4])> = image
        .pixels
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, p)| p[..3] != [1.0, 1.0, 1.0])
        .collect();
    assert!(
        wrong.is_empty(),
        "pixels (index, value) that are not 1: {wrong:?}"
    );
}
