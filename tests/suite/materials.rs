//! The glTF BSDF in the renderer: a rough white metal sphere (base colour 1, metallic 1) in a
//! white furnace (uniform background 1). The sphere is convex, so every path that meets it
//! reflects once and escapes: a pixel's expected value is the BSDF's directional albedo at
//! the angle the camera sees it under. With energy compensation that albedo is 1 within 2% at
//! every roughness; without it (`energy_compensation: false`, the specification's model) it
//! is the single-scattering albedo E(mu), which an independent f64 quadrature
//! (bsdf::albedo_table::albedo) predicts pixel by pixel.

use bounce::bvh::Ray;
use bounce::output::Image;
use bounce::render::{self, PreparedScene, RenderSettings};

use crate::bsdf::albedo_table;
use crate::common;
use crate::furnace::pixel_ray;

const SIZE: u32 = 40;
const SPP: u32 = 16;
const ROUGHNESS: [f32; 4] = [0.05, 0.3, 0.6, 1.0];

/// The bundled furnace (a unit sphere at the origin) with the sphere's material replaced.
pub(crate) fn furnace_with(name: &str, material: serde_json::Value) -> PreparedScene {
    let text = std::fs::read_to_string(common::scene_path("furnace.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["materials"][0] = material;
    json["extensionsUsed"] = serde_json::json!([
        "KHR_materials_transmission",
        "KHR_materials_volume",
        "KHR_materials_ior",
        "KHR_materials_anisotropy"
    ]);
    let dir = common::temp_dir(name);
    let path = dir.join("furnace.gltf");
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    PreparedScene::load(&path).unwrap()
}

/// A white metal of the given roughness.
fn metal_furnace(roughness: f32) -> PreparedScene {
    let material = serde_json::json!({
        "name": "white metal",
        "pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
            "metallicFactor": 1.0,
            "roughnessFactor": roughness,
        }
    });
    furnace_with(&format!("metal-furnace-{roughness}"), material)
}

pub(crate) fn render(prepared: &PreparedScene, seed: u32, energy_compensation: bool) -> Image {
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: SPP,
        seed,
        background: [1.0; 3],
        energy_compensation,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

/// At a 3x3 grid of points in pixel (x, y): the cosine between the view direction and the
/// sphere's normal, and the length of the chord the ray would travel inside the mesh if it
/// went straight on; None unless the sphere covers all of them (traced on the CPU).
#[derive(Clone, Copy)]
pub(crate) struct ViewPoint {
    cosine: f64,
    chord: f64,
}

fn view_points(prepared: &PreparedScene, x: u32, y: u32) -> Option<Vec<ViewPoint>> {
    let mut cosines = Vec::new();
    for dy in [1.0 / 6.0, 0.5, 5.0 / 6.0] {
        for dx in [1.0 / 6.0, 0.5, 5.0 / 6.0] {
            let ray = pixel_ray(prepared, SIZE, x as f32 + dx, y as f32 + dy);
            let (camera_position, dir) = (ray.origin, ray.dir);
            let hit = prepared.bvh.intersect(&prepared.scene.positions, &ray)?;
            let entry = camera_position + dir * hit.t;
            let normal = entry.normalize();
            let step = 1e-4;
            let inside = Ray {
                origin: entry + dir * step,
                dir,
                tmax: f32::MAX,
            };
            let exit = prepared.bvh.intersect(&prepared.scene.positions, &inside)?;
            cosines.push(ViewPoint {
                cosine: f64::from(-normal.dot(dir)),
                chord: f64::from(step + exit.t),
            });
        }
    }
    Some(cosines)
}

/// E(mu) of a white GGX metal, linear between 65 nodes of an f64 quadrature.
fn single_scattering_albedo(roughness: f32) -> impl Fn(f64) -> f64 {
    let alpha = albedo_table::alpha(f64::from(roughness));
    let nodes: Vec<f64> = (0..=64)
        .map(|i| albedo_table::albedo(i as f64 / 64.0, alpha, 1e-6)[0])
        .collect();
    move |mu: f64| {
        let x = mu.clamp(0.0, 1.0) * 64.0;
        let i = (x.floor() as usize).min(63);
        let t = x - i as f64;
        nodes[i] * (1.0 - t) + nodes[i + 1] * t
    }
}

/// The sphere's pixels seen at cos theta >= 0.2 (where E is smooth enough for a pixel's
/// average to be the average of its 3x3 point values), in bins of 0.1 in cos theta at the
/// pixel centre: per bin (rendered mean, its standard error, expected mean from `expect`).
/// Bins rather than pixels, because one pixel's error from two renders is a poor estimate of
/// its noise. The sphere's faceting and the 9-point average add ~1e-3.
pub(crate) fn sphere_bins(
    prepared: &PreparedScene,
    energy_compensation: bool,
    expect: impl Fn(ViewPoint) -> f64,
) -> Vec<(f64, f64, f64)> {
    let a = render(prepared, 1, energy_compensation);
    let b = render(prepared, 2, energy_compensation);
    // Per bin: sum of values, sum of squared half-differences, sum of expected values, count.
    let mut bins = [[0.0f64; 4]; 8];
    for y in 0..SIZE {
        for x in 0..SIZE {
            let Some(cosines) = view_points(prepared, x, y) else {
                continue;
            };
            if cosines.iter().any(|c| c.cosine < 0.2) {
                continue;
            }
            let bin = (((cosines[4].cosine - 0.2) / 0.1) as usize).min(7);
            let expected = cosines.iter().map(|&c| expect(c)).sum::<f64>() / cosines.len() as f64;
            let (pa, pb) = (a.get(x, y), b.get(x, y));
            // Green stands for all three: the material and the background are grey.
            let value = 0.5 * f64::from(pa[1] + pb[1]);
            let half_difference = 0.5 * f64::from(pa[1] - pb[1]);
            let sums = &mut bins[bin];
            sums[0] += value;
            sums[1] += half_difference * half_difference;
            sums[2] += expected;
            sums[3] += 1.0;
        }
    }
    let pixels: f64 = bins.iter().map(|b| b[3]).sum();
    assert!(pixels > 300.0, "only {pixels} sphere pixels");
    bins.iter()
        .filter(|b| b[3] >= 8.0)
        .map(|[value, squares, expected, n]| (value / n, squares.sqrt() / n, expected / n))
        .collect()
}

/// How far the worst bin lies from its expected value beyond 4 standard errors (0 if none).
fn worst_excess(bins: &[(f64, f64, f64)]) -> f64 {
    bins.iter()
        .map(|(value, sigma, expected)| ((value - expected).abs() - 4.0 * sigma).max(0.0))
        .fold(0.0, f64::max)
}

/// The bins as "rendered/expected".
fn describe(bins: &[(f64, f64, f64)]) -> Vec<String> {
    bins.iter()
        .map(|(value, _, expected)| format!("{value:.5}/{expected:.5}"))
        .collect()
}

#[test]
fn a_rough_white_metal_sphere_vanishes_in_the_furnace_with_energy_compensation() {
    for roughness in ROUGHNESS {
        let bins = sphere_bins(&metal_furnace(roughness), true, |_| 1.0);
        let worst = worst_excess(&bins);
        let values = describe(&bins);
        println!("roughness {roughness}: bins {values:?}, worst excess over 4 sigma {worst:.4}");
        assert!(
            worst <= 0.02,
            "roughness {roughness}: {values:?} is {worst} beyond 2% of 1 (+4 sigma)"
        );
    }
}

#[test]
fn without_energy_compensation_the_metal_loses_what_single_scattering_loses() {
    let mut centre = Vec::new();
    for roughness in ROUGHNESS {
        let e = single_scattering_albedo(roughness);
        let bins = sphere_bins(&metal_furnace(roughness), false, |p| e(p.cosine));
        let worst = worst_excess(&bins);
        let pairs = describe(&bins);
        println!("roughness {roughness}: bins (rendered/E) {pairs:?}, worst excess {worst:.4}");
        assert!(
            worst <= 3e-3,
            "roughness {roughness}: {pairs:?} is {worst} from E beyond 4 sigma"
        );
        centre.push(bins.last().unwrap().0);
    }
    // The loss grows with roughness: about two thirds at roughness 1, normal incidence.
    assert!(centre.windows(2).all(|w| w[1] < w[0]), "{centre:?}");
    assert!(centre[3] < 0.85, "{centre:?}");
}

/// A smooth clear glass sphere (transmission 1, ior 1.5, roughness 0), with a volume or
/// thin-walled: a lossless dielectric, so in the furnace every pixel is 1 in expectation.
#[test]
fn a_clear_glass_sphere_vanishes_in_the_furnace() {
    for (name, volume) in [("glass volume", true), ("thin glass", false)] {
        let mut extensions = serde_json::json!({
            "KHR_materials_transmission": {"transmissionFactor": 1.0},
            "KHR_materials_ior": {"ior": 1.5}
        });
        if volume {
            extensions["KHR_materials_volume"] = serde_json::json!({"thicknessFactor": 2.0});
        }
        let material = serde_json::json!({
            "name": name,
            "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.0},
            "extensions": extensions
        });
        let prepared = furnace_with(&format!("glass-furnace-{volume}"), material);
        let bins = sphere_bins(&prepared, true, |_| 1.0);
        let worst = worst_excess(&bins);
        let values = describe(&bins);
        println!("{name}: bins {values:?}, worst excess over 4 sigma {worst:.5}");
        assert!(
            worst <= 1e-3,
            "{name}: {values:?} is {worst} from 1 beyond 4 sigma"
        );
    }
}

/// Beer-Lambert: an index-matched (ior 1) clear sphere with a volume that keeps the fraction
/// c of light per unit length bends nothing and reflects nothing, so a camera ray through it
/// brings back c^L of the white background, L the chord it travels inside. (The renderer
/// refracts with ior 1.001 there, which lengthens grazing chords by ~0.5%.)
#[test]
fn light_through_an_absorbing_volume_follows_beer_lambert() {
    let colour = [0.5f64, 0.25, 0.8];
    let material = serde_json::json!({
        "name": "absorbing",
        "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.0},
        "extensions": {
            "KHR_materials_transmission": {"transmissionFactor": 1.0},
            "KHR_materials_ior": {"ior": 1.0},
            "KHR_materials_volume": {
                "thicknessFactor": 2.0,
                "attenuationColor": colour,
                "attenuationDistance": 1.0
            }
        }
    });
    let prepared = furnace_with("beer-lambert", material);
    // The chord is traced through the mesh on the CPU (about 2 cos theta for a ray entering
    // the unit sphere at angle theta to the normal). Green (c = 0.25) absorbs most.
    let bins = sphere_bins(&prepared, true, |p| colour[1].powf(p.chord));
    let worst = worst_excess(&bins);
    let pairs = describe(&bins);
    println!("Beer-Lambert: bins (rendered/expected) {pairs:?}, worst excess {worst:.4}");
    // Faceting of the sphere and the 9-point pixel average: ~1e-3.
    assert!(
        worst <= 2e-3,
        "{pairs:?} is {worst} from c^L beyond 4 sigma"
    );
}
