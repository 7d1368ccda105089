//! Compressed models against the originals they were made from: tests/data/ holds the Fox and
//! BoxTextured as independent encoders compress them (scripts/make_compressed_fixtures.sh):
//! EXT_meshopt_compression and KHR_draco_mesh_compression geometry must give the original's
//! triangles within the encoders' quantisation, KHR_texture_basisu and EXT_texture_webp images
//! its texels within the codecs' error. Broken data is an error naming the object, or a
//! warning where the file offers a fallback, and mutated data never panics.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::{json, Value};

use super::corpus::corpus_dir;
use super::fixture;
use crate::scene::container;
use crate::scene::{load, load_with_options, AnimationChoice, LoadOptions, Scene};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The shared sample models' directory (`None`, with a message, where it is absent).
fn assets() -> Option<PathBuf> {
    corpus_dir("BOUNCE_GLTF_ASSETS", "../shared/gltf-assets")
}

/// The model at `path`, posed mid-walk.
fn walking(path: &Path) -> Scene {
    let options = LoadOptions {
        animation: Some(AnimationChoice {
            animation: Some("Walk".into()),
            time: 0.35,
        }),
        ..LoadOptions::default()
    };
    load_with_options(path, &options).unwrap()
}

/// The largest distance from a triangle of `compressed` to the nearest triangle of
/// `original` (each pair compared in its best corner rotation).
fn worst_triangle_distance(compressed: &Scene, original: &Scene) -> f32 {
    let distance = |a: &[Vec3; 3], b: &[Vec3; 3]| -> f32 {
        (0..3)
            .map(|shift| {
                (0..3)
                    .map(|k| (a[k] - b[(k + shift) % 3]).length())
                    .fold(0.0, f32::max)
            })
            .fold(f32::MAX, f32::min)
    };
    compressed
        .positions
        .iter()
        .map(|t| {
            original
                .positions
                .iter()
                .map(|o| distance(t, o))
                .fold(f32::MAX, f32::min)
        })
        .fold(0.0f32, f32::max)
}

/// Checks a compressed Fox posed mid-walk against the original: same triangle count, every
/// triangle within `bound` units of an original one (a misdecoded stream, filter or skin
/// attribute moves triangles by tens of units on the 155-unit fox), the texture there.
fn walks_like_the_original(file: &str, extension: &str, bound: f32) -> f32 {
    let Some(dir) = assets() else { return 0.0 };
    let (original, compressed) = (walking(&dir.join("Fox/Fox.glb")), walking(&data(file)));
    assert!(compressed.warnings.is_empty(), "{:?}", compressed.warnings);
    assert!(compressed.extensions_used.iter().any(|e| e == extension));
    assert_eq!(compressed.positions.len(), original.positions.len());
    let worst = worst_triangle_distance(&compressed, &original);
    assert!(
        worst < bound,
        "{file}: a triangle is {worst} units from every original one"
    );
    assert_eq!(compressed.images.len(), 1);
    assert_eq!(
        (compressed.images[0].width, compressed.images[0].height),
        (original.images[0].width, original.images[0].height)
    );
    worst
}

/// gltfpack: meshopt on vertices, indices and animation keys, KHR_mesh_quantization (14-bit
/// positions, 16-bit rotations, 8-bit skin weights). Measured: 0.022.
#[test]
fn a_gltfpack_compressed_fox_walks_like_the_original() {
    walks_like_the_original("fox-meshopt.glb", "EXT_meshopt_compression", 0.1);
}

/// glTF-Transform with Google's Draco encoder: 14-bit positions, 12-bit skin weights, joints
/// as integers. A joint index off by one, or weights left unnormalised, moves whole legs.
/// Measured: 0.0070 (a 14-bit step of the fox's 155 units is 0.0095).
#[test]
fn a_draco_compressed_fox_walks_like_the_original() {
    let worst = walks_like_the_original("fox-draco.glb", "KHR_draco_mesh_compression", 0.03);
    println!("draco fox: worst triangle {worst} units from the original's");
}

/// Normalised unsigned-byte colours through glTF-Transform's Draco encoder, which stores them
/// as plain integers (no Draco normalised flag): every corner keeps the colour of the same
/// corner in the uncompressed file, to the byte. Scaling the stored bytes again saturated
/// them all to 1.
#[test]
fn draco_keeps_normalised_integer_colours() {
    let original = load(&data("box-colours.glb")).unwrap();
    let compressed = load(&data("box-colours-draco.glb")).unwrap();
    let corners = |scene: &Scene| -> Vec<(Vec3, Vec3, glam::Vec4)> {
        let colours = scene.attributes.colors.as_ref().expect("COLOR_0");
        (0..scene.positions.len())
            .flat_map(|t| (0..3).map(move |k| (t, k)))
            .map(|(t, k)| (scene.positions[t][k], scene.normals[t][k], colours[t][k]))
            .collect()
    };
    let (before, after) = (corners(&original), corners(&compressed));
    assert_eq!(before.len(), after.len());
    let mut distinct = std::collections::BTreeSet::new();
    for (position, normal, colour) in &after {
        let (_, _, expected) = before
            .iter()
            .min_by(|a, b| {
                let d =
                    |c: &(Vec3, Vec3, glam::Vec4)| c.0.distance(*position) + c.1.distance(*normal);
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        assert!(
            (*colour - *expected).abs().max_element() < 0.5 / 255.0,
            "{position}: {colour} against {expected}"
        );
        distinct.insert((colour.x * 255.0).round() as u32);
    }
    // Mid-range bytes, several of them: the check above is not met by chance.
    assert!(
        distinct.len() >= 2 && !distinct.contains(&255),
        "{distinct:?}"
    );
}

/// A GLB's JSON (as a value) and its binary chunk.
fn split(path: &Path) -> (Value, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let parts = container::split(path, &bytes).unwrap();
    let json = serde_json::from_slice(parts.json).unwrap();
    (json, parts.bin.unwrap().to_vec())
}

/// Writes `json` and `bin` as `name`.glb in `dir`.
fn rewrite(dir: &Path, name: &str, json: &Value, bin: &[u8]) -> PathBuf {
    fixture::write_file(
        dir,
        &format!("{name}.glb"),
        &fixture::glb(&json.to_string(), bin),
    )
}

/// The error `load` gives for `path`, as the CLI prints it.
fn load_error(path: &Path) -> String {
    fixture::message(&load(path).unwrap_err())
}

/// The byte range buffer view `view` covers in the binary chunk.
fn view_range(json: &Value, view: usize) -> std::ops::Range<usize> {
    let v = &json["bufferViews"][view];
    let start = v["byteOffset"].as_u64().unwrap_or(0) as usize;
    start..start + v["byteLength"].as_u64().unwrap() as usize
}

/// A tiny deterministic generator for the mutation tests (xorshift64*).
struct Mutations(u64);

impl Mutations {
    fn next(&mut self, below: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 33) as usize % below
    }

    /// `bytes` with a few bytes replaced at random in `range`, or cut short within it.
    fn apply(&mut self, bytes: &mut [u8], range: std::ops::Range<usize>) {
        if self.next(4) == 0 {
            let cut = range.start + self.next(range.len());
            bytes[cut..range.end].fill(0);
            return;
        }
        for _ in 0..1 + self.next(4) {
            let at = range.start + self.next(range.len());
            bytes[at] = self.next(256) as u8;
        }
    }
}

/// Loads `count` mutations of the data of buffer view `view` of `path`: each must load or be
/// refused, never panic.
fn mutations_never_panic(path: &Path, view: usize, count: usize) -> (usize, usize) {
    let dir = fixture::temp_dir("mutated");
    let (json, bin) = split(path);
    let range = view_range(&json, view);
    let mut mutations = Mutations(0x9e37_79b9_7f4a_7c15);
    let (mut loaded, mut refused) = (0, 0);
    for i in 0..count {
        let mut mutated = bin.clone();
        mutations.apply(&mut mutated, range.clone());
        let file = rewrite(&dir, &format!("m{i}"), &json, &mutated);
        match load(&file) {
            Ok(_) => loaded += 1,
            Err(_) => refused += 1,
        }
    }
    (loaded, refused)
}

/// The view holding the Fox's Draco bitstream.
fn draco_view(json: &Value) -> usize {
    json["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"]
        .as_u64()
        .unwrap() as usize
}

/// A change made to a document's JSON.
type Edit = Box<dyn Fn(&mut Value)>;

#[test]
fn broken_draco_data_is_an_error_naming_the_primitive() {
    let dir = fixture::temp_dir("draco-broken");
    let (json, bin) = split(&data("fox-draco.glb"));
    const DRACO: &str = "/meshes/0/primitives/0/extensions/KHR_draco_mesh_compression";
    let position = json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap();
    let texcoord = json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]
        .as_u64()
        .unwrap();
    let indices = json["meshes"][0]["primitives"][0]["indices"]
        .as_u64()
        .unwrap();
    let cases: [(&str, Edit, &str); 7] = [
        (
            "view",
            Box::new(|j| *j.pointer_mut(&format!("{DRACO}/bufferView")).unwrap() = json!(999)),
            "buffer view 999 does not exist",
        ),
        (
            "id",
            Box::new(|j| {
                *j.pointer_mut(&format!("{DRACO}/attributes/POSITION"))
                    .unwrap() = json!(77)
            }),
            "POSITION's Draco attribute 77 is not in the data",
        ),
        (
            "count",
            Box::new(move |j| {
                let count = &mut j["accessors"][position as usize]["count"];
                *count = json!(count.as_u64().unwrap() + 1);
            }),
            "but the Draco data decodes",
        ),
        (
            "missing",
            Box::new(|j| {
                j.pointer_mut(&format!("{DRACO}/attributes"))
                    .unwrap()
                    .as_object_mut()
                    .unwrap()
                    .insert("TEXCOORD_3".into(), json!(0));
            }),
            "compresses attribute TEXCOORD_3, which the primitive does not have",
        ),
        (
            "short",
            Box::new(|j| {
                let view = draco_view(j);
                j["bufferViews"][view]["byteLength"] = json!(20);
            }),
            "its Draco data does not decode",
        ),
        (
            "components",
            Box::new(move |j| j["accessors"][texcoord as usize]["type"] = json!("VEC3")),
            "TEXCOORD_0's Draco attribute 1 has 2 components, but its accessor 2 has 3",
        ),
        (
            "indices",
            Box::new(move |j| j["accessors"][indices as usize]["count"] = json!(3)),
            "but the Draco data decodes 576 triangles (1728 indices)",
        ),
    ];
    for (name, edit, expected) in cases {
        let mut edited = json.clone();
        edit(&mut edited);
        let error = load_error(&rewrite(&dir, name, &edited, &bin));
        assert!(
            error.contains("mesh 0 primitive 0")
                && error.contains("KHR_draco_mesh_compression")
                && error.contains(expected),
            "{name}: {error}"
        );
    }
}

#[test]
fn mutated_draco_data_never_panics() {
    let path = data("fox-draco.glb");
    let (json, _) = split(&path);
    let (loaded, refused) = mutations_never_panic(&path, draco_view(&json), 300);
    println!("mutated Draco streams: {loaded} loaded, {refused} refused");
    assert!(refused > 0, "no mutation was refused");
}

/// Mean absolute difference of two RGBA8 images' colour channels, in 1/255 units.
fn mean_difference(a: &[u32], b: &[u32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let sum: u64 = a
        .iter()
        .zip(b)
        .flat_map(|(x, y)| {
            let (x, y) = (x.to_le_bytes(), y.to_le_bytes());
            (0..3).map(move |c| u64::from(x[c].abs_diff(y[c])))
        })
        .sum();
    sum as f64 / (a.len() * 3) as f64
}

/// BoxTextured's texture in `file`, written by an image codec through `extension`, against
/// the PNG: same size, texels within the codec's error, and rows the right way up (the error
/// against the PNG turned upside down is many times larger, so a flipped or garbled decode
/// fails).
fn decodes_like_the_png(file: &str, extension: &str, bound: f64) -> f64 {
    let Some(dir) = assets() else { return 0.0 };
    let original = load(&dir.join("BoxTextured/BoxTextured.glb")).unwrap();
    let compressed = load(&data(file)).unwrap();
    assert!(compressed.warnings.is_empty(), "{:?}", compressed.warnings);
    assert!(compressed.extensions_used.iter().any(|e| e == extension));
    let (png, decoded) = (&original.images[0], &compressed.images[0]);
    assert_eq!((decoded.width, decoded.height), (png.width, png.height));
    let error = mean_difference(&decoded.texels, &png.texels);
    let flipped: Vec<u32> = png
        .texels
        .chunks_exact(png.width as usize)
        .rev()
        .flatten()
        .copied()
        .collect();
    let flipped_error = mean_difference(&decoded.texels, &flipped);
    println!("{file}: mean error {error:.2}/255, {flipped_error:.2} against the flipped PNG");
    assert!(error < bound, "{file}: mean error {error}/255");
    assert!(
        flipped_error > 4.0 * error,
        "{file}: {flipped_error} flipped"
    );
    // The material samples it where the PNG was.
    let slot = crate::scene::TextureSlot::BaseColor;
    assert!(compressed.materials[0].texture(slot).is_some());
    error
}

/// Basis Universal in ETC1S mode (BasisLZ). Measured: 1.91/255 (52.9 against the flipped PNG).
#[test]
fn etc1s_textures_transcode_like_the_png() {
    decodes_like_the_png("box-textured-etc1s.glb", "KHR_texture_basisu", 4.0);
}

/// Measured: 0.16/255, with Zstandard supercompression undone.
#[test]
fn uastc_textures_transcode_like_the_png() {
    let uastc = decodes_like_the_png("box-textured-uastc.glb", "KHR_texture_basisu", 0.5);
    let etc1s = decodes_like_the_png("box-textured-etc1s.glb", "KHR_texture_basisu", 4.0);
    // UASTC is the higher-quality mode: a transcode that ignored the mode would not show it.
    assert!(uastc < etc1s, "UASTC {uastc} against ETC1S {etc1s}");
}

/// Lossy WebP from libwebp (quality 80), through `image`'s decoder: the lossless round trip
/// in `attributes.rs` checks the format against bounce's own encoder, this one against
/// Google's. Measured: 1.20/255 (53.4 against the flipped PNG; 11.3 against texels that
/// had been converted by the PNG's ICC profile, which glTF says to ignore).
#[test]
fn lossy_webp_textures_decode_like_the_png() {
    decodes_like_the_png("box-textured-webp.glb", "EXT_texture_webp", 2.5);
}

/// The view holding the (only) image.
fn image_view(json: &Value) -> usize {
    json["images"][0]["bufferView"].as_u64().unwrap() as usize
}

#[test]
fn a_broken_ktx2_image_is_an_error_or_its_fallback_is_shown() {
    let dir = fixture::temp_dir("ktx2-broken");
    let (json, bin) = split(&data("box-textured-etc1s.glb"));
    let view = image_view(&json);
    let mut short = json.clone();
    short["bufferViews"][view]["byteLength"] = json!(60);
    let error = load_error(&rewrite(&dir, "short", &short, &bin));
    assert!(
        error.contains("image 'CesiumLogoFlat.png': cannot decode its KTX2 data"),
        "{error}"
    );
    // With a PNG as the texture's own source (and the extension optional), the PNG stands in.
    let colour = [9, 99, 199, 255];
    let mut png = Vec::new();
    image::RgbaImage::from_pixel(2, 2, image::Rgba(colour))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let png = format!("data:image/png;base64,{}", fixture::base64(&png));
    let mut fallback = short;
    fallback["images"]
        .as_array_mut()
        .unwrap()
        .push(json!({"uri": png}));
    fallback["textures"][0]["source"] = json!(1);
    fallback
        .as_object_mut()
        .unwrap()
        .remove("extensionsRequired");
    let scene = load(&rewrite(&dir, "fallback", &fallback, &bin)).unwrap();
    assert!(
        scene.warnings.iter().any(|w| w.contains(
            "its KHR_texture_basisu image 0 could not be used (image 'CesiumLogoFlat.png': \
             cannot decode its KTX2 data: its data format descriptor (bytes 104 + 44) lies past \
             its end (60 bytes)); showing its fallback image 1"
        )),
        "{:?}",
        scene.warnings
    );
    assert_eq!(scene.images.len(), 1);
    assert_eq!(scene.images[0].texels, [u32::from_le_bytes(colour); 4]);
}

/// The KTX2 file of `file`, with `patch` applied at byte `at` of it, as loading reports it.
fn ktx2_patched_error(dir: &Path, file: &str, at: usize, patch: &[u8]) -> String {
    let (json, mut bin) = split(&data(file));
    let range = view_range(&json, image_view(&json));
    bin[range.start + at..range.start + at + patch.len()].copy_from_slice(patch);
    load_error(&rewrite(dir, "patched", &json, &bin))
}

/// A damaged KTX2 header is refused before the transcoder reads it, naming the field: the
/// transcoder trusts the header's offsets and sizes, and an offset near 2^64 made it index
/// out of bounds (a panic), a UASTC level's declared size made it allocate freely.
#[test]
fn damaged_ktx2_headers_are_errors_naming_the_field() {
    let dir = fixture::temp_dir("ktx2-header");
    let etc1s = "box-textured-etc1s.glb";
    let uastc = "box-textured-uastc.glb";
    let far = u64::MAX - 8;
    let cases: [(&str, usize, Vec<u8>, &str); 9] = [
        (
            etc1s,
            12,
            37u32.to_le_bytes().to_vec(),
            "its vkFormat is 37",
        ),
        (
            etc1s,
            28,
            4u32.to_le_bytes().to_vec(),
            "it has depth 4, 0 layers and 1 faces",
        ),
        (
            etc1s,
            36,
            6u32.to_le_bytes().to_vec(),
            "it has depth 0, 0 layers and 6 faces",
        ),
        (etc1s, 20, 0u32.to_le_bytes().to_vec(), "it is 0x256 texels"),
        (
            etc1s,
            40,
            30u32.to_le_bytes().to_vec(),
            "it declares 30 levels",
        ),
        (
            etc1s,
            64,
            far.to_le_bytes().to_vec(),
            "its supercompression global data (bytes 18446744073709551607",
        ),
        (etc1s, 80, far.to_le_bytes().to_vec(), "its level 0 (bytes"),
        (
            etc1s,
            44,
            2u32.to_le_bytes().to_vec(),
            "supercompression scheme 2 does not fit",
        ),
        (
            uastc,
            96,
            (1u64 << 40).to_le_bytes().to_vec(),
            "its level 0 holds 1099511627776 bytes of UASTC blocks, not the 65536",
        ),
    ];
    for (file, at, patch, cause) in cases {
        let error = ktx2_patched_error(&dir, file, at, &patch);
        assert!(
            error.contains("cannot decode its KTX2 data") && error.contains(cause),
            "{file} at {at}: {error}"
        );
    }
}

#[test]
fn mutated_compressed_images_never_panic() {
    for file in [
        "box-textured-etc1s.glb",
        "box-textured-uastc.glb",
        "box-textured-webp.glb",
    ] {
        let path = data(file);
        let (json, _) = split(&path);
        let (loaded, refused) = mutations_never_panic(&path, image_view(&json), 200);
        println!("{file}: mutated images {loaded} loaded, {refused} refused");
        assert!(refused > 0, "{file}: no mutation was refused");
    }
}
