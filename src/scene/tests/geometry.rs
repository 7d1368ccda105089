//! Loading well-formed generated files: index types, containers, transforms, normals, cameras.

use glam::{Mat4, Vec3};

use super::fixture::{self, Container, Doc, FLOAT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};
use crate::scene::{load, Projection, Scene, SceneError};

/// One mesh (one primitive given as JSON members) on one node in one scene.
fn single_mesh(primitive: &str, node_extra: &str) -> String {
    format!(
        r#""meshes":[{{"name":"Box","primitives":[{{{primitive}}}]}}],
           "nodes":[{{"mesh":0{node_extra}}}],"scenes":[{{"nodes":[0]}}],"scene":0"#
    )
}

fn cube_scene(tag: &str, component: Option<u32>, node_extra: &str, container: Container) -> Scene {
    let dir = fixture::temp_dir(tag);
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, component);
    let path = fixture::write(
        &dir,
        "cube",
        &doc,
        &single_mesh(&prim, node_extra),
        container,
    );
    load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn geometric_normal(t: &[Vec3; 3]) -> Vec3 {
    (t[1] - t[0]).cross(t[2] - t[0])
}

#[test]
fn index_types_and_non_indexed_give_identical_scenes() {
    let u8s = cube_scene("u8", Some(UNSIGNED_BYTE), "", Container::DataUri);
    let u16s = cube_scene("u16", Some(UNSIGNED_SHORT), "", Container::DataUri);
    let u32s = cube_scene("u32", Some(UNSIGNED_INT), "", Container::DataUri);
    let flat = cube_scene("flat", None, "", Container::DataUri);
    assert_eq!(u8s.positions.len(), 12);
    for other in [&u16s, &u32s, &flat] {
        assert_eq!(u8s.positions, other.positions);
        assert_eq!(u8s.normals, other.normals);
        assert_eq!(u8s.triangle_materials, other.triangle_materials);
    }
    assert_eq!(
        u8s.bounds,
        crate::scene::Bounds {
            min: Vec3::splat(-0.5),
            max: Vec3::splat(0.5)
        }
    );
    // The cube's triangles face outwards and agree with their normals.
    for (t, n) in u8s.positions.iter().zip(&u8s.normals) {
        let g = geometric_normal(t).normalize();
        assert_eq!(g, n[0]);
        assert!(g.dot((t[0] + t[1] + t[2]) / 3.0) > 0.0);
    }
    // One default material, used by every triangle; one instance covering everything.
    assert_eq!(u8s.materials.len(), 1);
    assert!(u8s.triangle_materials.iter().all(|&m| m == 0));
    assert_eq!(u8s.meshes.len(), 1);
    assert_eq!(
        (
            u8s.meshes[0].name.as_str(),
            u8s.meshes[0].first_triangle,
            u8s.meshes[0].triangle_count
        ),
        ("Box", 0, 12)
    );
    assert_eq!(u8s.emissive_triangle_count(), 0);
    assert!(u8s.warnings.is_empty(), "{:?}", u8s.warnings);
}

#[test]
fn data_uri_external_bin_and_glb_load_identically() {
    let scenes: Vec<Scene> = [Container::DataUri, Container::ExternalBin, Container::Glb]
        .into_iter()
        .map(|c| cube_scene("containers", Some(UNSIGNED_SHORT), "", c))
        .collect();
    for s in &scenes[1..] {
        assert_eq!(scenes[0].positions, s.positions);
        assert_eq!(scenes[0].normals, s.normals);
        assert_eq!(scenes[0].bounds, s.bounds);
    }
}

#[test]
fn trs_and_matrix_hierarchy_places_vertices_exactly() {
    // Parent: T(1,2,3) R(180 deg about Z) S(2); child: matrix translating by (0,0,5).
    // Every factor is exact in f32, so the result must be exact too.
    let dir = fixture::temp_dir("hierarchy");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""meshes":[{{"primitives":[{{{prim}}}]}}],
           "nodes":[{{"name":"parent","children":[1],"translation":[1,2,3],"rotation":[0,0,1,0],"scale":[2,2,2]}},
                    {{"name":"child","mesh":0,"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]}}],
           "scenes":[{{"nodes":[0]}}]"#
    );
    let scene = load(&fixture::write(&dir, "h", &doc, &rest, Container::Glb)).unwrap();
    // Local corner (0.5, 0.5, 0.5) -> child (0.5, 0.5, 5.5) -> scale (1, 1, 11)
    // -> rotate (-1, -1, 11) -> translate (0, 1, 14).
    let corner = Vec3::new(0.0, 1.0, 14.0);
    assert!(scene.positions.iter().flatten().any(|&p| p == corner));
    assert_eq!(scene.bounds.min, Vec3::new(0.0, 1.0, 12.0));
    assert_eq!(scene.bounds.max, Vec3::new(2.0, 3.0, 14.0));
    // The rotation maps the +X face normal to -X exactly.
    assert_eq!(scene.meshes[0].name, "child");
    assert_eq!(scene.normals[0][0], Vec3::NEG_X);
}

#[test]
fn negative_scale_keeps_front_faces_and_normals_aligned() {
    let plain = cube_scene("mirror-ref", Some(UNSIGNED_BYTE), "", Container::DataUri);
    let mirrored = cube_scene(
        "mirror",
        Some(UNSIGNED_BYTE),
        r#","scale":[-1,2,1]"#,
        Container::DataUri,
    );
    assert_eq!(mirrored.positions.len(), 12);
    for (t, n) in mirrored.positions.iter().zip(&mirrored.normals) {
        let g = geometric_normal(t).normalize();
        for corner in n {
            // Axis-aligned faces: the transformed normal is exactly a unit axis, and the
            // winding fix must make the geometric normal equal to it (not its opposite).
            assert_eq!(g, *corner);
        }
        assert!(
            g.dot((t[0] + t[1] + t[2]) / 3.0) > 0.0,
            "faces must point outwards"
        );
    }
    // The mirror maps the local +X face (first two triangles) to world -X.
    assert_eq!(plain.normals[0][0], Vec3::X);
    assert_eq!(mirrored.normals[0][0], Vec3::NEG_X);
    assert_eq!(mirrored.bounds.min, Vec3::new(-0.5, -1.0, -0.5));
}

#[test]
fn missing_normals_become_face_normals() {
    let dir = fixture::temp_dir("facenormals");
    let mut doc = Doc::default();
    // One tilted triangle: its face normal is (1,1,1)/sqrt(3).
    let p = doc.vec3(&[Vec3::X, Vec3::Y, Vec3::Z]);
    let rest = single_mesh(&format!(r#""attributes":{{"POSITION":{p}}}"#), "");
    let scene = load(&fixture::write(&dir, "t", &doc, &rest, Container::DataUri)).unwrap();
    let expected = Vec3::ONE.normalize();
    assert_eq!(scene.normals, vec![[expected; 3]]);
}

#[test]
fn zero_normals_fall_back_to_the_face_normal() {
    let dir = fixture::temp_dir("zeronormal");
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
    let n = doc.vec3(&[Vec3::ZERO, Vec3::new(0.0, 0.0, 3.0), Vec3::Z]);
    let rest = single_mesh(
        &format!(r#""attributes":{{"POSITION":{p},"NORMAL":{n}}}"#),
        "",
    );
    let scene = load(&fixture::write(&dir, "t", &doc, &rest, Container::DataUri)).unwrap();
    // Vertex 0's zero normal takes the face normal; vertex 1's is renormalised.
    assert_eq!(scene.normals, vec![[Vec3::Z; 3]]);
}

#[test]
fn lines_are_skipped_with_a_warning_naming_mesh_and_primitive() {
    let dir = fixture::temp_dir("lines");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_SHORT));
    let p = doc.vec3(&[Vec3::ZERO, Vec3::X]);
    let rest = format!(
        r#""meshes":[{{"name":"Mixed","primitives":[{{{prim}}},{{"attributes":{{"POSITION":{p}}},"mode":1}}]}}],
           "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let scene = load(&fixture::write(&dir, "l", &doc, &rest, Container::DataUri)).unwrap();
    assert_eq!(scene.positions.len(), 12);
    assert_eq!(scene.meshes.len(), 1);
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    let w = &scene.warnings[0];
    assert!(
        w.contains("mesh 'Mixed' primitive 1") && w.contains("LINES"),
        "{w}"
    );
}

#[test]
fn strips_fans_sparse_and_quantized_positions() {
    let dir = fixture::temp_dir("topology");
    let mut doc = Doc::default();
    // A unit quad as a strip (0,1,2,3) and as a fan (0,1,2,3) in the z = 0 plane.
    let strip = doc.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)]);
    let fan = doc.vec3(&[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]);
    // Normalised UNSIGNED_SHORT positions (KHR_mesh_quantization): 65535 decodes to exactly 1.
    // Each 6-byte element is padded to the 8-byte stride (vertex data must be 4-byte aligned).
    let q: Vec<u8> = [[0u16, 0, 0, 0], [65535, 0, 0, 0], [0, 65535, 0, 0]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let qv = doc.view(&q, Some(8));
    let quant = doc.accessor(format!(
        r#"{{"bufferView":{qv},"componentType":5123,"normalized":true,"count":3,"type":"VEC3"}}"#
    ));
    // Sparse: a zero-initialised triangle whose vertices 1 and 2 are overridden.
    let si = doc.view(&[1, 2], None);
    let values: Vec<u8> = [2.0f32, 0.0, 0.0, 0.0, 2.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let sv = doc.view(&values, None);
    let sparse = doc.accessor(format!(
        r#"{{"componentType":{FLOAT},"count":3,"type":"VEC3","sparse":{{"count":2,
            "indices":{{"bufferView":{si},"componentType":5121}},"values":{{"bufferView":{sv}}}}}}}"#
    ));
    let rest = format!(
        r#""extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"],
           "meshes":[{{"primitives":[{{"attributes":{{"POSITION":{strip}}},"mode":5}},
                                    {{"attributes":{{"POSITION":{fan}}},"mode":6}},
                                    {{"attributes":{{"POSITION":{quant}}}}},
                                    {{"attributes":{{"POSITION":{sparse}}}}}]}}],
           "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let scene = load(&fixture::write(&dir, "t", &doc, &rest, Container::Glb)).unwrap();
    assert_eq!(scene.positions.len(), 2 + 2 + 1 + 1);
    // Every triangle is counter-clockwise seen from +Z.
    for t in &scene.positions {
        assert!(geometric_normal(t).z > 0.0, "{t:?}");
    }
    assert_eq!(scene.positions[4], [Vec3::ZERO, Vec3::X, Vec3::Y]);
    assert_eq!(
        scene.positions[5],
        [Vec3::ZERO, 2.0 * Vec3::X, 2.0 * Vec3::Y]
    );
    assert_eq!(
        scene.meshes.iter().map(|m| m.triangle_count).sum::<u32>(),
        6
    );
    assert_eq!(scene.meshes[2].name, "mesh 0[2]");
}

#[test]
fn materials_and_emission_counts() {
    let dir = fixture::temp_dir("materials");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""extensionsUsed":["KHR_materials_emissive_strength","KHR_materials_pbrSpecularGlossiness"],
           "materials":[{{"name":"lamp","emissiveFactor":[1,1,0.5],
                          "extensions":{{"KHR_materials_emissive_strength":{{"emissiveStrength":8}}}}}}],
           "meshes":[{{"primitives":[{{{prim},"material":0}}]}},{{"primitives":[{{{prim}}}]}}],
           "nodes":[{{"mesh":0}},{{"mesh":1,"translation":[3,0,0]}}],"scenes":[{{"nodes":[0,1]}}]"#
    );
    let scene = load(&fixture::write(&dir, "m", &doc, &rest, Container::DataUri)).unwrap();
    assert_eq!(scene.materials.len(), 2);
    assert_eq!(scene.materials[0].emission, Vec3::new(8.0, 8.0, 4.0));
    assert_eq!(scene.materials[1].name, "default");
    assert_eq!(scene.emissive_triangle_count(), 12);
    assert_eq!(&scene.triangle_materials[..12], &[0; 12]);
    assert_eq!(&scene.triangle_materials[12..], &[1; 12]);
    assert_eq!(scene.meshes[1].first_triangle, 12);
    assert_eq!(scene.warnings.len(), 1);
    assert!(scene.warnings[0].contains("KHR_materials_pbrSpecularGlossiness"));
    assert!(!scene.warnings[0].contains("emissive_strength"));
}

#[test]
fn camera_selection_by_default_index_and_name() {
    let dir = fixture::temp_dir("cameras");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""cameras":[{{"name":"main","type":"perspective","perspective":{{"yfov":0.8,"znear":0.1,"aspectRatio":1.5}}}},
                     {{"type":"perspective","perspective":{{"yfov":0.5,"znear":0.2}}}},
                     {{"type":"orthographic","orthographic":{{"xmag":1,"ymag":1,"znear":0,"zfar":10}}}}],
           "meshes":[{{"primitives":[{{{prim}}}]}}],
           "nodes":[{{"mesh":0,"children":[1,2,3]}},
                    {{"camera":0,"translation":[0,0,5]}},
                    {{"name":"side","camera":1,"translation":[5,0,0],"rotation":[0,0.70710678,0,0.70710678]}},
                    {{"name":"top","camera":2}}],
           "scenes":[{{"nodes":[0]}}]"#
    );
    let scene = load(&fixture::write(&dir, "c", &doc, &rest, Container::DataUri)).unwrap();
    assert_eq!(scene.cameras.len(), 3);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let first = scene.select_camera(None).unwrap().unwrap();
    assert_eq!(first.name, "main");
    assert_eq!(
        first.world_from_camera,
        Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0))
    );
    assert_eq!(
        (first.projection, first.aspect_ratio, first.znear),
        (Projection::Perspective { yfov: 0.8 }, Some(1.5), 0.1)
    );
    assert_eq!(
        scene.select_camera(Some("1")).unwrap().unwrap().name,
        "side"
    );
    let side = scene.select_camera(Some("side")).unwrap().unwrap();
    assert_eq!(side.projection, Projection::Perspective { yfov: 0.5 });
    let top = scene.select_camera(Some("top")).unwrap().unwrap();
    assert_eq!(
        top.projection,
        Projection::Orthographic {
            xmag: 1.0,
            ymag: 1.0
        }
    );
    // The side camera looks down its -Z, which the +90 degree turn about Y maps to world -X.
    let forward = side.world_from_camera.transform_vector3(Vec3::NEG_Z);
    assert!((forward - Vec3::NEG_X).length() < 1e-6, "{forward}");
    for bad in ["3", "nope"] {
        let err = scene.select_camera(Some(bad)).unwrap_err();
        assert!(matches!(err, SceneError::NoSuchCamera { .. }));
        let msg = super::fixture::message(&err);
        assert!(
            msg.contains(bad) && msg.contains("0 'main'") && msg.contains("2 'top'"),
            "{msg}"
        );
    }
}

#[test]
fn no_camera_selects_none() {
    let scene = cube_scene("nocam", Some(UNSIGNED_BYTE), "", Container::DataUri);
    assert!(scene.select_camera(None).unwrap().is_none());
    assert!(scene.select_camera(Some("0")).is_err());
}

#[test]
fn a_million_triangles_load_quickly() {
    // A 708 x 708 vertex grid: 2 * 707^2 = 999,698 triangles with normals and u32 indices.
    let n = 708u32;
    let mut positions = Vec::with_capacity((n * n) as usize);
    for y in 0..n {
        for x in 0..n {
            positions.push(Vec3::new(x as f32, y as f32, 0.0));
        }
    }
    let normals = vec![Vec3::Z; positions.len()];
    let mut indices = Vec::new();
    for y in 0..n - 1 {
        for x in 0..n - 1 {
            let i = y * n + x;
            indices.extend([i, i + 1, i + n + 1, i, i + n + 1, i + n]);
        }
    }
    let dir = fixture::temp_dir("big");
    let mut doc = Doc::default();
    let p = doc.vec3(&positions);
    let nn = doc.vec3(&normals);
    let ix = doc.indices(&indices, UNSIGNED_INT);
    let rest = single_mesh(
        &format!(r#""attributes":{{"POSITION":{p},"NORMAL":{nn}}},"indices":{ix}"#),
        "",
    );
    let path = fixture::write(&dir, "big", &doc, &rest, Container::Glb);
    let start = std::time::Instant::now();
    let scene = load(&path).unwrap();
    let elapsed = start.elapsed();
    println!("loaded {} triangles in {elapsed:?}", scene.positions.len());
    assert_eq!(scene.positions.len(), 999_698);
    assert!(scene.normals.iter().flatten().all(|&v| v == Vec3::Z));
    // Generous against a loaded 2-core test machine; the measured time is printed above.
    assert!(elapsed.as_secs_f64() < 3.0, "took {elapsed:?}");
}
