//! Resource bounds: a small file that asks for far more memory than its size justifies is
//! refused before the memory is allocated (see `scene::budget`), and real files are not.

use super::fixture::{self, Container, Doc};
use crate::harness::TempFile;
use crate::scene::{load, load_with_options, Instancing, LoadOptions};

/// The error loading `path` gives; it must not load.
fn refusal(path: &std::path::Path) -> String {
    refusal_with(path, &LoadOptions::default())
}

fn refusal_with(path: &std::path::Path, options: &LoadOptions) -> String {
    match load_with_options(path, options) {
        Ok(_) => panic!("{} loaded but should be refused", path.display()),
        Err(e) => fixture::message(&e),
    }
}

/// A scene of `images` materials on one cube, each with its own image entry, all pointing
/// at one black `side`x`side` PNG: a few kilobytes that decode to `images` x side² x 4 bytes.
fn shared_png_scene(tag: &str, side: u32, images: usize) -> TempFile {
    let mut png = Vec::new();
    let black = image::RgbImage::new(side, side);
    black
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let mut doc = Doc::default();
    let prim = fixture::cube_doc(&mut doc, None);
    let view = doc.view(&png, None);
    let list = |f: &dyn Fn(usize) -> String| (0..images).map(f).collect::<Vec<_>>().join(",");
    let rest = format!(
        r#""meshes":[{{"primitives":[{}]}}],
           "materials":[{}],
           "textures":[{}],
           "images":[{}],
           "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#,
        list(&|i| format!(r#"{{{prim},"material":{i}}}"#)),
        list(&|i| format!(r#"{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":{i}}}}}}}"#)),
        list(&|i| format!(r#"{{"source":{i}}}"#)),
        list(&|_| format!(r#"{{"bufferView":{view},"mimeType":"image/png"}}"#)),
    );
    let dir = fixture::temp_dir(tag);
    let path = fixture::write(&dir, tag, &doc, &rest, Container::Glb);
    dir.holding(path)
}

#[test]
fn images_sharing_one_small_png_are_refused_before_they_decode_past_the_allowance() {
    // 2048² x 4 bytes = 16 MiB each: the 17th goes past the 256 MiB floor.
    let path = shared_png_scene("png-bomb", 2048, 40);
    let file = std::fs::metadata(&path).unwrap().len();
    assert!(file < 256 << 10, "{file} bytes");
    let error = refusal(&path);
    for expect in [
        "image 16: decodes to 2048x2048 texels, which would bring the scene to 272.00 MiB",
        "more than the 256.00 MiB bounce allows",
    ] {
        assert!(error.contains(expect), "missing {expect:?} in {error}");
    }
    // Under the allowance, the same construction loads.
    let path = shared_png_scene("png-few", 2048, 4);
    assert_eq!(load(&path).unwrap().images.len(), 4);
}

#[test]
fn accessors_of_zeros_without_a_buffer_view_are_charged_to_the_allowance() {
    // Each POSITION accessor of about 2^22 zeros takes 48 MiB though the file holds none of
    // it. The first primitive's positions and triangles (170.67 MiB) fit the 256 MiB floor;
    // the second accessor does not. Without the accessor's charge, the triangles of the
    // second primitive would be refused instead, with another message.
    let count = (1u32 << 22) - 1;
    let mut doc = Doc::default();
    let positions: Vec<usize> = (0..2)
        .map(|_| {
            doc.accessor(format!(
                r#"{{"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[0,0,0]}}"#
            ))
        })
        .collect();
    let prims: Vec<String> = positions
        .iter()
        .map(|p| format!(r#"{{"attributes":{{"POSITION":{p}}}}}"#))
        .collect();
    let rest = format!(
        r#""meshes":[{{"primitives":[{}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#,
        prims.join(",")
    );
    let dir = fixture::temp_dir("zeros");
    let path = fixture::write(&dir, "zeros", &doc, &rest, Container::DataUri);
    let error = refusal(&path);
    assert!(
        error.contains(&format!(
            "accessor {} (POSITION) has {count} elements without a buffer view, which would \
             bring the scene to 266.67 MiB",
            positions[1]
        )),
        "{error}"
    );
}

#[test]
fn a_mesh_placed_by_many_nodes_is_refused_once_its_copies_pass_the_allowance() {
    // A 30,258-triangle grid (about 540 KB) placed by 100 nodes: 3 million triangles of
    // flat scene, where the allowance (the 256 MiB floor) holds about 2.1 million. Kept once
    // and instanced (the default for so many copies), it costs one copy and loads.
    let n = 123u32;
    let vertices: Vec<glam::Vec3> = (0..=n)
        .flat_map(|y| (0..=n).map(move |x| glam::Vec3::new(x as f32, y as f32, 0.0)))
        .collect();
    let at = |x: u32, y: u32| y * (n + 1) + x;
    let indices: Vec<u32> = (0..n)
        .flat_map(|y| (0..n).map(move |x| (x, y)))
        .flat_map(|(x, y)| {
            [
                at(x, y),
                at(x + 1, y),
                at(x, y + 1),
                at(x + 1, y),
                at(x + 1, y + 1),
                at(x, y + 1),
            ]
        })
        .collect();
    let mut doc = Doc::default();
    let p = doc.vec3(&vertices);
    let i = doc.indices(&indices, fixture::UNSIGNED_INT);
    let nodes: Vec<String> = (0..100)
        .map(|k| format!(r#"{{"mesh":0,"translation":[0,0,{k}]}}"#))
        .collect();
    let rest = format!(
        r#""meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}],
           "nodes":[{}],"scenes":[{{"nodes":[{}]}}]"#,
        nodes.join(","),
        (0..100)
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(",")
    );
    let dir = fixture::temp_dir("instances");
    let path = fixture::write(&dir, "instances", &doc, &rest, Container::Glb);
    let flattened = LoadOptions {
        instancing: Instancing::Never,
        ..LoadOptions::default()
    };
    let error = refusal_with(&path, &flattened);
    assert!(
        error.contains("adds 30258 triangles, which would bring the scene to")
            && error.contains("more than the 256.00 MiB bounce allows"),
        "{error}"
    );
    let instanced = load(&path).unwrap();
    assert_eq!(instanced.positions.len(), 30258);
    assert_eq!(instanced.instances.len(), 100);
    assert_eq!(instanced.placed_triangle_count(), 3_025_800);
}
