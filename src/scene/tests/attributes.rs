//! Vertex attributes and textures through `load`: per-triangle UVs, colours and tangents
//! (given or MikkTSpace), defaults where a primitive lacks one, mirroring transforms, and
//! texture/image resolution.

use glam::{Vec2, Vec3, Vec4};

use super::fixture::{self, Container, Doc, FLOAT, UNSIGNED_BYTE};
use crate::scene::{load, Filter, TextureSlot, Wrap, DEFAULT_COLOR, DEFAULT_TANGENT};

const POSITIONS: [Vec3; 4] = [
    Vec3::new(0.0, 0.0, 0.0),
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(1.0, 1.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
];
/// The image upright on the quad (glTF's v points down).
const UVS: [Vec2; 4] = [
    Vec2::new(0.0, 1.0),
    Vec2::new(1.0, 1.0),
    Vec2::new(1.0, 0.0),
    Vec2::new(0.0, 0.0),
];
const COLORS: [[u8; 4]; 4] = [
    [255, 0, 0, 255],
    [0, 255, 0, 128],
    [0, 0, 255, 0],
    [51, 102, 153, 204],
];

fn png_2x2() -> Vec<u8> {
    let image = image::RgbaImage::from_raw(2, 2, vec![200; 16]).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// Mesh 0: a textured, coloured, normal-mapped quad (no TANGENT); mesh 1: the quad with
/// positions only. Node 0 mirrors mesh 0 in x; node 1 places mesh 1.
fn write_scene(dir: &std::path::Path) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let p = doc.vec3(&POSITIONS);
    let n = doc.vec3(&[Vec3::Z; 4]);
    let uv_bytes: Vec<u8> = UVS
        .iter()
        .flat_map(|v| v.to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    let uv_view = doc.view(&uv_bytes, None);
    let uv = doc.accessor(format!(
        r#"{{"bufferView":{uv_view},"componentType":{FLOAT},"count":4,"type":"VEC2"}}"#
    ));
    let color_view = doc.view(COLORS.as_flattened(), None);
    let color = doc.accessor(format!(
        r#"{{"bufferView":{color_view},"componentType":{UNSIGNED_BYTE},"normalized":true,"count":4,"type":"VEC4"}}"#
    ));
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_BYTE);
    let image = format!("data:image/png;base64,{}", fixture::base64(&png_2x2()));
    let rest = format!(
        r#""meshes":[
             {{"primitives":[{{"attributes":{{"POSITION":{p},"NORMAL":{n},"TEXCOORD_0":{uv},"COLOR_0":{color}}},
                              "indices":{indices},"material":0}}]}},
             {{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{indices}}}]}}],
           "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}},
                          "normalTexture":{{"index":1}},
                          "emissiveTexture":{{"index":2}},"emissiveFactor":[1,1,1]}}],
           "textures":[{{"source":0}},{{"source":0,"sampler":0}},
                       {{"extensions":{{"MSFT_texture_dds":{{"source":0}}}}}}],
           "samplers":[{{"magFilter":9728,"wrapS":33071,"wrapT":33648}}],
           "images":[{{"uri":"{image}"}}],
           "nodes":[{{"mesh":0,"scale":[-1,1,1]}},{{"mesh":1,"translation":[3,0,0]}}],
           "scenes":[{{"nodes":[0,1]}}]"#
    );
    fixture::write(dir, "attributes", &doc, &rest, Container::Glb)
}

#[test]
fn attributes_follow_the_corners_with_defaults_for_primitives_without_them() {
    let dir = fixture::temp_dir("attributes");
    let scene = load(&write_scene(&dir)).unwrap();
    assert_eq!(scene.positions.len(), 4);
    let a = &scene.attributes;
    assert!(a.texcoords[1].is_none());
    let (uvs, colors, tangents) = (
        a.texcoords[0].as_ref().unwrap(),
        a.colors.as_ref().unwrap(),
        a.tangents.as_ref().unwrap(),
    );
    assert_eq!(uvs.len(), 4);
    // Mesh 0 (mirrored: its winding was swapped) keeps each corner's own attributes: find the
    // local vertex of each world corner and compare.
    for t in 0..2 {
        for k in 0..3 {
            let world = scene.positions[t][k];
            let local = Vec3::new(-world.x, world.y, world.z);
            let v = POSITIONS.iter().position(|p| *p == local).unwrap();
            assert_eq!(uvs[t][k], UVS[v], "triangle {t} corner {k}");
            let c = Vec4::from_array(COLORS[v].map(|c| f32::from(c) / 255.0));
            assert_eq!(colors[t][k], c);
            // MikkTSpace in local space gives tangent +x, bitangent up the image (+y), w = 1;
            // mirrored in x the tangent is -x and the handedness flips.
            let tangent = tangents[t][k];
            assert!(
                (tangent - Vec4::new(-1.0, 0.0, 0.0, -1.0))
                    .abs()
                    .max_element()
                    < 1e-6,
                "{tangent}"
            );
        }
    }
    // Mesh 1 has none of them: defaults.
    for t in 2..4 {
        assert_eq!(uvs[t], [Vec2::ZERO; 3]);
        assert_eq!(colors[t], [DEFAULT_COLOR; 3]);
        assert_eq!(tangents[t], [DEFAULT_TANGENT; 3]);
    }
}

#[test]
fn textures_share_images_and_unusable_ones_are_dropped_with_a_warning() {
    let dir = fixture::temp_dir("textures");
    let scene = load(&write_scene(&dir)).unwrap();
    // Two usable textures, one decoded image between them.
    assert_eq!(scene.textures.len(), 2);
    assert_eq!(scene.images.len(), 1);
    assert_eq!((scene.images[0].width, scene.images[0].height), (2, 2));
    assert!(scene.images[0]
        .texels
        .iter()
        .all(|&t| t == u32::from_le_bytes([200; 4])));
    let m = &scene.materials[0];
    let base = m.texture(TextureSlot::BaseColor).unwrap();
    let normal = m.texture(TextureSlot::Normal).unwrap();
    assert_ne!(base.texture, normal.texture);
    assert!(base.srgb && !normal.srgb);
    let sampler = scene.textures[normal.texture as usize].sampler;
    assert_eq!(
        (sampler.wrap_s, sampler.wrap_t, sampler.filter),
        (Wrap::ClampToEdge, Wrap::MirroredRepeat, Filter::Nearest)
    );
    assert_eq!(
        scene.textures[base.texture as usize].sampler,
        Default::default()
    );
    // The MSFT_texture_dds-only texture cannot be decoded: the emissive slot is empty.
    assert!(m.texture(TextureSlot::Emissive).is_none());
    assert!(
        scene.warnings.iter().any(|w| w.contains(
            "texture 2 has no PNG, JPEG, WebP or KTX2 source (its image comes from MSFT_texture_dds)"
        )),
        "{:?}",
        scene.warnings
    );
}

/// A textured quad whose texture's image is `images[source]`, with `texture` the texture's
/// JSON members and `images` the data URIs; declares EXT_texture_webp as `declared`.
fn write_textured(
    dir: &std::path::Path,
    name: &str,
    texture: &str,
    images: &[String],
    declared: &str,
) -> std::path::PathBuf {
    let mut doc = Doc::default();
    let p = doc.vec3(&POSITIONS);
    let uv = doc.floats(&UVS.map(|v| v.to_array()), false);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_BYTE);
    let images: Vec<String> = images
        .iter()
        .map(|u| format!(r#"{{"uri":"{u}"}}"#))
        .collect();
    let rest = format!(
        r#"{declared}"meshes":[{{"primitives":[{{"attributes":{{"POSITION":{p},"TEXCOORD_0":{uv}}},
                              "indices":{indices},"material":0}}]}}],
           "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
           "textures":[{{{texture}}}],
           "images":[{}],
           "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}]"#,
        images.join(",")
    );
    fixture::write(dir, name, &doc, &rest, Container::DataUri)
}

/// EXT_texture_webp: a lossless WebP decodes to exactly the texels of the PNG it was made
/// from, and the extension's source wins over the texture's own (a PNG fallback), whether
/// the extension is merely used or required (with no fallback at all).
#[test]
fn webp_textures_decode_to_the_texels_of_the_same_png() {
    let dir = fixture::temp_dir("webp");
    let (width, height) = (5u32, 3u32);
    let texels: Vec<u8> = (0..width * height * 4)
        .map(|i| (i * 37 % 251) as u8)
        .collect();
    let picture = image::RgbaImage::from_raw(width, height, texels.clone()).unwrap();
    let encode = |format: image::ImageFormat| {
        let mut out = std::io::Cursor::new(Vec::new());
        picture.write_to(&mut out, format).unwrap();
        out.into_inner()
    };
    let uri = |mime: &str, bytes: &[u8]| format!("data:{mime};base64,{}", fixture::base64(bytes));
    let png = uri("image/png", &encode(image::ImageFormat::Png));
    let webp = uri("image/webp", &encode(image::ImageFormat::WebP));
    let fallback = uri("image/png", &png_2x2());
    let from_png = load(&write_textured(&dir, "png", r#""source":0"#, &[png], "")).unwrap();
    let used = write_textured(
        &dir,
        "webp-used",
        r#""source":0,"extensions":{"EXT_texture_webp":{"source":1}}"#,
        &[fallback, webp.clone()],
        r#""extensionsUsed":["EXT_texture_webp"],"#,
    );
    let required = write_textured(
        &dir,
        "webp-required",
        r#""extensions":{"EXT_texture_webp":{"source":0}}"#,
        &[webp],
        r#""extensionsUsed":["EXT_texture_webp"],"extensionsRequired":["EXT_texture_webp"],"#,
    );
    let expected: Vec<u32> = texels
        .chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .collect();
    assert_eq!(from_png.images[0].texels, expected);
    // A WebP that does not decode, over a PNG fallback: the fallback, with a warning.
    let broken = uri("image/webp", b"RIFF\x10\0\0\0WEBPVP8 broken");
    let png_fallback = uri("image/png", &encode(image::ImageFormat::Png));
    let rescued = write_textured(
        &dir,
        "webp-broken",
        r#""source":0,"extensions":{"EXT_texture_webp":{"source":1}}"#,
        &[png_fallback, broken],
        r#""extensionsUsed":["EXT_texture_webp"],"#,
    );
    let scene = load(&rescued).unwrap();
    assert_eq!(scene.images[0].texels, expected);
    assert!(
        scene.warnings.iter().any(|w| w.contains(
            "texture 0: its EXT_texture_webp image 1 could not be used (image 1: cannot decode \
             its WebP data: failed to fill whole buffer); showing its fallback image 0"
        )),
        "{:?}",
        scene.warnings
    );
    for path in [used, required] {
        let scene = load(&path).unwrap();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        assert_eq!(scene.images.len(), 1);
        let image = &scene.images[0];
        assert_eq!((image.width, image.height), (width, height));
        assert_eq!(image.texels, expected, "{}", path.display());
    }
}
