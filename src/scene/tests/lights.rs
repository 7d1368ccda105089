//! KHR_lights_punctual import: defaults, explicit values, world placement, names, errors.

use std::f32::consts::FRAC_PI_4;

use glam::Vec3;

use super::fixture::{self, Container, Doc, UNSIGNED_BYTE};
use crate::harness::TempFile;
use crate::scene::{load, LightKind, PunctualLight, Scene, SceneError};

/// A node that references light `light`, with extra JSON members `extra` (",name":... etc.).
fn lamp(light: usize, extra: &str) -> String {
    format!(r#"{{"extensions":{{"KHR_lights_punctual":{{"light":{light}}}}}{extra}}}"#)
}

/// Writes a file with the lights array `lights` (JSON, or no extension at all for `None`), the
/// nodes `nodes` followed by one node holding a cube, and a scene of roots `roots` plus the cube.
fn write(tag: &str, lights: Option<&str>, nodes: &[String], roots: &[usize]) -> TempFile {
    let dir = fixture::temp_dir(tag);
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let cube = nodes.len();
    let mut all: Vec<String> = nodes.to_vec();
    all.push(r#"{"mesh":0}"#.into());
    let roots: Vec<String> = roots
        .iter()
        .chain(std::iter::once(&cube))
        .map(usize::to_string)
        .collect();
    let extension = lights.map_or(String::new(), |l| {
        format!(
            r#""extensionsUsed":["KHR_lights_punctual"],"extensionsRequired":["KHR_lights_punctual"],
               "extensions":{{"KHR_lights_punctual":{{"lights":{l}}}}},"#
        )
    });
    let rest = format!(
        r#"{extension}"meshes":[{{"primitives":[{{{prim}}}]}}],"nodes":[{}],"scenes":[{{"nodes":[{}]}}]"#,
        all.join(","),
        roots.join(",")
    );
    let path = fixture::write(&dir, "lights", &doc, &rest, Container::DataUri);
    dir.holding(path)
}

fn load_ok(path: &std::path::Path) -> Scene {
    load(path).unwrap_or_else(|e| panic!("{e}"))
}

/// One light `light` (JSON object) on one root node with extra members `extra`.
fn single(tag: &str, light: &str, extra: &str) -> Scene {
    load_ok(&write(
        tag,
        Some(&format!("[{light}]")),
        &[lamp(0, extra)],
        &[0],
    ))
}

/// Loads, expects an error, and checks the message names the file and each of `causes`.
fn expect_error(path: &std::path::Path, causes: &[&str]) -> String {
    let msg = match load(path) {
        Ok(_) => panic!("{} loaded but should not", path.display()),
        Err(e) => super::fixture::message(&e),
    };
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(
        msg.contains(&*name),
        "message does not name the file: {msg}"
    );
    for cause in causes {
        assert!(msg.contains(cause), "message lacks '{cause}': {msg}");
    }
    msg
}

#[test]
fn point_light_defaults_and_explicit_values() {
    let scene = single(
        "point-default",
        r#"{"type":"point"}"#,
        r#","translation":[1,2,3]"#,
    );
    // The extension is required and used, yet supported: no warning.
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert_eq!(
        scene.lights,
        vec![PunctualLight {
            name: "light 0".into(),
            kind: LightKind::Point,
            position: Vec3::new(1.0, 2.0, 3.0),
            direction: Vec3::NEG_Z,
            color: Vec3::ONE,
            intensity: 1.0,
            range: None,
        }]
    );
    let scene = single(
        "point-explicit",
        r#"{"type":"point","color":[0.5,0.25,1],"intensity":40,"range":10}"#,
        "",
    );
    let l = &scene.lights[0];
    assert_eq!(l.kind, LightKind::Point);
    assert_eq!(l.color, Vec3::new(0.5, 0.25, 1.0));
    assert_eq!((l.intensity, l.range), (40.0, Some(10.0)));
    assert_eq!(l.position, Vec3::ZERO);
}

#[test]
fn spot_light_defaults_and_explicit_values() {
    let scene = single("spot-default", r#"{"type":"spot","spot":{}}"#, "");
    let l = &scene.lights[0];
    assert_eq!(
        l.kind,
        LightKind::Spot {
            inner_cone: 0.0,
            outer_cone: FRAC_PI_4
        }
    );
    assert_eq!((l.color, l.intensity, l.range), (Vec3::ONE, 1.0, None));
    assert_eq!(l.direction, Vec3::NEG_Z);
    let scene = single(
        "spot-explicit",
        r#"{"type":"spot","color":[1,0.5,0],"intensity":200,"range":5.5,
            "spot":{"innerConeAngle":0.25,"outerConeAngle":1.5707963267948966}}"#,
        r#","translation":[0,4,0]"#,
    );
    let l = &scene.lights[0];
    assert_eq!(
        l.kind,
        LightKind::Spot {
            inner_cone: 0.25,
            outer_cone: std::f32::consts::FRAC_PI_2
        }
    );
    assert_eq!(l.color, Vec3::new(1.0, 0.5, 0.0));
    assert_eq!((l.intensity, l.range), (200.0, Some(5.5)));
    assert_eq!(l.position, Vec3::new(0.0, 4.0, 0.0));
}

#[test]
fn directional_light_defaults_explicit_values_and_ignored_range() {
    let scene = single("dir-default", r#"{"type":"directional"}"#, "");
    let l = &scene.lights[0];
    assert_eq!(l.kind, LightKind::Directional);
    assert_eq!((l.color, l.intensity, l.range), (Vec3::ONE, 1.0, None));
    assert_eq!(l.direction, Vec3::NEG_Z);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    // 180 degrees about X turns -Z into +Z exactly.
    let scene = single(
        "dir-explicit",
        r#"{"type":"directional","name":"Sun","color":[1,0.9,0.8],"intensity":3.5,"range":100}"#,
        r#","name":"SunNode","rotation":[1,0,0,0]"#,
    );
    let l = &scene.lights[0];
    assert_eq!(l.name, "Sun");
    assert_eq!(l.direction, Vec3::Z);
    assert_eq!((l.color, l.intensity), (Vec3::new(1.0, 0.9, 0.8), 3.5));
    // The spec supports range only for point and spot lights.
    assert_eq!(l.range, None);
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    assert!(
        scene.warnings[0].contains("node 'SunNode'") && scene.warnings[0].contains("range"),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn parent_rotation_and_translation_place_the_light_exactly() {
    // Parent: T(10,20,30), R = 120 degrees about (1,1,1), quaternion (1/2,1/2,1/2,1/2): it maps
    // x -> y, y -> z, z -> x, and every matrix entry is exactly 0 or 1 in f32.
    // Child: T(1,2,-2), R = 180 degrees about X, S(1,1,4) (the direction must be normalised).
    let nodes = [
        r#"{"name":"rig","children":[1],"translation":[10,20,30],"rotation":[0.5,0.5,0.5,0.5]}"#
            .to_string(),
        lamp(
            0,
            r#","name":"head","translation":[1,2,-2],"rotation":[1,0,0,0],"scale":[1,1,4]"#,
        ),
    ];
    let path = write(
        "hierarchy",
        Some(r#"[{"type":"spot","spot":{}}]"#),
        &nodes,
        &[0],
    );
    let scene = load_ok(&path);
    let l = &scene.lights[0];
    assert_eq!(l.name, "head");
    // Position: child origin (1,2,-2) = x + 2y - 2z -> y + 2z - 2x = (-2,1,2), + (10,20,30).
    assert_eq!(l.position, Vec3::new(8.0, 21.0, 32.0));
    // Direction: -Z -> scale (0,0,-4) -> X flip (0,0,4) -> z -> x gives (4,0,0), normalised.
    assert_eq!(l.direction, Vec3::X);
}

#[test]
fn names_fall_back_from_light_to_node_to_ordinal() {
    let lights = r#"[{"type":"point","name":"Key"},{"type":"point"}]"#;
    let nodes = [
        lamp(0, r#","name":"KeyNode""#),
        lamp(1, r#","name":"FillNode""#),
        lamp(1, ""),
    ];
    let scene = load_ok(&write("names", Some(lights), &nodes, &[0, 1, 2]));
    let names: Vec<&str> = scene.lights.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["Key", "FillNode", "light 2"]);
}

#[test]
fn a_light_on_two_nodes_gives_two_entries_in_traversal_order() {
    let nodes = [
        lamp(0, r#","translation":[1,0,0],"children":[2]"#),
        lamp(0, r#","translation":[0,5,0]"#),
        lamp(0, r#","translation":[0,0,1]"#),
    ];
    // Roots 1 then 0; node 2 is a child of node 0, so order is 1, 0, 2.
    let path = write("shared", Some(r#"[{"type":"point"}]"#), &nodes, &[1, 0]);
    let positions: Vec<Vec3> = load_ok(&path).lights.iter().map(|l| l.position).collect();
    assert_eq!(
        positions,
        [
            Vec3::new(0.0, 5.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0)
        ]
    );
}

#[test]
fn point_light_under_zero_scale_keeps_a_unit_direction() {
    let scene = single(
        "point-zero-scale",
        r#"{"type":"point"}"#,
        r#","scale":[0,0,0]"#,
    );
    assert_eq!(scene.lights[0].direction, Vec3::NEG_Z);
}

#[test]
fn lights_without_triangles_are_still_no_triangles() {
    let dir = fixture::temp_dir("lights-only");
    let rest = format!(
        r#""extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point"}}]}}}},
           "nodes":[{}],"scenes":[{{"nodes":[0]}}]"#,
        lamp(0, "")
    );
    let path = fixture::write(&dir, "empty", &Doc::default(), &rest, Container::DataUri);
    assert!(matches!(
        load(&path),
        Err(SceneError::NoTriangles { skipped: 0, .. })
    ));
}

#[test]
fn dangling_light_index_is_an_error_naming_the_node() {
    let path = write(
        "dangling",
        Some(r#"[{"type":"point"}]"#),
        &[lamp(3, r#","name":"Lamp""#)],
        &[0],
    );
    expect_error(
        &path,
        &["node 'Lamp'", "light 3 does not exist", "defines 1"],
    );
    // Without the extension at all, too.
    let path = write("no-extension", None, &[lamp(0, "")], &[0]);
    expect_error(&path, &["node 0", "light 0 does not exist", "defines 0"]);
}

/// Each light is alone on node 'Lamp'; each must be refused with a cause naming it.
#[test]
fn bad_light_values_are_errors_naming_node_light_and_cause() {
    // 1e40 overflows f32 to infinity when parsed.
    let cases: &[(&str, &[&str])] = &[
        (r#"{"type":"point","color":[1,-0.5,1]}"#, &["color"]),
        (r#"{"type":"point","color":[1e40,1,1]}"#, &["color"]),
        (r#"{"type":"point","intensity":-1}"#, &["intensity -1"]),
        (r#"{"type":"point","intensity":1e40}"#, &["intensity inf"]),
        (r#"{"type":"point","range":0}"#, &["range 0"]),
        (r#"{"type":"spot","spot":{},"range":-2}"#, &["range -2"]),
        (r#"{"type":"point","range":1e40}"#, &["range inf"]),
        (
            r#"{"type":"spot","spot":{"innerConeAngle":0.5,"outerConeAngle":0.5}}"#,
            &["cone angles inner 0.5, outer 0.5"],
        ),
        (
            r#"{"type":"spot","spot":{"innerConeAngle":0.9}}"#,
            &["cone angles inner 0.9, outer 0.785"],
        ),
        (
            r#"{"type":"spot","spot":{"outerConeAngle":1.6}}"#,
            &["outer 1.6"],
        ),
        (
            r#"{"type":"spot","spot":{"innerConeAngle":-0.1}}"#,
            &["inner -0.1"],
        ),
    ];
    for (i, (light, causes)) in cases.iter().enumerate() {
        let lights = format!(r#"[{{"type":"point"}},{light}]"#);
        let path = write(
            &format!("bad-{i}"),
            Some(&lights),
            &[lamp(1, r#","name":"Lamp""#)],
            &[0],
        );
        let mut all = vec!["node 'Lamp'", "light 1"];
        all.extend_from_slice(causes);
        expect_error(&path, &all);
    }
}

#[test]
fn collapsed_direction_is_an_error_for_spot_and_directional() {
    for (i, light) in [r#"{"type":"directional"}"#, r#"{"type":"spot","spot":{}}"#]
        .iter()
        .enumerate()
    {
        let lights = format!(r#"[{{"type":"point","name":"Named"}},{light}]"#);
        // The parent's zero Z scale collapses the child's -Z axis.
        let nodes = [
            r#"{"children":[1],"scale":[1,1,0]}"#.to_string(),
            lamp(1, r#","name":"Flat""#),
        ];
        let path = write(&format!("collapsed-{i}"), Some(&lights), &nodes, &[0]);
        expect_error(&path, &["node 'Flat'", "light 1", "direction"]);
    }
}

#[test]
fn schema_problems_in_lights_are_errors() {
    // A spot light needs its 'spot' object; an unknown type is invalid.
    let path = write(
        "no-spot",
        Some(r#"[{"type":"spot"}]"#),
        &[lamp(0, "")],
        &[0],
    );
    expect_error(&path, &["lights[0].spot", "Missing"]);
    let path = write("area", Some(r#"[{"type":"area"}]"#), &[lamp(0, "")], &[0]);
    expect_error(&path, &["lights[0].type", "Invalid"]);
}
