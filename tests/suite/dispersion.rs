//! KHR_materials_dispersion end to end: a path through a dispersive volume follows one colour
//! channel, picked by its share of the throughput, with that channel's index
//! (bounce::scene::channel_iors). So each channel of a dispersive prism renders, in
//! expectation, what the same prism of that channel's index renders without dispersion; and
//! a dispersive prism in a white furnace stays white.

use std::path::{Path, PathBuf};

use bounce::film::FilmState;
use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_SHORT};
use bounce::render::{PreparedScene, RenderSettings};
use bounce::scene::channel_iors;
use glam::{Quat, Vec3};
use serde_json::json;

use crate::common;

/// The prisms' index at the d line and an exaggerated dispersion (Abbe number 4), so the
/// channels' images lie well apart at 32 × 32: indices 1.462, 1.5 and 1.587.
const IOR: f32 = 1.5;
const DISPERSION: f32 = 5.0;
const SIZE: u32 = 32;

/// A unit glass cube (smooth, transmissive, a volume without absorption, index `ior`,
/// KHR_materials_dispersion `dispersion`) turned 45° about y and 20° about x, so that the
/// camera on +z looks at it edge on through faces that meet at right angles, like a prism.
/// Behind it, with `stripes`, a wall of vertical emissive stripes facing the camera (which
/// the prism shifts sideways by an amount that depends on the index); without, nothing.
pub fn prism_scene(dir: &Path, ior: f32, dispersion: f32, stripes: bool) -> PathBuf {
    let mut doc = Doc::default();
    let turn = Quat::from_rotation_x(0.35) * Quat::from_rotation_y(std::f32::consts::FRAC_PI_4);
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut indices = Vec::new();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            // Two axes in the face, ordered so the corners wind counter-clockwise about n.
            let (u, v) = (n.any_orthonormal_pair().0, n.any_orthonormal_pair().1);
            let first = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = 0.5 * (n + a * u + b * v);
                positions.push((turn * p).to_array());
                normals.push((turn * n).to_array());
            }
            let ccw = u.cross(v).dot(n) > 0.0;
            let quad = if ccw {
                [0, 1, 2, 0, 2, 3]
            } else {
                [0, 2, 1, 0, 3, 2]
            };
            indices.extend(quad.map(|i| first + i));
        }
    }
    let cube_positions = doc.floats(&positions, true);
    let cube_normals = doc.floats(&normals, false);
    let cube_indices = doc.indices(&indices, UNSIGNED_SHORT);
    let mut stripe_positions = Vec::new();
    let mut stripe_indices = Vec::new();
    if stripes {
        for k in 0..8 {
            let x0 = -3.0 + 0.75 * k as f32;
            let first = stripe_positions.len() as u32;
            for (x, y) in [(x0, -3.0), (x0 + 0.375, -3.0), (x0 + 0.375, 3.0), (x0, 3.0)] {
                stripe_positions.push([x, y, -2.5]);
            }
            stripe_indices.extend([0, 1, 2, 0, 2, 3].map(|i| first + i));
        }
    }
    let mut meshes = vec![json!({"primitives": [{
        "attributes": {"POSITION": cube_positions, "NORMAL": cube_normals},
        "indices": cube_indices, "material": 0}]})];
    let mut nodes = vec![
        json!({"mesh": 0}),
        json!({"camera": 0, "translation": [0.0, 0.0, 3.0]}),
    ];
    if stripes {
        let p = doc.floats(&stripe_positions, true);
        let i = doc.indices(&stripe_indices, UNSIGNED_SHORT);
        meshes.push(
            json!({"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 1}]}),
        );
        nodes.push(json!({"mesh": 1}));
    }
    let glass = json!({
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.0},
        "extensions": {
            "KHR_materials_transmission": {"transmissionFactor": 1.0},
            "KHR_materials_volume": {"thicknessFactor": 1.0},
            "KHR_materials_ior": {"ior": ior},
            "KHR_materials_dispersion": {"dispersion": dispersion}
        }
    });
    let mut emitter = common::lambertian_json([0.0; 3]);
    emitter["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
    let rest = json!({
        "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_ior",
            "KHR_materials_dispersion", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": meshes,
        "materials": [glass, emitter]
    });
    write_value(dir, "prism", &doc, &rest, Container::ExternalBin)
}

fn settings(spp: u32, seed: u32) -> RenderSettings {
    RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp,
        seed,
        ..RenderSettings::default()
    }
}

fn render(scene: &Path, settings: &RenderSettings) -> FilmState {
    let prepared = PreparedScene::load(scene).unwrap();
    common::render_film(&prepared, settings)
}

/// Channel `c` of `film` averaged over square blocks of `block` pixels: (mean, variance of the
/// mean) per block, the variance from the pixels' own sample variances.
fn block_means(film: &FilmState, c: usize, block: u32) -> Vec<(f64, f64)> {
    let blocks = film.width / block;
    let mut out = Vec::new();
    for by in 0..film.height / block {
        for bx in 0..blocks {
            let (mut sum, mut n, mut spread) = (0.0, 0.0, 0.0);
            for y in by * block..(by + 1) * block {
                for x in bx * block..(bx + 1) * block {
                    let i = (y * film.width + x) as usize;
                    let (s, q, k) = (
                        f64::from(film.film[i][c]),
                        f64::from(film.moments[i][c]),
                        f64::from(film.film[i][3]),
                    );
                    sum += s;
                    n += k;
                    // k times the pixel's unbiased sample variance.
                    spread += (q - s * s / k) * k / (k - 1.0);
                }
            }
            out.push((sum / n, spread / (n * n)));
        }
    }
    out
}

/// The largest |a − b| / σ over the blocks of channel `c`.
fn largest_z(a: &FilmState, ca: usize, b: &FilmState, cb: usize) -> f64 {
    block_means(a, ca, 4)
        .iter()
        .zip(block_means(b, cb, 4))
        .map(|((ma, va), (mb, vb))| (ma - mb).abs() / (va + vb).sqrt().max(1e-12))
        .fold(0.0, f64::max)
}

#[test]
fn each_channel_renders_what_a_prism_of_its_index_renders() {
    let dir = common::temp_dir("dispersion-prism");
    let iors = channel_iors(IOR, DISPERSION).unwrap();
    let dispersive = render(
        &prism_scene(&dir, IOR, DISPERSION, true),
        &settings(1024, 1),
    );
    let plain: Vec<FilmState> = iors
        .iter()
        .enumerate()
        .map(|(c, ior)| {
            let sub = dir.join(format!("plain-{c}"));
            std::fs::create_dir_all(&sub).unwrap();
            render(&prism_scene(&sub, *ior, 0.0, true), &settings(1024, 2))
        })
        .collect();
    // 3 channels × 64 blocks: a Gaussian reaches 5σ once in 10^4 such tests.
    for (c, reference) in plain.iter().enumerate() {
        let z = largest_z(&dispersive, c, reference, c);
        println!("channel {c} (index {}): largest block z {z:.2}", iors[c]);
        assert!(
            z < 5.0,
            "channel {c}: a block {z:.2} sigma from glass of index {}",
            iors[c]
        );
    }
    // The test has the power to see a wrong index: the red and the blue prisms' images differ
    // by many sigma, and so does the dispersive red from the blue prism's red.
    let apart = largest_z(&plain[0], 0, &plain[2], 0);
    let swapped = largest_z(&dispersive, 0, &plain[2], 0);
    println!(
        "red against blue: {apart:.1} sigma; dispersive red against the blue prism: {swapped:.1}"
    );
    assert!(apart > 10.0 && swapped > 10.0, "{apart} {swapped}");
}

#[test]
fn a_dispersive_prism_in_a_white_furnace_is_white() {
    let dir = common::temp_dir("dispersion-furnace");
    let scene = prism_scene(&dir, IOR, DISPERSION, false);
    let settings = RenderSettings {
        background: [1.0; 3],
        max_bounces: 64,
        ..settings(64, 3)
    };
    let film = render(&scene, &settings);
    // Every path escapes to the background with all its weight, now in one channel: each
    // channel is 1 in expectation, and the prism's pixels are coloured sample by sample.
    let mut coloured = 0;
    for c in 0..3 {
        let (sum, n, spread) =
            film.film
                .iter()
                .zip(&film.moments)
                .fold((0.0, 0.0, 0.0), |(s, n, q), (f, m)| {
                    (
                        s + f64::from(f[c]),
                        n + f64::from(f[3]),
                        q + f64::from(m[c]),
                    )
                });
        let mean = sum / n;
        let sigma = ((spread / n - mean * mean) / n).sqrt();
        println!("channel {c}: {mean:.5} +- {sigma:.5}");
        assert!(
            (mean - 1.0).abs() < 4.0 * sigma + 1e-4,
            "channel {c}: {mean} +- {sigma}"
        );
        coloured += film
            .film
            .iter()
            .zip(&film.moments)
            .filter(|(f, m)| f64::from(m[c]) > 1.01 * f64::from(f[c]).powi(2) / f64::from(f[3]))
            .count();
    }
    assert!(
        coloured > (SIZE * SIZE) as usize / 4,
        "{coloured} pixel channels with noise"
    );
}
