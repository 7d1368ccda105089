//! The albedo AOV of a textured plane facing the camera reproduces the texture: texels exactly
//! under nearest filtering, the bilinear formula under linear filtering, after sRGB decoding;
//! for every wrap mode, KHR_texture_transform, TEXCOORD_1, COLOR_0, PNG and JPEG, and images
//! stored externally, in a buffer view or as a data URI.

use serde_json::json;

use super::plane::{Encoding, Plane, Storage, Texels};
use super::reference::{
    check_albedo, plane_albedo, render_albedo, CLAMP_TO_EDGE, IDENTITY, LINEAR, MIRRORED_REPEAT,
    NEAREST, REPEAT,
};
use crate::common;

const SIZE: u32 = 32;
const SPP: u32 = 4;

/// Renders `plane` and checks it against the model; returns the albedo image.
fn check(test: &str, plane: &Plane, set: u32, transform: [[f64; 3]; 2]) -> Vec<[f32; 3]> {
    let dir = common::temp_dir(test);
    let path = plane.write(&dir, "plane");
    let (albedo, prepared) = render_albedo(&path, SIZE, SPP);
    // The model's image is what a decoder makes of the stored bytes (JPEG is lossy).
    let texels = Texels::decode(&plane.image.encode(plane.encoding));
    check_albedo(
        test,
        &albedo,
        &prepared,
        SIZE,
        SPP,
        &plane_albedo(plane, &texels, set, transform),
    );
    albedo
}

#[test]
fn nearest_filtering_reproduces_the_texels() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": NEAREST});
    let albedo = check("tex-nearest", &plane, 0, IDENTITY);
    // Away from texel edges a pixel is one texel, sRGB-decoded, exactly as the PNG holds it:
    // the centre pixel of the view sees UV (0.5, 0.5), inside texel (2, 2).
    let t = plane.image.texels[2 * 4 + 2];
    let decode = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let centre = albedo[(SIZE / 2 * SIZE + SIZE / 2) as usize];
    for c in 0..3 {
        assert!(
            (f64::from(centre[c]) - decode(t[c])).abs() < 1e-6,
            "{centre:?} vs {t:?}"
        );
    }
}

#[test]
fn bilinear_filtering_matches_the_formula() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.storage = Storage::BufferView;
    plane.sampler = json!({"magFilter": LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE});
    let albedo = check("tex-bilinear", &plane, 0, IDENTITY);
    // Bilinear filtering blends: the image has more distinct values than the texture's 16.
    let mut values: Vec<u32> = albedo.iter().map(|a| a[0].to_bits()).collect();
    values.sort_unstable();
    values.dedup();
    assert!(values.len() > 100, "only {} distinct values", values.len());
}

#[test]
fn every_wrap_mode_outside_the_unit_square() {
    // UVs from -1.3 to 2.3 across the square (about -1 to 2 in view).
    let uv0 = [[-1.3, 2.3], [2.3, 2.3], [-1.3, -1.3]];
    for (wrap_s, wrap_t, filter) in [
        (REPEAT, REPEAT, NEAREST),
        (MIRRORED_REPEAT, MIRRORED_REPEAT, NEAREST),
        (CLAMP_TO_EDGE, CLAMP_TO_EDGE, NEAREST),
        (CLAMP_TO_EDGE, MIRRORED_REPEAT, NEAREST),
        // Linear filtering across the seams of each mode.
        (REPEAT, MIRRORED_REPEAT, LINEAR),
        (CLAMP_TO_EDGE, REPEAT, LINEAR),
    ] {
        let mut plane = Plane::new(Texels::distinct(3, 2));
        plane.uv0 = uv0;
        plane.sampler = json!({"magFilter": filter, "wrapS": wrap_s, "wrapT": wrap_t});
        check(
            &format!("tex-wrap-{wrap_s}-{wrap_t}-{filter}"),
            &plane,
            0,
            IDENTITY,
        );
    }
}

#[test]
fn texture_transform_offsets_rotates_and_scales() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.storage = Storage::DataUri;
    plane.sampler = json!({"magFilter": NEAREST});
    let (offset, rotation, scale) = ([0.25, -0.1], 0.4f64, [1.5, 0.75]);
    plane.texture_info = json!({"extensions": {"KHR_texture_transform":
        {"offset": offset, "rotation": rotation, "scale": scale}}});
    plane.extensions_used = vec!["KHR_texture_transform"];
    // The extension's T * R * S, with the rotation matrix of its example (a counter-clockwise
    // UV rotation: u' = cos u + sin v, v' = -sin u + cos v).
    let (s, c) = rotation.sin_cos();
    let transform = [
        [c * scale[0], s * scale[1], offset[0]],
        [-s * scale[0], c * scale[1], offset[1]],
    ];
    check("tex-transform", &plane, 0, transform);
}

#[test]
fn texcoord_1_selects_the_second_uv_set() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": NEAREST});
    // Set 0 sees one texel only; set 1 maps the image (mirrored left-right).
    plane.uv0 = [[0.1, 0.1], [0.1, 0.1], [0.1, 0.1]];
    plane.uv1 = Some([[1.0, 1.0], [0.0, 1.0], [1.0, 0.0]]);
    plane.texture_info = json!({"texCoord": 1});
    let albedo = check("tex-uv1", &plane, 1, IDENTITY);
    let first = albedo[0];
    assert!(albedo.iter().any(|a| a != &first), "set 0 was used");
}

#[test]
fn color_0_and_the_factor_modulate_the_texture() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": NEAREST});
    plane.base_color_factor = [0.5, 1.0, 0.8, 1.0];
    // Corner (1, 1) gets c1 + c3 - c0 = (255, 125, 200, 255), within range.
    plane.colors = Some([
        [40, 200, 100, 255],
        [255, 75, 150, 255],
        [40, 250, 150, 255],
    ]);
    check("tex-color0", &plane, 0, IDENTITY);
}

#[test]
fn jpeg_images_match_their_decoded_texels() {
    let mut plane = Plane::new(Texels::distinct(8, 8));
    plane.encoding = Encoding::Jpeg;
    plane.sampler = json!({"magFilter": NEAREST});
    check("tex-jpeg", &plane, 0, IDENTITY);
    plane.storage = Storage::BufferView;
    plane.sampler = json!({"magFilter": LINEAR});
    check("tex-jpeg-view", &plane, 0, IDENTITY);
}

#[test]
fn external_embedded_and_data_uri_images_render_alike() {
    let mut plane = Plane::new(Texels::distinct(4, 4));
    plane.sampler = json!({"magFilter": LINEAR, "wrapS": MIRRORED_REPEAT});
    let mut images = Vec::new();
    for storage in [Storage::External, Storage::BufferView, Storage::DataUri] {
        plane.storage = storage;
        images.push(check(&format!("tex-{storage:?}"), &plane, 0, IDENTITY));
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
}
