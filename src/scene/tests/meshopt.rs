//! EXT_meshopt_compression round trips: a cube written plain and written compressed by the
//! meshoptimizer encoders (positions and UVs as ATTRIBUTES, normals through the OCTAHEDRAL
//! filter, UVs through the EXPONENTIAL one, indices as TRIANGLES or INDICES) loads to the
//! same triangles, within what each filter quantises.

use glam::{Vec2, Vec3};
use serde_json::json;

use super::fixture::{self, cube, Container, Doc};
use crate::scene::{load, Scene};

/// The cube's UVs: each vertex's position, projected and scaled into [0, 2].
fn uvs(positions: &[Vec3]) -> Vec<Vec2> {
    positions
        .iter()
        .map(|p| Vec2::new(p.x + p.z, p.y + 1.0) * 1.5)
        .collect()
}

fn plain(dir: &std::path::Path) -> std::path::PathBuf {
    let (positions, normals, indices) = cube();
    let mut doc = Doc::default();
    let p = doc.floats(
        &positions.iter().map(|v| v.to_array()).collect::<Vec<_>>(),
        true,
    );
    let n = doc.floats(
        &normals.iter().map(|v| v.to_array()).collect::<Vec<_>>(),
        false,
    );
    let uv = doc.floats(
        &uvs(&positions)
            .iter()
            .map(|v| v.to_array())
            .collect::<Vec<_>>(),
        false,
    );
    let i = doc.indices(&indices, fixture::UNSIGNED_SHORT);
    let rest = json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": uv},
                                    "indices": i}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]
    });
    fixture::write_value(dir, "plain", &doc, &rest, Container::Glb)
}

/// The cube compressed, its indices by `index_mode` (TRIANGLES or INDICES); the views
/// point into a fallback buffer with no data, as glTF-Transform writes them.
fn compressed(dir: &std::path::Path, index_mode: &str) -> std::path::PathBuf {
    compressed_with(dir, index_mode, |_| {})
}

/// [`compressed`] with `edit` applied to the document first.
fn compressed_with(
    dir: &std::path::Path,
    index_mode: &str,
    edit: impl FnOnce(&mut serde_json::Value),
) -> std::path::PathBuf {
    let (positions, normals, indices) = cube();
    let count = positions.len();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut fallback_offset = 0;
    let mut push = |encoded: Vec<u8>, stride: usize, count: usize, mode: &str, filter: &str| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let offset = bin.len();
        bin.extend_from_slice(&encoded);
        let length = stride * count;
        let view = json!({
            "buffer": 1, "byteOffset": fallback_offset, "byteLength": length,
            "extensions": {"EXT_meshopt_compression": {
                "buffer": 0, "byteOffset": offset, "byteLength": encoded.len(),
                "byteStride": stride, "count": count, "mode": mode, "filter": filter}}
        });
        fallback_offset += length;
        views.push(view);
        views.len() - 1
    };
    let p: Vec<[f32; 3]> = positions.iter().map(|v| v.to_array()).collect();
    let p_view = push(
        meshopt::encode_vertex_buffer(&p).unwrap(),
        12,
        count,
        "ATTRIBUTES",
        "NONE",
    );
    let n4: Vec<[f32; 4]> = normals.iter().map(|n| n.extend(0.0).to_array()).collect();
    let octahedral = meshopt::encode_filter_oct::<i8>(&n4, 8);
    let n_view = push(
        meshopt::encode_vertex_buffer(&octahedral).unwrap(),
        4,
        count,
        "ATTRIBUTES",
        "OCTAHEDRAL",
    );
    let uv: Vec<[f32; 2]> = uvs(&positions).iter().map(|v| v.to_array()).collect();
    let exponential = meshopt::encode_filter_exp(&uv, 15, meshopt::EncodeExpMode::Separate);
    let uv_view = push(
        meshopt::encode_vertex_buffer(&exponential).unwrap(),
        8,
        count,
        "ATTRIBUTES",
        "EXPONENTIAL",
    );
    let encoded_indices = if index_mode == "TRIANGLES" {
        meshopt::encode_index_buffer(&indices, count).unwrap()
    } else {
        meshopt::encode_index_sequence(&indices, count).unwrap()
    };
    let i_view = push(encoded_indices, 2, indices.len(), index_mode, "NONE");
    let p_min = positions
        .iter()
        .fold(Vec3::MAX, |a, b| a.min(*b))
        .to_array();
    let p_max = positions
        .iter()
        .fold(Vec3::MIN, |a, b| a.max(*b))
        .to_array();
    for (v, stride) in [(p_view, 12), (n_view, 4), (uv_view, 8)] {
        views[v]["byteStride"] = json!(stride);
    }
    let mut document = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "extensionsRequired": ["EXT_meshopt_compression", "KHR_mesh_quantization"],
        "buffers": [
            {"byteLength": bin.len()},
            {"byteLength": fallback_offset,
             "extensions": {"EXT_meshopt_compression": {"fallback": true}}}
        ],
        "bufferViews": views,
        "accessors": [
            {"bufferView": p_view, "componentType": 5126, "count": count, "type": "VEC3",
             "min": p_min, "max": p_max},
            {"bufferView": n_view, "componentType": 5120, "normalized": true, "count": count,
             "type": "VEC3"},
            {"bufferView": uv_view, "componentType": 5126, "count": count, "type": "VEC2"},
            {"bufferView": i_view, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                    "indices": 3}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]
    });
    edit(&mut document);
    let name = format!("compressed-{index_mode}.glb");
    fixture::write_file(dir, &name, &fixture::glb(&document.to_string(), &bin))
}

fn uv_corners(scene: &Scene) -> Vec<Vec2> {
    scene.attributes.texcoords[0]
        .as_ref()
        .unwrap()
        .iter()
        .flatten()
        .copied()
        .collect()
}

#[test]
fn compressed_views_load_to_the_plain_files_triangles() {
    let dir = fixture::temp_dir("meshopt");
    let reference = load(&plain(&dir)).unwrap();
    assert_eq!(reference.positions.len(), 12);
    for mode in ["TRIANGLES", "INDICES"] {
        let scene =
            load(&compressed(&dir, mode)).unwrap_or_else(|e| panic!("{}", fixture::message(&e)));
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        // Positions and indices are lossless.
        assert_eq!(scene.positions, reference.positions, "{mode}");
        // Octahedral normals in 8 bits: within a few hundredths of the unit normal.
        for (a, b) in scene
            .normals
            .iter()
            .flatten()
            .zip(reference.normals.iter().flatten())
        {
            assert!((*a - *b).length() < 0.02, "{mode}: {a} vs {b}");
        }
        // Exponential UVs with 15-bit mantissas: relative error below 2^-14.
        for (a, b) in uv_corners(&scene).iter().zip(&uv_corners(&reference)) {
            assert!(
                (*a - *b).abs().max_element() <= b.abs().max_element() / 16384.0,
                "{a} vs {b}"
            );
        }
    }
}

#[test]
fn a_compressed_view_that_does_not_decode_is_an_error_naming_it() {
    let dir = fixture::temp_dir("meshopt-corrupt");
    let path = compressed(&dir, "TRIANGLES");
    let mut bytes = std::fs::read(&path).unwrap();
    // The BIN chunk's payload starts 8 bytes after the JSON chunk; zero the positions' header.
    let json_length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let bin_start = 20 + json_length + 8;
    for b in &mut bytes[bin_start..bin_start + 16] {
        *b = 0;
    }
    let broken = fixture::write_file(&dir, "broken.glb", &bytes);
    let error = fixture::message(&load(&broken).unwrap_err());
    assert!(
        error.contains("broken.glb")
            && error.contains("buffer view 0")
            && error.contains("EXT_meshopt_compression: its ATTRIBUTES data does not decode"),
        "{error}"
    );
}

/// The extension may name only the file's own buffers, never a fallback one, and the view
/// it sits on must describe the decoded data (stride and length).
#[test]
fn views_that_misdescribe_their_compressed_data_are_errors() {
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit); 4] = [
        ("buffer 2 does not exist", |d| {
            d["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["buffer"] = json!(2)
        }),
        ("names buffer 1, a fallback buffer", |d| {
            d["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["buffer"] = json!(1)
        }),
        ("byteStride 12 differs from the view's 16", |d| {
            d["bufferViews"][0]["byteStride"] = json!(16)
        }),
        ("but the view's byteLength is 4", |d| {
            d["bufferViews"][0]["byteLength"] = json!(4)
        }),
    ];
    for (i, (expected, edit)) in cases.into_iter().enumerate() {
        let dir = fixture::temp_dir(&format!("meshopt-misdescribed-{i}"));
        let error = fixture::message(&load(&compressed_with(&dir, "TRIANGLES", edit)).unwrap_err());
        assert!(
            error.contains("buffer view 0") && error.contains(expected),
            "{expected}: {error}"
        );
    }
}
