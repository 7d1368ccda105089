//! Animation poses, skins and morph targets on small generated files, each checked against
//! positions worked out by hand from the glTF 2.0 formulas (§3.7.2.2, §3.7.3, §3.11).

use glam::{Mat4, Quat, Vec3};
use serde_json::json;

use super::fixture::{self, Container, Doc, UNSIGNED_BYTE};
use crate::scene::{load_with_options, AnimationChoice, LoadOptions, Scene};

fn load_posed(path: &std::path::Path, animation: Option<(&str, f32)>) -> Result<Scene, String> {
    let options = LoadOptions {
        animation: animation.map(|(name, time)| AnimationChoice {
            animation: Some(name.to_string()),
            time,
        }),
        ..LoadOptions::default()
    };
    load_with_options(path, &options).map_err(|e| fixture::message(&e))
}

/// Every triangle corner of the scene, in emission order.
fn corners(scene: &Scene) -> Vec<Vec3> {
    scene.positions.iter().flatten().copied().collect()
}

fn assert_near(got: &[Vec3], expected: &[Vec3]) {
    assert_eq!(got.len(), expected.len(), "{got:?} vs {expected:?}");
    for (g, e) in got.iter().zip(expected) {
        assert!((*g - *e).length() < 1e-5, "{got:?} vs {expected:?}");
    }
}

const TRIANGLE: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

/// A triangle on node 0, child of node 1 (translated to z = 5), with two animations:
/// "Slide" (translation LINEAR (0,0,0) -> (2,0,0) over 1 s, rotation STEP to 90° about z at
/// 0.5 s) and "Grow" (scale CUBICSPLINE 1 -> 3 over 1 s, zero tangents).
fn node_animation_file(dir: &std::path::Path) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let times = doc.floats(&[[0.0f32], [1.0]], true);
    let step_times = doc.floats(&[[0.0f32], [0.5]], true);
    let slide = doc.floats(&[[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0]], false);
    let turn = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2).to_array();
    let rotations = doc.floats(&[[0.0f32, 0.0, 0.0, 1.0], turn], false);
    let zero = [0.0f32; 3];
    let grow = doc.floats(&[zero, [1.0; 3], zero, zero, [3.0; 3], zero], false);
    let rest = json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": position}}]}],
        "nodes": [{"mesh": 0}, {"children": [0], "translation": [0.0, 0.0, 5.0]}],
        "scenes": [{"nodes": [1]}],
        "animations": [
            {"name": "Slide",
             "samplers": [{"input": times, "output": slide},
                          {"input": step_times, "output": rotations, "interpolation": "STEP"}],
             "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}},
                          {"sampler": 1, "target": {"node": 0, "path": "rotation"}}]},
            {"name": "Grow",
             "samplers": [{"input": times, "output": grow, "interpolation": "CUBICSPLINE"}],
             "channels": [{"sampler": 0, "target": {"node": 0, "path": "scale"}}]}
        ]
    });
    fixture::write_value(dir, "animated", &doc, &rest, Container::Glb)
}

#[test]
fn node_animations_pose_the_hierarchy_at_the_time_asked() {
    let dir = fixture::temp_dir("animation-nodes");
    let path = node_animation_file(&dir);
    let lift = Vec3::new(0.0, 0.0, 5.0);
    let rest = load_posed(&path, None).unwrap();
    assert_near(&corners(&rest), &TRIANGLE.map(|v| v + lift));
    assert_eq!(rest.chosen_animation, None);
    let names: Vec<(&str, f32)> = rest
        .animations
        .iter()
        .map(|a| (a.name.as_str(), a.end))
        .collect();
    assert_eq!(names, [("Slide", 1.0), ("Grow", 1.0)]);

    // Before the step: translated a quarter of the way, not turned.
    let early = load_posed(&path, Some(("Slide", 0.25))).unwrap();
    let shift = Vec3::new(0.5, 0.0, 0.0) + lift;
    assert_near(&corners(&early), &TRIANGLE.map(|v| v + shift));
    // After it: three quarters of the way, turned 90° about z: x -> y, y -> -x.
    let late = load_posed(&path, Some(("Slide", 0.75))).unwrap();
    let shift = Vec3::new(1.5, 0.0, 0.0) + lift;
    let turned = [Vec3::ZERO, Vec3::Y, Vec3::NEG_X].map(|v| v + shift);
    assert_near(&corners(&late), &turned);
    assert_eq!(late.chosen_animation, Some(("Slide".to_string(), 0.75)));
    // Outside the keys the end values hold.
    let after = load_posed(&path, Some(("Slide", 9.0))).unwrap();
    let shift = Vec3::new(2.0, 0.0, 0.0) + lift;
    assert_near(
        &corners(&after),
        &[Vec3::ZERO, Vec3::Y, Vec3::NEG_X].map(|v| v + shift),
    );

    // Halfway along a cubic with zero tangents: h00 = h01 = 1/2, so the scale is 2. By index.
    let grown = load_posed(&path, Some(("1", 0.5))).unwrap();
    assert_near(&corners(&grown), &TRIANGLE.map(|v| 2.0 * v + lift));
    assert_eq!(grown.chosen_animation, Some(("Grow".to_string(), 0.5)));
}

#[test]
fn an_unknown_animation_is_an_error_listing_them() {
    let dir = fixture::temp_dir("animation-unknown");
    let path = node_animation_file(&dir);
    let error = load_posed(&path, Some(("Run", 0.0))).unwrap_err();
    assert!(error.contains("animated.glb"), "{error}");
    assert!(
        error.contains(r#"has no animation "Run"; it has: 0 "Slide", 1 "Grow""#),
        "{error}"
    );
    // A time that is not a number (a hand-edited checkpoint, say) is refused, not sampled.
    let error = load_posed(&path, Some(("Slide", f32::NAN))).unwrap_err();
    assert!(
        error.contains("Slide: cannot be posed at t = NaN"),
        "{error}"
    );
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let still = json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": position}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]
    });
    let path = fixture::write_value(&dir, "still", &doc, &still, Container::Glb);
    let error = load_posed(&path, Some(("0", 1.0))).unwrap_err();
    assert!(error.contains("has no animations"), "{error}");
}

/// Columns of a vertical strip of width 1 from y = 0 to y = 2: vertices at y = 0 follow joint
/// 0, at y = 2 joint 1, at y = 1 both equally. Joint 0 (node 1) sits at z = 3, joint 1
/// (node 2, its child) one unit up; "Bend" turns joint 1 by 90° about z over 1 s. The
/// skinned node 0 is translated far away, which skinning must ignore.
/// With `split_sets`, the middle row's second influence comes from JOINTS_1/WEIGHTS_1
/// instead, which must skin the same.
fn skinned_file(dir: &std::path::Path, joint_of_top: u8, split_sets: bool) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let vertices: Vec<Vec3> = [0.0, 1.0, 2.0]
        .into_iter()
        .flat_map(|y| [Vec3::new(-0.5, y, 0.0), Vec3::new(0.5, y, 0.0)])
        .collect();
    let position = doc.floats(
        &vertices.iter().map(|v| v.to_array()).collect::<Vec<_>>(),
        true,
    );
    let indices = doc.indices(
        &[0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4],
        fixture::UNSIGNED_SHORT,
    );
    let joint_bytes: Vec<u8> = [[0, 0, 0, 0], [0, 1, 0, 0], [joint_of_top, 0, 0, 0]]
        .iter()
        .flat_map(|j| [*j, *j])
        .flatten()
        .collect();
    let view = doc.view(&joint_bytes, None);
    let joints = doc.accessor(format!(
        r#"{{"bufferView":{view},"componentType":{UNSIGNED_BYTE},"count":6,"type":"VEC4"}}"#
    ));
    let middle = if split_sets {
        [0.5f32, 0.0, 0.0, 0.0]
    } else {
        [0.5, 0.5, 0.0, 0.0]
    };
    let weight_rows = [[1.0f32, 0.0, 0.0, 0.0], middle, [1.0, 0.0, 0.0, 0.0]];
    let weights = doc.floats(
        &weight_rows
            .iter()
            .flat_map(|w| [*w, *w])
            .collect::<Vec<_>>(),
        false,
    );
    // Set 1: joint 1 at weight 0.5 for the middle row, nothing elsewhere.
    let set_1 = split_sets.then(|| {
        let view = doc.view(&[[1u8, 0, 0, 0]; 6].concat(), None);
        let joints = doc.accessor(format!(
            r#"{{"bufferView":{view},"componentType":{UNSIGNED_BYTE},"count":6,"type":"VEC4"}}"#
        ));
        let rows = [
            [0.0f32; 4],
            [0.0; 4],
            [0.5, 0.0, 0.0, 0.0],
            [0.5, 0.0, 0.0, 0.0],
            [0.0; 4],
            [0.0; 4],
        ];
        (joints, doc.floats(&rows, false))
    });
    let bind = [
        Mat4::from_translation(Vec3::new(0.0, 0.0, 3.0)),
        Mat4::from_translation(Vec3::new(0.0, 1.0, 3.0)),
    ];
    let matrices: Vec<u8> = bind
        .iter()
        .flat_map(|m| m.inverse().to_cols_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    let view = doc.view(&matrices, None);
    let inverse_bind = doc.accessor(format!(
        r#"{{"bufferView":{view},"componentType":5126,"count":2,"type":"MAT4"}}"#
    ));
    let times = doc.floats(&[[0.0f32], [1.0]], true);
    let turn = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2).to_array();
    let rotations = doc.floats(&[[0.0f32, 0.0, 0.0, 1.0], turn], false);
    let mut rest = json!({
        "meshes": [{"primitives": [{"attributes": {
            "POSITION": position, "JOINTS_0": joints, "WEIGHTS_0": weights}, "indices": indices}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": inverse_bind}],
        "nodes": [
            {"mesh": 0, "skin": 0, "translation": [100.0, 0.0, 0.0]},
            {"children": [2], "translation": [0.0, 0.0, 3.0]},
            {"translation": [0.0, 1.0, 0.0]}
        ],
        "scenes": [{"nodes": [0, 1]}],
        "animations": [{"name": "Bend",
            "samplers": [{"input": times, "output": rotations}],
            "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}}]}]
    });
    if let Some((joints_1, weights_1)) = set_1 {
        let attributes = &mut rest["meshes"][0]["primitives"][0]["attributes"];
        attributes["JOINTS_1"] = json!(joints_1);
        attributes["WEIGHTS_1"] = json!(weights_1);
    }
    fixture::write_value(dir, "skinned", &doc, &rest, Container::Glb)
}

/// The distinct corner positions, sorted, for comparing vertex sets.
fn vertex_set(scene: &Scene) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::new();
    for p in corners(scene) {
        if !out.iter().any(|q| (*q - p).length() < 1e-5) {
            out.push(p);
        }
    }
    out.sort_by(|a, b| (a.y, a.x).partial_cmp(&(b.y, b.x)).unwrap());
    out
}

#[test]
fn skins_blend_their_joints_and_ignore_the_skinned_nodes_transform() {
    let dir = fixture::temp_dir("animation-skin");
    let path = skinned_file(&dir, 1, false);
    // At rest each joint's matrix is the identity (its world times its inverse bind), so the
    // mesh lies where it was bound, not 100 units along x where its node is.
    let rest = load_posed(&path, None).unwrap();
    assert!(rest.warnings.is_empty(), "{:?}", rest.warnings);
    let bound: Vec<Vec3> = [0.0, 1.0, 2.0]
        .into_iter()
        .flat_map(|y| [Vec3::new(-0.5, y, 0.0), Vec3::new(0.5, y, 0.0)])
        .collect();
    assert_near(&vertex_set(&rest), &bound);
    // Bent: joint 1 turns the top about (0, 1): (±0.5, 2) -> (-1, 1 ± 0.5). The middle row
    // averages its unmoved and its turned place: (0.5, 1) -> ((0.5, 1) + (0, 1.5)) / 2.
    let bent = load_posed(&path, Some(("Bend", 1.0))).unwrap();
    let expected = vec![
        Vec3::new(-0.5, 0.0, 0.0),
        Vec3::new(0.5, 0.0, 0.0),
        Vec3::new(-0.25, 0.75, 0.0),
        Vec3::new(0.25, 1.25, 0.0),
        Vec3::new(-1.0, 0.5, 0.0),
        Vec3::new(-1.0, 1.5, 0.0),
    ];
    let mut expected = expected;
    expected.sort_by(|a, b| (a.y, a.x).partial_cmp(&(b.y, b.x)).unwrap());
    assert_near(&vertex_set(&bent), &expected);
    // The middle row's second influence moved to JOINTS_1/WEIGHTS_1: the same skin.
    let split = fixture::temp_dir("animation-skin-split");
    let split = load_posed(&skinned_file(&split, 1, true), Some(("Bend", 1.0))).unwrap();
    assert_near(&vertex_set(&split), &expected);
    // Triangles still face +z, and their shading normals (face normals here) agree.
    for (t, n) in bent.positions.iter().zip(&bent.normals) {
        let face = (t[1] - t[0]).cross(t[2] - t[0]);
        assert!(face.z > 0.0 && n[0].z > 0.99, "{t:?} {n:?}");
    }
}

#[test]
fn a_joint_index_beyond_the_skin_is_an_error_naming_the_primitive() {
    let dir = fixture::temp_dir("animation-bad-joint");
    let path = skinned_file(&dir, 7, false);
    let error = load_posed(&path, None).unwrap_err();
    assert!(error.contains("mesh 0 primitive 0"), "{error}");
    assert!(
        error.contains("names joint 7, but the skin has 2"),
        "{error}"
    );
}

/// One triangle with two morph targets: target 0 lifts every vertex by 1 in z, target 1
/// moves vertex 0 by 1 in x. The mesh's default weights are (0.5, 0); node 0 uses them,
/// node 1 (at y = 10) has its own (0, 1); "Morph" animates node 0's weights from (0, 0) to
/// (1, 1) over 1 s.
fn morph_file(dir: &std::path::Path) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let lift = doc.floats(&[[0.0f32, 0.0, 1.0]; 3], true);
    let nudge = doc.floats(&[[1.0f32, 0.0, 0.0], [0.0; 3], [0.0; 3]], true);
    let times = doc.floats(&[[0.0f32], [1.0]], true);
    let weights = doc.floats(&[[0.0f32], [0.0], [1.0], [1.0]], false);
    let rest = json!({
        "meshes": [{"weights": [0.5, 0.0], "primitives": [{
            "attributes": {"POSITION": position},
            "targets": [{"POSITION": lift}, {"POSITION": nudge}]}]}],
        "nodes": [{"mesh": 0}, {"mesh": 0, "weights": [0.0, 1.0], "translation": [0.0, 10.0, 0.0]}],
        "scenes": [{"nodes": [0, 1]}],
        "animations": [{"name": "Morph",
            "samplers": [{"input": times, "output": weights}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}]
    });
    fixture::write_value(dir, "morph", &doc, &rest, Container::Glb)
}

#[test]
fn morph_targets_add_weighted_displacements_from_the_pose_node_or_mesh() {
    let dir = fixture::temp_dir("animation-morph");
    let path = morph_file(&dir);
    let up = Vec3::new(0.0, 10.0, 0.0);
    let rest = load_posed(&path, None).unwrap();
    assert!(rest.warnings.is_empty(), "{:?}", rest.warnings);
    let mut expected: Vec<Vec3> = TRIANGLE.map(|v| v + 0.5 * Vec3::Z).to_vec();
    expected.extend([Vec3::X + up, Vec3::X + up, Vec3::Y + up]);
    assert_near(&corners(&rest), &expected);
    // The pose overrides node 0's weights only: (0.5, 0.5) at t = 0.5.
    let posed = load_posed(&path, Some(("Morph", 0.5))).unwrap();
    let mut expected: Vec<Vec3> = TRIANGLE.map(|v| v + 0.5 * Vec3::Z).to_vec();
    expected[0].x += 0.5;
    expected.extend([Vec3::X + up, Vec3::X + up, Vec3::Y + up]);
    assert_near(&corners(&posed), &expected);
}

/// KHR_animation_pointer channels name no node, which the JSON schema bounce reads refuses:
/// they are dropped with a warning, and the animation's node channels still pose the scene.
#[test]
fn pointer_channels_are_ignored_with_a_warning_and_node_channels_still_apply() {
    let dir = fixture::temp_dir("animation-pointer");
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let times = doc.floats(&[[0.0f32], [1.0]], true);
    let slide = doc.floats(&[[0.0f32, 0.0, 0.0], [2.0, 0.0, 0.0]], false);
    let rest = json!({
        "extensionsUsed": ["KHR_animation_pointer"],
        "meshes": [{"primitives": [{"attributes": {"POSITION": position}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "animations": [{"name": "Slide",
            "samplers": [{"input": times, "output": slide}],
            "channels": [
                {"sampler": 0, "target": {"path": "pointer",
                    "extensions": {"KHR_animation_pointer": {"pointer": "/nodes/0/translation"}}}},
                {"sampler": 0, "target": {"node": 0, "path": "translation"}}
            ]}]
    });
    let path = fixture::write_value(&dir, "pointer", &doc, &rest, Container::Glb);
    let scene = load_posed(&path, Some(("Slide", 0.5))).unwrap();
    assert_near(&corners(&scene), &TRIANGLE.map(|v| v + Vec3::X));
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("ignoring 1 animation channel(s) that target no node")),
        "{:?}",
        scene.warnings
    );
}

/// Cameras and punctual lights ride the animated hierarchy like meshes: a parent node slid
/// by "Slide" carries a camera node and a point light node with it.
#[test]
fn animated_parents_carry_cameras_and_lights() {
    let dir = fixture::temp_dir("animation-camera");
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let times = doc.floats(&[[0.0f32], [1.0]], true);
    let slide = doc.floats(&[[0.0f32, 0.0, 0.0], [0.0, 4.0, 0.0]], false);
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 1.0}]}},
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": position}}]}],
        "nodes": [
            {"mesh": 0},
            {"children": [2, 3]},
            {"camera": 0, "translation": [0.0, 0.0, 5.0]},
            {"translation": [1.0, 0.0, 0.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}
        ],
        "scenes": [{"nodes": [0, 1]}],
        "animations": [{"name": "Slide",
            "samplers": [{"input": times, "output": slide}],
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]}]
    });
    let path = fixture::write_value(&dir, "rig", &doc, &rest, Container::Glb);
    let still = load_posed(&path, None).unwrap();
    let moved = load_posed(&path, Some(("Slide", 0.25))).unwrap();
    let camera_at = |s: &Scene| s.cameras[0].world_from_camera.w_axis.truncate();
    assert_eq!(camera_at(&still), Vec3::new(0.0, 0.0, 5.0));
    assert_eq!(camera_at(&moved), Vec3::new(0.0, 1.0, 5.0));
    assert_eq!(still.lights[0].position, Vec3::X);
    assert_eq!(moved.lights[0].position, Vec3::new(1.0, 1.0, 0.0));
    // The mesh's node is not under the animated one.
    assert_near(&corners(&moved), &TRIANGLE);
}

/// Morph targets move normals too (then renormalised): a NORMAL displacement of (1, 0, -1)
/// at weight 1 turns +z normals to +x.
#[test]
fn morph_targets_displace_normals() {
    let dir = fixture::temp_dir("animation-morph-normals");
    let mut doc = Doc::default();
    let position = doc.floats(&TRIANGLE.map(|v| v.to_array()), true);
    let normal = doc.floats(&[[0.0f32, 0.0, 1.0]; 3], false);
    let turn = doc.floats(&[[1.0f32, 0.0, -1.0]; 3], true);
    let rest = json!({
        "meshes": [{"weights": [1.0], "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal},
            "targets": [{"NORMAL": turn}]}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}]
    });
    let path = fixture::write_value(&dir, "morph-normals", &doc, &rest, Container::Glb);
    let scene = load_posed(&path, None).unwrap();
    for n in scene.normals.iter().flatten() {
        assert!((*n - Vec3::X).length() < 1e-6, "{n}");
    }
}

/// Tangents generated for a normal map (the primitive has no TANGENT) are made again on the
/// morphed surface: a target that folds a quad from the xy into the xz plane, with u running
/// along y, turns the tangent from +y (now the normal's direction) to +z.
#[test]
fn generated_tangents_follow_the_morphed_surface() {
    let dir = fixture::temp_dir("animation-morph-tangents");
    let mut doc = Doc::default();
    let quad = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    let position = doc.floats(&quad.map(|v| v.to_array()), true);
    let normal = doc.floats(&[[0.0f32, 0.0, 1.0]; 4], false);
    let uv = doc.floats(&quad.map(|v| [v.y, v.x]), false);
    let fold = doc.floats(&quad.map(|v| [0.0, -v.y, v.y]), true);
    let turn = doc.floats(&[[0.0f32, -1.0, -1.0]; 4], false);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_BYTE);
    let picture = image::RgbaImage::from_raw(1, 1, vec![128, 128, 255, 255]).unwrap();
    let mut png = std::io::Cursor::new(Vec::new());
    picture.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let png = format!(
        "data:image/png;base64,{}",
        fixture::base64(&png.into_inner())
    );
    let rest = json!({
        "meshes": [{"weights": [1.0], "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv},
            "indices": indices, "material": 0,
            "targets": [{"POSITION": fold, "NORMAL": turn}]}]}],
        "materials": [{"normalTexture": {"index": 0}}],
        "textures": [{"source": 0}],
        "images": [{"uri": png}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}]
    });
    let path = fixture::write_value(&dir, "fold", &doc, &rest, Container::Glb);
    let scene = load_posed(&path, None).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let tangents = scene.attributes.tangents.as_ref().unwrap();
    for (t, n) in tangents
        .iter()
        .flatten()
        .zip(scene.normals.iter().flatten())
    {
        assert!((*n - Vec3::NEG_Y).length() < 1e-6, "{n}");
        assert!(t.truncate().z.abs() > 0.999, "tangent {t} on normal {n}");
    }
}
