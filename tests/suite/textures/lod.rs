//! Texture level of detail end to end: a checkerboard seen from afar reads the mip level its
//! footprint covers, so one sample per pixel already shows its mean instead of sparkling; the
//! level follows the footprint (the UVs' density and KHR_texture_transform's scale alike); and
//! a magnified texture renders exactly as it did without mip maps.

use serde_json::json;

use super::plane::{Plane, Texels};
use super::reference::{render_albedo_with, REPEAT};
use crate::common;
use bounce::render::{self, PreparedScene, RenderSettings};

const SIZE: u32 = 32;

/// A checkerboard of `block`-texel squares, black and white, `size`² texels (sRGB colour).
fn checkerboard(size: u32, block: u32) -> Texels {
    let mut texels = Vec::new();
    for y in 0..size {
        for x in 0..size {
            let white = (x / block + y / block) % 2 == 0;
            let c = if white { 255 } else { 0 };
            texels.push([c, c, c, 255]);
        }
    }
    Texels {
        width: size,
        height: size,
        texels,
    }
}

/// The plane of plane.rs with a 64² checkerboard of `block`-texel squares repeated `repeat`
/// times across it, by its UVs or (with `by_transform`) by KHR_texture_transform's scale.
fn checker_plane(block: u32, repeat: f32, by_transform: bool) -> Plane {
    let mut plane = Plane::new(checkerboard(64, block));
    plane.sampler = json!({"wrapS": REPEAT, "wrapT": REPEAT});
    if by_transform {
        plane.texture_info =
            json!({"extensions": {"KHR_texture_transform": {"scale": [repeat, repeat]}}});
        plane.extensions_used = vec!["KHR_texture_transform"];
    } else {
        plane.uv0 = [[0.0, repeat], [repeat, repeat], [0.0, 0.0]];
    }
    plane
}

/// The mean and the standard deviation over the pixels of the albedo's red channel.
fn mean_and_spread(albedo: &[[f32; 3]]) -> (f64, f64) {
    let n = albedo.len() as f64;
    let mean = albedo.iter().map(|a| f64::from(a[0])).sum::<f64>() / n;
    let var = albedo
        .iter()
        .map(|a| (f64::from(a[0]) - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean, var.sqrt())
}

fn albedo_of(test: &str, plane: &Plane, spp: u32, texture_lod: bool) -> Vec<[f32; 3]> {
    let dir = common::temp_dir(test);
    render_albedo_with(&plane.write(&dir, "plane"), SIZE, spp, texture_lod).0
}

// The view: a pixel spans 2 tan(0.25) · 3 / 32 = 0.048 units of the plane at its centre (a
// little more towards the corners). The plane is 2 units wide, so with the texture repeated r
// times a pixel covers 0.048 · 64 r / 2 = 1.53 r texels: lambda = log2(1.53 r).

#[test]
fn a_distant_checkerboard_shows_its_mean_at_one_sample_per_pixel() {
    // One-texel squares repeated 8 times: lambda = 3.6, far below the squares. Every level
    // from 1 on is uniform grey: linear 0.5, stored as sRGB code 188 (0.503).
    let plane = checker_plane(1, 8.0, false);
    let (mean, spread) = mean_and_spread(&albedo_of("lod-distant", &plane, 1, true));
    println!("filtered, 1 spp: mean {mean:.4}, spread over pixels {spread:.2e}");
    // One sRGB code step near 188 is 0.0057 in linear light.
    assert!((mean - 0.5029).abs() < 0.006, "mean {mean}");
    assert!(spread < 0.006, "filtered pixels differ by {spread}");
    // Unfiltered, each sample reads one spot of the base level: the pixels sparkle, and only
    // many samples bring them to the same mean.
    let (raw_mean, raw_spread) = mean_and_spread(&albedo_of("lod-distant-raw", &plane, 1, false));
    println!("unfiltered, 1 spp: mean {raw_mean:.4}, spread over pixels {raw_spread:.2e}");
    assert!(
        raw_spread > 0.15,
        "unfiltered pixels differ by only {raw_spread}"
    );
    let (converged, _) = mean_and_spread(&albedo_of("lod-distant-64", &plane, 64, false));
    println!("unfiltered, 64 spp: mean {converged:.4}");
    // The box-filtered levels keep the linear mean (0.5 exactly, to the stored code).
    assert!(
        (converged - mean).abs() < 0.01,
        "{converged} against {mean}"
    );
}

#[test]
fn the_level_follows_the_footprint_in_texels() {
    // Four-texel squares: levels 0 to 2 keep a checkerboard, from level 3 on it is uniform.
    for by_transform in [false, true] {
        // lambda = 3.6: levels 3 and 4, uniform.
        let far = checker_plane(4, 8.0, by_transform);
        let (_, spread) = mean_and_spread(&albedo_of("lod-level-far", &far, 1, true));
        println!("transform {by_transform}, r = 8: spread {spread:.2e}");
        assert!(spread < 0.006, "r = 8 ({by_transform}): spread {spread}");
        // lambda = 1.6: levels 1 and 2, still squares of 2 and 1 texels.
        let near = checker_plane(4, 2.0, by_transform);
        let (_, spread) = mean_and_spread(&albedo_of("lod-level-near", &near, 1, true));
        println!("transform {by_transform}, r = 2: spread {spread:.2e}");
        assert!(spread > 0.1, "r = 2 ({by_transform}): spread {spread}");
    }
}

#[test]
fn a_magnified_texture_renders_as_without_mip_maps() {
    // Eight texels across the plane: 0.19 texels per pixel, lambda < 0, the base level.
    let plane = checker_plane(1, 0.125, false);
    let dir = common::temp_dir("lod-magnified");
    let prepared = PreparedScene::load(&plane.write(&dir, "plane")).unwrap();
    let image = |texture_lod: bool| {
        let settings = RenderSettings {
            width: Some(SIZE),
            height: Some(SIZE),
            spp: 4,
            max_bounces: 2,
            background: [1.0, 1.0, 1.0],
            texture_lod,
            ..RenderSettings::default()
        };
        let context = common::gpu();
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
            .unwrap()
            .0
            .pixels
    };
    let (filtered, raw) = (image(true), image(false));
    assert!(filtered.iter().any(|p| p[0] > 0.1) && filtered.iter().any(|p| p[0] < 0.05));
    assert!(
        filtered == raw,
        "a magnified texture changed with mip maps on"
    );
}
