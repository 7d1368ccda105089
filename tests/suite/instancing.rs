//! Instanced meshes and two-level BVHs: a generated scene whose meshes are placed many times
//! (rotated, non-uniformly scaled, mirrored; opaque, glass and alpha-tested; an emissive mesh
//! placed twice) renders the same image kept once and traced through two levels as copied into
//! world space; the GPU's two-level traversal finds what the CPU's does; `EXT_mesh_gpu_instancing`
//! places exactly what the same transforms on separate nodes place.

use std::path::{Path, PathBuf};

use bounce::bvh::Ray;
use bounce::harness::gltf_doc::{self, Container, Doc, UNSIGNED_INT};
use bounce::harness::{trace_rays, Rng};
use bounce::output::Image;
use bounce::render::{self, PreparedScene, RenderSettings};
use bounce::scene::{self, Instancing, LoadOptions};
use glam::{Quat, Vec3};
use serde_json::{json, Value};

use crate::common;

/// A bumpy sphere of `2 * segments * (rings - 1)` triangles: lumpy, so that a wrong rotation
/// shows.
fn rock(segments: u32, rings: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let bump = 1.0 + 0.25 * (3.0 * phi).sin() * (2.0 * theta).sin() + 0.3 * theta.cos();
            let d = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(d * bump * Vec3::new(1.0, 0.8, 0.6));
        }
    }
    let row = segments + 1;
    let mut indices = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b) = (r * row + s, r * row + s + 1);
            let (c, d) = (a + row, b + row);
            if r > 0 {
                indices.extend([a, b, c]);
            }
            if r + 1 < rings {
                indices.extend([b, d, c]);
            }
        }
    }
    // Smooth normals: the sum of the face normals around each vertex.
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
        let n = (b - a).cross(c - a);
        for &k in t {
            normals[k as usize] += n;
        }
    }
    let normals = normals.iter().map(|n| n.normalize_or(Vec3::Y)).collect();
    (positions, normals, indices)
}

/// Adds a mesh of one primitive to `doc`; returns its primitive JSON.
fn primitive(
    doc: &mut Doc,
    mesh: &(Vec<Vec3>, Vec<Vec3>, Vec<u32>),
    material: usize,
    extra: Value,
) -> Value {
    let positions: Vec<[f32; 3]> = mesh.0.iter().map(|p| p.to_array()).collect();
    let position = doc.floats(&positions, true);
    let normal = doc.vec3(&mesh.1);
    let indices = doc.indices(&mesh.2, UNSIGNED_INT);
    let mut attributes = json!({"POSITION": position, "NORMAL": normal});
    if let Some(extra) = extra.as_object() {
        attributes.as_object_mut().unwrap().extend(extra.clone());
    }
    json!({"attributes": attributes, "indices": indices, "material": material})
}

/// A square of side 2 in the xz plane facing +y, subdivided `n` times per side.
fn square(n: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(
                2.0 * i as f32 / n as f32 - 1.0,
                0.0,
                2.0 * j as f32 / n as f32 - 1.0,
            ));
        }
    }
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            indices.extend([a, c, b, b, c, d]);
        }
    }
    let normals = vec![Vec3::Y; positions.len()];
    (positions, normals, indices)
}

/// A node placing `mesh` with translation, rotation and scale.
fn node(mesh: usize, t: Vec3, r: Quat, s: Vec3) -> Value {
    json!({"mesh": mesh, "translation": t.to_array(), "rotation": r.to_array(), "scale": s.to_array()})
}

/// The scene the image tests render: a ground, a light above (one emissive mesh placed
/// twice), eleven rocks (one mirrored, some squashed), two glass rocks (one mirrored) and
/// three alpha-cut leaves.
fn write_scene(dir: &Path) -> PathBuf {
    let mut doc = Doc::default();
    let rock = rock(16, 10);
    let ground = square(1);
    let leaf = square(6);
    // Leaf coverage: a checkerboard of vertex alphas, cut at 0.5 (MASK).
    let alphas: Vec<[u8; 4]> = (0..leaf.0.len())
        .map(|k| [60, 200, 80, if (k / 7 + k % 7) % 2 == 0 { 255 } else { 0 }])
        .collect();
    let colors = doc.unorm8(&alphas);
    let meshes = json!([
        {"name": "ground", "primitives": [primitive(&mut doc, &ground, 0, json!({}))]},
        {"name": "lamp", "primitives": [primitive(&mut doc, &ground, 1, json!({}))]},
        {"name": "rock", "primitives": [primitive(&mut doc, &rock, 2, json!({}))]},
        {"name": "glass rock", "primitives": [primitive(&mut doc, &rock, 3, json!({}))]},
        {"name": "leaf", "primitives": [primitive(&mut doc, &leaf, 4, json!({"COLOR_0": colors}))]},
    ]);
    let materials = json!([
        common::lambertian_json([0.6, 0.6, 0.6]),
        {"emissiveFactor": [1.0, 1.0, 1.0], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 20.0}},
         "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]}},
        {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.35, 0.2, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5}},
        {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.0},
         "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_volume": {"thicknessFactor": 1.0, "attenuationColor": [0.3, 0.8, 0.5], "attenuationDistance": 1.0}}},
        {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0}, "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": true},
    ]);
    let mut nodes = vec![
        node(0, Vec3::ZERO, Quat::IDENTITY, Vec3::splat(6.0)),
        node(
            1,
            Vec3::new(-1.5, 5.0, 0.0),
            Quat::from_rotation_x(std::f32::consts::PI),
            Vec3::splat(0.8),
        ),
        node(
            1,
            Vec3::new(2.0, 5.0, 1.0),
            Quat::from_rotation_x(std::f32::consts::PI),
            Vec3::splat(0.5),
        ),
    ];
    for k in 0..11 {
        let (x, z) = ((k % 4) as f32 * 1.6 - 2.4, (k / 4) as f32 * 1.8 - 1.8);
        let rotation = Quat::from_euler(glam::EulerRot::YXZ, k as f32 * 1.3, 0.2 * k as f32, 0.1);
        let mirror = if k == 5 { -1.0 } else { 1.0 };
        let scale = Vec3::new(0.5 * mirror, 0.5 + 0.05 * k as f32, 0.45);
        nodes.push(node(2, Vec3::new(x, 0.5, z), rotation, scale));
    }
    nodes.push(node(
        3,
        Vec3::new(0.2, 0.9, 2.4),
        Quat::from_rotation_z(0.4),
        Vec3::new(0.6, 0.7, 0.5),
    ));
    nodes.push(node(
        3,
        Vec3::new(-2.0, 0.9, 2.4),
        Quat::from_rotation_y(0.9),
        Vec3::new(-0.6, 0.7, 0.5),
    ));
    for k in 0..3 {
        nodes.push(node(
            4,
            Vec3::new(k as f32 * 1.4 - 1.2, 1.8, -0.5),
            Quat::from_euler(glam::EulerRot::XYZ, 0.9, 0.4 * k as f32, 0.2),
            Vec3::new(0.6, 1.0, 0.4),
        ));
    }
    let camera = nodes.len();
    let eye = Vec3::new(0.0, 6.0, 7.5);
    // The camera looks down its -z: z points from the target back to the eye.
    let z = (eye - Vec3::new(0.0, 0.6, 0.0)).normalize();
    let x = Vec3::Y.cross(z).normalize();
    let rotation = Quat::from_mat3(&glam::Mat3::from_cols(x, z.cross(x), z));
    nodes
        .push(json!({"camera": 0, "translation": eye.to_array(), "rotation": rotation.to_array()}));
    let rest = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_volume"],
        "meshes": meshes,
        "materials": materials,
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.75, "znear": 0.01}}],
        "scenes": [{"nodes": (0..=camera).collect::<Vec<_>>()}],
        "scene": 0,
    });
    gltf_doc::write_value(dir, "instanced", &doc, &rest, Container::Glb)
}

fn load(path: &Path, instancing: Instancing) -> PreparedScene {
    let options = LoadOptions {
        instancing,
        ..LoadOptions::default()
    };
    let scene = scene::load_with_options(path, &options).unwrap();
    PreparedScene::from_scene(scene, Default::default())
}

fn render(prepared: &PreparedScene, spp: u32, seed: u32) -> Image {
    let settings = RenderSettings {
        width: Some(64),
        height: Some(64),
        spp,
        seed,
        max_bounces: 8,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

/// Mean luminance of each `block`² block of the image.
fn block_means(image: &Image, block: u32) -> Vec<f64> {
    let per_row = image.width / block;
    let mut sums = vec![0.0; (per_row * (image.height / block)) as usize];
    for (i, p) in image.pixels.iter().enumerate() {
        let (x, y) = (i as u32 % image.width, i as u32 / image.width);
        sums[((y / block) * per_row + x / block) as usize] += common::luminance(*p);
    }
    sums.iter().map(|s| s / f64::from(block * block)).collect()
}

#[test]
fn instanced_and_flattened_scenes_render_the_same_image() {
    let dir = common::temp_dir("instancing");
    let path = write_scene(&dir);
    let flat = load(&path, Instancing::Never);
    let two = load(&path, Instancing::Always);
    // Everything but the emissive lamp is kept once; each lamp placement is its own light.
    assert!(flat.scene.instances.is_empty());
    assert_eq!(two.scene.shared_meshes.len(), 4);
    assert_eq!(two.scene.instances.len(), 1 + 11 + 2 + 3);
    assert_eq!(
        two.scene.placed_triangle_count(),
        flat.scene.positions.len() as u64
    );
    assert!(two.scene.positions.len() * 3 < flat.scene.positions.len());
    assert_eq!(
        flat.arrays.lights.lights.len(),
        two.arrays.lights.lights.len()
    );
    assert!(two.bvh.instances.len() == two.scene.instances.len() + 1);
    let mirrored = two.scene.instances.iter();
    assert_eq!(
        mirrored
            .filter(|i| i.world_from_mesh.determinant() < 0.0)
            .count(),
        2
    );
    // Instances are bounded by their meshes' boxes placed: at least what the triangles span.
    let (f, t) = (flat.scene.bounds, two.scene.bounds);
    assert!(
        t.min.cmple(f.min).all() && t.max.cmpge(f.max).all(),
        "{f:?} vs {t:?}"
    );

    // Independent renders of each: every 8x8 block agrees within its noise, with a Sidak
    // correction for the 64 blocks at a family-wise false alarm rate of 1e-4.
    let spp = 64;
    let (f1, f2) = (render(&flat, spp, 1), render(&flat, spp, 2));
    let (t1, t2) = (render(&two, spp, 3), render(&two, spp, 4));
    let blocks = |a: &Image, b: &Image| -> Vec<(f64, f64)> {
        let (ma, mb) = (block_means(a, 8), block_means(b, 8));
        ma.iter()
            .zip(&mb)
            .map(|(x, y)| ((x + y) / 2.0, (x - y).abs()))
            .collect()
    };
    let (flat_blocks, two_blocks) = (blocks(&f1, &f2), blocks(&t1, &t2));
    let z = 4.8; // Two-sided normal quantile of 1 - 1e-4 / 64 / 2.
    let mut failures = Vec::new();
    for (k, ((fm, fd), (tm, td))) in flat_blocks.iter().zip(&two_blocks).enumerate() {
        // |x - y| / sqrt(2) estimates one render's standard error; the mean of two has half
        // the variance. Floors keep blocks with one-sample noise estimates from passing on luck.
        let sigma_f = fd / 2.0;
        let sigma_t = td / 2.0;
        let sigma = (sigma_f * sigma_f + sigma_t * sigma_t)
            .sqrt()
            .max(0.01 * fm.max(*tm))
            .max(1e-4);
        if (fm - tm).abs() > z * sigma {
            failures.push(format!(
                "block {k}: flat {fm:.4} vs instanced {tm:.4} (sigma {sigma:.4})"
            ));
        }
    }
    if let Ok(out) = std::env::var("BOUNCE_TEST_IMAGES") {
        let out = Path::new(&out);
        bounce::output::write_png(&out.join("flat.png"), &f1, &Default::default()).unwrap();
        bounce::output::write_png(&out.join("instanced.png"), &t1, &Default::default()).unwrap();
    }
    let mean = common::mean_luminance(&f1);
    assert!(mean > 0.05, "the scene is too dark to test: {mean}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Random rays at the scene, half aimed inside its bounds.
fn random_rays(prepared: &PreparedScene, count: usize, seed: u64) -> Vec<Ray> {
    let b = prepared.scene.bounds;
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|i| {
            let origin = rng.in_box(b.min - Vec3::splat(1.0), b.max + Vec3::splat(1.0));
            let dir = if i % 2 == 0 {
                (rng.in_box(b.min, b.max) - origin).normalize_or(Vec3::Z)
            } else {
                rng.unit()
            };
            let tmax = if i % 5 == 0 { 3.0 } else { f32::MAX };
            Ray { origin, dir, tmax }
        })
        .collect()
}

#[test]
fn gpu_two_level_traversal_finds_what_the_cpu_finds() {
    let dir = common::temp_dir("instancing-bvh");
    let path = write_scene(&dir);
    let two = load(&path, Instancing::Always);
    let flat = load(&path, Instancing::Never);
    let rays = random_rays(&two, 20_000, 7);
    let context = common::gpu();
    let gpu_scene = two.upload(&context).unwrap();
    let gpu = trace_rays(&context, &gpu_scene, &rays).unwrap();
    drop(context);
    let tris = &two.scene.positions;
    let (mut hits, mut ties, mut flat_same) = (0, 0, 0);
    for (i, (ray, g)) in rays.iter().zip(&gpu).enumerate() {
        let cpu = two.bvh.intersect(tris, ray);
        assert_eq!(
            g.any != 0,
            two.bvh.intersect_any(tris, ray),
            "ray {i}: any hit"
        );
        assert_eq!(g.any != 0, cpu.is_some(), "ray {i}: any hit vs closest hit");
        let Some(c) = cpu else {
            assert_eq!(g.prim, u32::MAX, "ray {i}: GPU hit, CPU missed");
            continue;
        };
        assert_ne!(g.prim, u32::MAX, "ray {i}: GPU missed, CPU hit {c:?}");
        hits += 1;
        assert!(
            (g.t - c.t).abs() <= 1e-5 * c.t.max(1.0),
            "ray {i}: t {} vs {}",
            g.t,
            c.t
        );
        if (g.inst, two.bvh.order[g.prim as usize]) != (c.instance, c.triangle) {
            ties += 1;
        }
        // The flattened scene sees the same surface at the same distance, up to rounding.
        if let Some(f) = flat.bvh.intersect(&flat.scene.positions, ray) {
            if (f.t - c.t).abs() <= 1e-4 * c.t.max(1.0) {
                flat_same += 1;
            }
        }
    }
    assert!(
        hits > rays.len() / 4,
        "only {hits} of {} rays hit",
        rays.len()
    );
    assert!(ties * 1000 <= hits, "{ties} ties among {hits} hits");
    assert!(
        flat_same as f64 >= 0.995 * hits as f64,
        "{flat_same} of {hits}"
    );
}

#[test]
fn gpu_instancing_places_what_separate_nodes_place() {
    let dir = common::temp_dir("instancing-ext");
    let mut doc = Doc::default();
    let rock = rock(12, 8);
    let prim = primitive(&mut doc, &rock, 0, json!({}));
    let placements: Vec<(Vec3, Quat, Vec3)> = (0..12)
        .map(|k| {
            (
                Vec3::new((k % 4) as f32 * 2.0 - 3.0, (k / 4) as f32 * 2.0 - 2.0, 0.0),
                Quat::from_rotation_z(0.5 * k as f32).normalize(),
                Vec3::new(0.8, 0.5 + 0.1 * k as f32, if k == 3 { -0.7 } else { 0.7 }),
            )
        })
        .collect();
    let t: Vec<[f32; 3]> = placements.iter().map(|p| p.0.to_array()).collect();
    let r: Vec<[f32; 4]> = placements.iter().map(|p| p.1.to_array()).collect();
    let s: Vec<[f32; 3]> = placements.iter().map(|p| p.2.to_array()).collect();
    let (ta, ra, sa) = (
        doc.floats(&t, false),
        doc.floats(&r, false),
        doc.floats(&s, false),
    );
    let material = json!([common::lambertian_json([0.7, 0.7, 0.7])]);
    let meshes = json!([{"primitives": [prim]}]);
    let light =
        json!({"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 3.0}]}});
    let sun = json!({"extensions": {"KHR_lights_punctual": {"light": 0}}, "rotation": Quat::from_rotation_x(-0.6).to_array()});
    let used = json!([
        "KHR_materials_specular",
        "KHR_lights_punctual",
        "EXT_mesh_gpu_instancing"
    ]);
    let ext = gltf_doc::write_value(
        &dir,
        "ext",
        &doc,
        &json!({
            "extensionsUsed": used, "extensions": light, "materials": material, "meshes": meshes,
            "nodes": [{"mesh": 0, "extensions": {"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": ta, "ROTATION": ra, "SCALE": sa}}}}, sun],
            "scenes": [{"nodes": [0, 1]}],
        }),
        Container::Glb,
    );
    let mut nodes: Vec<Value> = placements.iter().map(|p| node(0, p.0, p.1, p.2)).collect();
    nodes.push(sun);
    let separate = gltf_doc::write_value(
        &dir,
        "nodes",
        &doc,
        &json!({
            "extensionsUsed": used, "extensions": light, "materials": material, "meshes": meshes,
            "nodes": nodes, "scenes": [{"nodes": (0..=placements.len()).collect::<Vec<_>>()}],
        }),
        Container::Glb,
    );
    for instancing in [Instancing::Always, Instancing::Never] {
        let a = load(&ext, instancing);
        let b = load(&separate, instancing);
        assert!(a.scene.warnings.is_empty(), "{:?}", a.scene.warnings);
        assert_eq!(
            a.scene.placed_triangle_count(),
            12 * rock.2.len() as u64 / 3
        );
        assert_eq!(
            render(&a, 4, 1).pixels,
            render(&b, 4, 1).pixels,
            "{instancing:?}"
        );
    }
}

#[test]
fn simple_instancing_renders_its_instances() {
    let Some(assets) = common::gltf_assets() else {
        return;
    };
    let path = assets.join("SimpleInstancing/SimpleInstancing.glb");
    for instancing in [Instancing::Always, Instancing::Auto] {
        let prepared = load(&path, instancing);
        assert!(
            prepared.scene.warnings.is_empty(),
            "{:?}",
            prepared.scene.warnings
        );
        assert_eq!(prepared.scene.placed_triangle_count(), 125 * 12);
        let image = render(&prepared, 4, 1);
        // The 5x5x5 grid of cubes, framed by the default camera, covers much of the image.
        let covered = image.pixels.iter().filter(|p| p[3] > 0.0).count();
        assert!(covered > image.pixels.len() / 4, "{covered} pixels covered");
    }
}

#[test]
fn info_reports_unique_and_placed_triangles_instances_and_buffers() {
    let out = common::bounce(&[
        "info",
        common::scene_path("blob-forest.glb").to_str().unwrap(),
    ]);
    let text = common::stdout(&out);
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(
        text.contains(
            "triangles  51488 unique, 7520768 placed (3 meshes kept once, 1200 instances)"
        ),
        "{text}"
    );
    assert!(text.contains("bvh        two levels: "), "{text}");
    assert!(text.contains("over 1201 instances"), "{text}");
    let device = text.lines().find(|l| l.starts_with("device ")).unwrap();
    for buffer in [
        "BVH nodes",
        "instances",
        "triangle vertices",
        "triangle shading",
    ] {
        assert!(device.contains(buffer), "{device}");
    }
    assert!(text.contains("tri/s)"), "{text}");
}
