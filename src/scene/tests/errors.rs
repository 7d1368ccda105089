//! Malformed inputs: each must return an error naming the file and the cause, never panic.

use glam::Vec3;

use super::fixture::{self, Container, Doc, FLOAT, UNSIGNED_BYTE};
use crate::scene::load;

/// Loads `path`, expects an error, and checks that its message chain names the file and
/// `causes`.
fn expect_error(path: &std::path::Path, causes: &[&str]) -> String {
    let err = match load(path) {
        Ok(_) => panic!("{} loaded but should not", path.display()),
        Err(e) => e,
    };
    let msg = fixture::message(&err);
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

fn one_mesh(primitive: &str) -> String {
    format!(
        r#""meshes":[{{"name":"Box","primitives":[{{{primitive}}}]}}],
           "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    )
}

/// A scene whose POSITION accessor reads past its buffer view: 4 VEC3 floats need 48 bytes;
/// the view has 36.
fn accessor_past_its_view(dir: &std::path::Path) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let view = doc.view(&[0; 36], None);
    let p = doc.accessor(format!(
        r#"{{"bufferView":{view},"componentType":{FLOAT},"count":4,"type":"VEC3"}}"#
    ));
    fixture::write(
        dir,
        "past",
        &doc,
        &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}}"#)),
        Container::DataUri,
    )
}

#[test]
fn missing_file() {
    let dir = fixture::temp_dir("missing");
    expect_error(&dir.join("absent.gltf"), &["cannot read"]);
}

#[test]
fn malformed_json() {
    let dir = fixture::temp_dir("json");
    let path = fixture::write_file(&dir, "broken.gltf", br#"{"asset":{"version":"2.0"},"#);
    expect_error(&path, &["not valid glTF JSON"]);
}

/// A cause that is an error of its own is the error's source and not also in its message, so
/// the printed chain names it once.
#[test]
fn the_error_chain_names_each_cause_once() {
    let dir = fixture::temp_dir("chain");
    let broken = fixture::write_file(&dir, "broken.gltf", br#"{"asset":{"version":"2.0"},"#);
    let past = accessor_past_its_view(&dir);
    for path in [dir.join("absent.gltf"), broken, past] {
        let Err(err) = load(&path) else {
            panic!("{} loaded but should not", path.display());
        };
        let texts = fixture::chain(&err);
        // The error and its one cause.
        assert_eq!(texts.len(), 2, "{texts:?}");
        let joined = texts.join(": ");
        for cause in &texts[1..] {
            assert_eq!(joined.matches(cause.as_str()).count(), 1, "{joined}");
        }
    }
}

#[test]
fn images_given_as_scenes_are_named() {
    let dir = fixture::temp_dir("images");
    let cases: [(&str, &[u8], &str); 5] = [
        ("empty.gltf", b"", "is an empty file"),
        (
            "render.exr",
            &[0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0],
            "is an OpenEXR image",
        ),
        (
            "render.png",
            b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
            "is a PNG image",
        ),
        (
            "sky.hdr",
            b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n",
            "is a Radiance HDR image",
        ),
        ("tex.webp", b"RIFF\x10\0\0\0WEBPVP8 ", "is a WebP image"),
    ];
    for (name, bytes, cause) in cases {
        let path = fixture::write_file(&dir, name, bytes);
        let msg = expect_error(&path, &[cause, "not a glTF scene"]);
        assert!(!msg.contains("JSON"), "{msg}");
    }
}

#[test]
fn truncated_glb() {
    let dir = fixture::temp_dir("glb");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let full = fixture::glb(&doc.json(None, &one_mesh(&prim)), &doc.bin);
    for cut in [full.len() - 1, full.len() / 2, 7] {
        let path = fixture::write_file(&dir, &format!("cut{cut}.glb"), &full[..cut]);
        expect_error(&path, &["not a valid GLB", "truncated"]);
    }
}

#[test]
fn accessor_reading_past_its_buffer_view() {
    let dir = fixture::temp_dir("pastview");
    let path = accessor_past_its_view(&dir);
    expect_error(
        &path,
        &["mesh 'Box' primitive 0: accessor 0 (POSITION) reads bytes 0..48 but buffer view 0 has 36"],
    );
}

#[test]
fn buffer_view_past_its_buffer() {
    let dir = fixture::temp_dir("pastbuffer");
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
    // Declare a longer view than the buffer holds.
    let json = doc
        .json(
            None,
            &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}}"#)),
        )
        .replace(
            r#""byteOffset":0,"byteLength":36}"#,
            r#""byteOffset":0,"byteLength":40}"#,
        );
    let path = fixture::write_file(&dir, "pastbuf.glb", &fixture::glb(&json, &doc.bin));
    expect_error(
        &path,
        &["buffer view 0, which covers bytes 0..40 but buffer 0 has 36"],
    );
}

#[test]
fn index_out_of_range() {
    let dir = fixture::temp_dir("index");
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
    let i = doc.indices(&[0, 1, 3], UNSIGNED_BYTE);
    let path = fixture::write(
        &dir,
        "idx",
        &doc,
        &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}},"indices":{i}"#)),
        Container::Glb,
    );
    expect_error(
        &path,
        &[
            "mesh 'Box' primitive 0",
            "index 3",
            "out of range of the 3 vertices",
        ],
    );
}

#[test]
fn nan_position() {
    let dir = fixture::temp_dir("nan");
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y]);
    let path = fixture::write(
        &dir,
        "nan",
        &doc,
        &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}}"#)),
        Container::DataUri,
    );
    expect_error(
        &path,
        &["mesh 'Box' primitive 0", "element 1", "not finite"],
    );
}

/// A mesh whose vertex 1 is `far`, in a node named `node` scaled by 10 along x: the world-space
/// position must be refused with `expected` in the message.
fn world_space_vertex_is_refused(node: &str, far: Vec3, expected: &str) {
    let dir = fixture::temp_dir(node);
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, far, Vec3::Y]);
    let rest = format!(
        r#""meshes":[{{"name":"Box","primitives":[{{"attributes":{{"POSITION":{p}}}}}]}}],
           "nodes":[{{"name":"{node}","mesh":0,"scale":[10,1,1]}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let path = fixture::write(&dir, node, &doc, &rest, Container::DataUri);
    let object = format!("mesh 'Box' primitive 0 (in node '{node}')");
    expect_error(&path, &[&object, "vertex 1", expected]);
}

#[test]
fn position_overflowing_in_world_space() {
    world_space_vertex_is_refused("big", Vec3::new(3e38, 0.0, 0.0), "world space, not finite");
}

#[test]
fn position_beyond_what_the_bvh_bounds() {
    // Finite, but 2e37 after the node's scale: past the quantised boxes' reach.
    world_space_vertex_is_refused(
        "far",
        Vec3::new(2e36, 0.0, 0.0),
        "beyond the ±1e37 bounce can bound",
    );
}

#[test]
fn only_lines_means_no_triangles() {
    let dir = fixture::temp_dir("onlylines");
    let mut doc = Doc::default();
    let p = doc.vec3(&[Vec3::ZERO, Vec3::X]);
    let path = fixture::write(
        &dir,
        "lines",
        &doc,
        &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}},"mode":1"#)),
        Container::DataUri,
    );
    expect_error(
        &path,
        &["no triangles to render", "1 non-triangle primitive"],
    );
}

#[test]
fn node_cycle() {
    let dir = fixture::temp_dir("cycle");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""meshes":[{{"primitives":[{{{prim}}}]}}],
           "nodes":[{{"name":"a","mesh":0,"children":[1]}},{{"name":"b","children":[0]}}],
           "scenes":[{{"nodes":[0]}}]"#
    );
    let path = fixture::write(&dir, "cycle", &doc, &rest, Container::DataUri);
    expect_error(&path, &["node 'a'", "cycle"]);
}

#[test]
fn node_with_two_parents() {
    let dir = fixture::temp_dir("twoparents");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""meshes":[{{"primitives":[{{{prim}}}]}}],
           "nodes":[{{"children":[2]}},{{"children":[2]}},{{"name":"shared","mesh":0}}],
           "scenes":[{{"nodes":[0,1]}}]"#
    );
    let path = fixture::write(&dir, "dag", &doc, &rest, Container::DataUri);
    expect_error(&path, &["node 'shared'", "reached twice"]);
}

#[test]
fn deep_hierarchy_is_refused() {
    let dir = fixture::temp_dir("deep");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let depth = 5000;
    let nodes: Vec<String> = (0..depth)
        .map(|i| {
            if i + 1 < depth {
                format!(r#"{{"children":[{}]}}"#, i + 1)
            } else {
                r#"{"mesh":0}"#.to_string()
            }
        })
        .collect();
    let rest = format!(
        r#""meshes":[{{"primitives":[{{{prim}}}]}}],"nodes":[{}],"scenes":[{{"nodes":[0]}}]"#,
        nodes.join(",")
    );
    let path = fixture::write(&dir, "deep", &doc, &rest, Container::DataUri);
    expect_error(&path, &["levels deep"]);
}

#[test]
fn unsupported_required_extension() {
    let dir = fixture::temp_dir("ext");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""extensionsUsed":["EXT_lights_image_based"],"extensionsRequired":["EXT_lights_image_based"],{}"#,
        one_mesh(&prim)
    );
    let path = fixture::write(&dir, "ibl", &doc, &rest, Container::DataUri);
    expect_error(&path, &["requires extension EXT_lights_image_based"]);
}

#[test]
fn quantized_positions_need_the_extension() {
    let dir = fixture::temp_dir("noquant");
    let mut doc = Doc::default();
    let view = doc.view(&[0; 12], None);
    let p = doc.accessor(format!(
        r#"{{"bufferView":{view},"componentType":5121,"count":3,"type":"VEC3"}}"#
    ));
    let path = fixture::write(
        &dir,
        "q",
        &doc,
        &one_mesh(&format!(r#""attributes":{{"POSITION":{p}}}"#)),
        Container::DataUri,
    );
    expect_error(&path, &["UNSIGNED_BYTE", "without KHR_mesh_quantization"]);
}

#[test]
fn no_scene() {
    let dir = fixture::temp_dir("noscene");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(r#""meshes":[{{"primitives":[{{{prim}}}]}}],"nodes":[{{"mesh":0}}]"#);
    let path = fixture::write(&dir, "noscene", &doc, &rest, Container::DataUri);
    expect_error(&path, &["has no scene"]);
}

#[test]
fn dangling_index_is_a_validation_error() {
    let dir = fixture::temp_dir("dangling");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let rest = format!(
        r#""meshes":[{{"primitives":[{{{prim},"material":4}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#
    );
    let path = fixture::write(&dir, "dangling", &doc, &rest, Container::DataUri);
    expect_error(&path, &["invalid glTF", "material"]);
}

#[test]
fn missing_external_buffer() {
    let dir = fixture::temp_dir("nobin");
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, Some(UNSIGNED_BYTE));
    let path = fixture::write_file(
        &dir,
        "nobin.gltf",
        doc.json(Some("gone.bin"), &one_mesh(&prim)).as_bytes(),
    );
    expect_error(&path, &["buffer 0", "gone.bin"]);
}
