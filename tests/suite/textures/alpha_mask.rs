//! alphaMode MASK seen by camera rays: a textured square in front of the background shows the
//! background exactly where baseColorFactor.a × baseColorTexture.a × COLOR_0.a is below
//! alphaCutoff, checked sample by sample at the points the kernel's camera rays hit.

use bounce::render::{self, PreparedScene, RenderSettings};
use serde_json::json;

use super::plane::{Plane, Texels};
use super::reference::{check_albedo, sample, NEAREST};
use crate::common;

const SIZE: u32 = 64;
const SPP: u32 = 4;
const CUTOFF: f64 = 0.5;
/// What the square emits where it is kept, and the background seen through its holes.
const EMISSION: [f64; 3] = [1.0, 0.5, 0.0];
const BACKGROUND: [f32; 3] = [0.0, 0.25, 1.0];
/// Coverages this close to the cutoff may land on either side after the kernel's f32
/// rounding (texel alphas are n / 255, COLOR_0 is interpolated in f32 from unorm16).
const COVERAGE_SLACK: f64 = 1e-4;
/// Hit points move by f32 rounding; a sample this close to a texel edge may land on either side.
const POSITION_SLACK: f64 = 1e-4;

/// A 4 x 4 alpha pattern with values on both sides of the cutoff, two of them one 8-bit step
/// either side of it (127 / 255 < 0.5 <= 128 / 255), so `>=` against `<` shows.
fn alpha_checker() -> Texels {
    const ALPHAS: [u8; 4] = [0, 255, 127, 128];
    let mut texels = Vec::new();
    for y in 0..4 {
        for x in 0..4 {
            texels.push([200, 200, 200, ALPHAS[(x + y) % 4]]);
        }
    }
    Texels {
        width: 4,
        height: 4,
        texels,
    }
}

/// A MASK square emitting `EMISSION`, its coverage from the alpha checker.
fn cutout_plane() -> Plane {
    let mut plane = Plane::new(alpha_checker());
    plane.sampler = json!({"magFilter": NEAREST, "minFilter": NEAREST});
    plane.material = json!({"alphaMode": "MASK", "alphaCutoff": CUTOFF,
        "emissiveFactor": EMISSION});
    plane
}

/// Renders the plane's radiance (camera rays only) and checks every pixel against the mean of
/// what its samples must see: the emission where the coverage is at least the cutoff, the
/// background elsewhere.
fn check_cutout(what: &str, plane: &Plane) {
    let dir = common::temp_dir(&format!("alpha-mask-{what}"));
    let prepared = PreparedScene::load(&plane.write(&dir, "cutout")).unwrap();
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: SPP,
        max_bounces: 0,
        background: BACKGROUND,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, _) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    drop(context);
    let radiance: Vec<[f32; 3]> = image.pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();

    let factor = f64::from(plane.base_color_factor[3]);
    let coverage = |x: f64, y: f64| {
        let texel = sample(&plane.image, &plane.sampler, plane.uv_at(0, x, y), false);
        factor * texel[3] * plane.color_at(x, y)[3]
    };
    let background = BACKGROUND.map(f64::from);
    let model = |x: f64, y: f64| {
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for dx in [-POSITION_SLACK, 0.0, POSITION_SLACK] {
            for dy in [-POSITION_SLACK, 0.0, POSITION_SLACK] {
                let c = coverage(x + dx, y + dy);
                let outcomes = [c + COVERAGE_SLACK >= CUTOFF, c - COVERAGE_SLACK >= CUTOFF];
                for keep in outcomes {
                    let v = if keep { EMISSION } else { background };
                    for ch in 0..3 {
                        lo[ch] = lo[ch].min(v[ch]);
                        hi[ch] = hi[ch].max(v[ch]);
                    }
                }
            }
        }
        (lo, hi)
    };
    check_albedo(what, &radiance, &prepared, SIZE, SPP, &model);
    // The pattern must show both: a square entirely kept or entirely cut tests nothing.
    let (mut holes, mut kept) = (0usize, 0usize);
    for p in &radiance {
        let is_hole = p.iter().zip(&BACKGROUND).all(|(a, b)| a == b);
        let is_kept = p.iter().zip(&EMISSION).all(|(a, b)| f64::from(*a) == *b);
        holes += usize::from(is_hole);
        kept += usize::from(is_kept);
    }
    println!("{what}: {holes} pixels see the background only, {kept} the square only");
    let least = (SIZE * SIZE / 16) as usize;
    assert!(
        holes > least && kept > least,
        "{what}: {holes} holes, {kept} kept"
    );
}

#[test]
fn mask_cuts_out_where_the_texture_alpha_is_below_the_cutoff() {
    check_cutout("texture", &cutout_plane());
}

#[test]
fn mask_multiplies_the_texture_alpha_by_the_factor_alpha() {
    let mut plane = cutout_plane();
    // 0.8 × 128/255 < 0.5: texels kept by the texture alone are cut.
    plane.base_color_factor = [1.0, 1.0, 1.0, 0.8];
    check_cutout("factor", &plane);
}

#[test]
fn mask_multiplies_the_texture_alpha_by_the_vertex_alpha() {
    let mut plane = cutout_plane();
    // COLOR_0 alpha falls from 1 at x = -1 to 0 at x = 1 (0 at the fourth corner too).
    plane.colors = Some([
        [255, 255, 255, 255],
        [255, 255, 255, 0],
        [255, 255, 255, 255],
    ]);
    check_cutout("vertex-colour", &plane);
}

/// Which triangles traversal alpha-tests: those whose coverage can fall below what their
/// mode keeps; a constant coverage that always passes costs traversal nothing.
#[test]
fn only_materials_whose_coverage_can_cut_are_alpha_tested() {
    use bounce::gpu_types::{TRIANGLE_ALPHA_TESTED, TRIANGLE_OPAQUE};
    use bounce::scene::{AlphaMode, Material, TextureRef, TextureSlot};
    use glam::Vec3;

    let material = |mode, alpha, textured: bool| {
        let mut m = Material {
            alpha_mode: mode,
            alpha,
            alpha_cutoff: 0.5,
            ..Material::default()
        };
        if textured {
            m.textures[TextureSlot::BaseColor as usize] = Some(TextureRef {
                texture: 0,
                texcoord: 0,
                transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                srgb: true,
            });
        }
        m
    };
    // (material, expected p0.w)
    let cases = [
        (material(AlphaMode::Opaque, 0.1, true), TRIANGLE_OPAQUE),
        (material(AlphaMode::Mask, 0.5, false), TRIANGLE_OPAQUE),
        (material(AlphaMode::Mask, 0.4, false), TRIANGLE_ALPHA_TESTED),
        (material(AlphaMode::Mask, 1.0, true), TRIANGLE_ALPHA_TESTED),
        (material(AlphaMode::Blend, 1.0, false), TRIANGLE_OPAQUE),
        (
            material(AlphaMode::Blend, 0.9, false),
            TRIANGLE_ALPHA_TESTED,
        ),
        (material(AlphaMode::Blend, 1.0, true), TRIANGLE_ALPHA_TESTED),
    ];
    let triangles = (0..cases.len())
        .map(|i| {
            let x = i as f32 * 2.0;
            [
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 1.0, 0.0, 0.0),
                Vec3::new(x, 1.0, 0.0),
            ]
        })
        .collect();
    let mut scene = common::scene_of_triangles(triangles);
    scene.materials = cases.iter().map(|(m, _)| m.clone()).collect();
    scene.triangle_materials = (0..cases.len() as u32).collect();
    let prepared = PreparedScene::from_scene(scene, std::time::Duration::ZERO);
    for (leaf, verts) in prepared.arrays.verts.iter().enumerate() {
        let original = prepared.bvh.order[leaf] as usize;
        let (m, expected) = &cases[original];
        assert_eq!(
            verts.p0[3], *expected,
            "{:?} alpha {}",
            m.alpha_mode, m.alpha
        );
    }
}
