//! The shared corpora: validator test inputs must never panic or hang; real models must load.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use gltf::json;

use crate::scene::accessor::{AccessorReader, Role};
use crate::scene::container;
use crate::scene::load::{load_with, NoScene};
use crate::scene::primitive;
use crate::scene::{load, SceneError};

/// The corpus directory from `var`, else `default` relative to the crate; `None` (with a
/// message saying why the test is skipped) when it does not exist.
pub(super) fn corpus_dir(var: &str, default: &str) -> Option<PathBuf> {
    let dir = std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(default));
    if dir.is_dir() {
        Some(dir)
    } else {
        println!(
            "skipped: corpus directory {} not found (set {var} to point at it)",
            dir.display()
        );
        None
    }
}

/// Every .gltf/.glb file under `dir`, recursively, sorted.
fn gltf_files(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if depth > 0 {
                gltf_files(&path, depth - 1, out);
            }
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("gltf" | "glb")
        ) {
            out.push(path);
        }
    }
    out.sort();
}

#[test]
fn validator_inputs_never_panic_or_hang() {
    let Some(dir) = corpus_dir("BOUNCE_GLTF_INVALID", "../shared/gltf-invalid") else {
        return;
    };
    let mut files = Vec::new();
    gltf_files(&dir, 16, &mut files);
    assert!(
        files.len() > 300,
        "expected the full corpus, found {}",
        files.len()
    );
    let mut tally = [[0usize; 2]; 3];
    let mut panics = Vec::new();
    let mut slow = Vec::new();
    for file in &files {
        let start = Instant::now();
        // 0: the public loader; 1: the same with root nodes standing in for a missing scene,
        // so the geometry path runs on files that only test accessors or meshes; 2: every
        // accessor read in every role and every mesh primitive read, unvalidated.
        let passes: [&dyn Fn() -> bool; 3] = [
            &|| load(file).is_ok(),
            &|| load_with(file, NoScene::AllRoots, &Default::default()).is_ok(),
            &|| read_every_accessor(file),
        ];
        for (pass, run) in passes.iter().enumerate() {
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
                Ok(ok) => tally[pass][usize::from(!ok)] += 1,
                Err(_) => panics.push((pass, file.clone())),
            }
        }
        let took = start.elapsed();
        if took > Duration::from_secs(2) {
            slow.push((file.clone(), took));
        }
    }
    println!(
        "validator corpus: {} files; load: {} Ok / {} Err; with root nodes for a missing scene: {} Ok / {} Err; \
         documents whose accessors (in some role) and primitives all read: {} / {}",
        files.len(),
        tally[0][0],
        tally[0][1],
        tally[1][0],
        tally[1][1],
        tally[2][0],
        files.len()
    );
    assert!(panics.is_empty(), "panicked (pass, file): {panics:#?}");
    assert!(slow.is_empty(), "too slow: {slow:#?}");
}

/// Reads every accessor of `file` as POSITION, NORMAL and indices, and every mesh primitive,
/// without schema validation first. True when the document parsed, every accessor was
/// readable in at least one role and every primitive read.
fn read_every_accessor(file: &Path) -> bool {
    let Ok(bytes) = std::fs::read(file) else {
        return false;
    };
    let Ok(c) = container::split(file, &bytes) else {
        return false;
    };
    let Ok(root) = json::deserialize::from_slice::<json::Root>(c.json) else {
        return false;
    };
    let buffers = container::load_buffers(file, &root, c.bin);
    let reader = AccessorReader::new(&root, &buffers, true);
    let mut all = true;
    for index in 0..root.accessors.len() + 1 {
        let as_vec3 = [Role::Position, Role::Normal].map(|r| reader.vec3(index, r).is_ok());
        let as_indices = reader.indices(index).is_ok();
        all &= as_vec3.contains(&true) || as_indices || index == root.accessors.len();
    }
    for mesh in &root.meshes {
        for p in &mesh.primitives {
            all &= primitive::read(&reader, p).is_ok();
        }
    }
    all
}

#[test]
fn sample_models_load() {
    let Some(dir) = corpus_dir("BOUNCE_GLTF_ASSETS", "../shared/gltf-assets") else {
        return;
    };
    // The main files sit one level down: <model>/<model>.gltf|glb.
    let mut files = Vec::new();
    gltf_files(&dir, 1, &mut files);
    assert!(!files.is_empty(), "no models under {}", dir.display());
    let mut failures = Vec::new();
    let mut unsupported = Vec::new();
    for file in &files {
        match load(file) {
            Ok(scene) => {
                println!(
                    "{}: {} triangles, {} instances, {} materials ({} emissive triangles), {} cameras, warnings: {:?}",
                    file.display(),
                    scene.positions.len(),
                    scene.meshes.len(),
                    scene.materials.len(),
                    scene.emissive_triangle_count(),
                    scene.cameras.len(),
                    scene.warnings
                );
                assert!(!scene.positions.is_empty());
                assert!(scene.bounds.min.cmple(scene.bounds.max).all());
                for n in scene.normals.iter().flatten() {
                    assert!(
                        (n.length() - 1.0).abs() < 1e-5,
                        "{}: normal {n}",
                        file.display()
                    );
                }
            }
            Err(e @ SceneError::UnsupportedExtension { .. }) => unsupported.push(e.to_string()),
            Err(e) => failures.push(super::fixture::message(&e)),
        }
    }
    println!("unsupported required extensions: {unsupported:#?}");
    assert!(failures.is_empty(), "failed: {failures:#?}");
}

#[test]
fn sample_model_specifics() {
    let Some(dir) = corpus_dir("BOUNCE_GLTF_ASSETS", "../shared/gltf-assets") else {
        return;
    };
    // Cameras.gltf: one perspective and one orthographic camera over a two-triangle square.
    let cameras = load(&dir.join("Cameras/Cameras.gltf")).unwrap();
    assert_eq!(cameras.positions.len(), 2);
    assert_eq!(cameras.cameras.len(), 2);
    assert!(cameras.warnings.is_empty(), "{:?}", cameras.warnings);
    assert!(cameras
        .cameras
        .iter()
        .any(|c| matches!(c.projection, crate::scene::Projection::Orthographic { .. })));
    // EmissiveStrengthTest: emissiveFactor (0.1, 0.5, 0.9) at strengths 1 (no extension) to 16.
    let emissive = load(&dir.join("EmissiveStrengthTest/EmissiveStrengthTest.glb")).unwrap();
    let factor = glam::Vec3::new(0.1, 0.5, 0.9);
    let by_name = |name: &str| {
        emissive
            .materials
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("no material {name}"))
            .emission
    };
    assert_eq!(by_name("Emit1"), factor);
    // Powers of two scale f32 exactly.
    assert_eq!(by_name("Emit16"), factor * 16.0);
    assert_eq!(by_name("FlatBackdrop"), glam::Vec3::ZERO);
    assert!(emissive.emissive_triangle_count() > 0);
    // Fox has no NORMAL attribute: every shading normal is its face normal.
    let fox = load(&dir.join("Fox/Fox.glb")).unwrap();
    assert_eq!(fox.positions.len(), 576);
    for (t, n) in fox.positions.iter().zip(&fox.normals) {
        let face = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        if face != glam::Vec3::ZERO {
            assert_eq!(n, &[face; 3]);
        }
    }
}

/// The Fox (a skinned mesh of 24 joints with three animations). Unposed, its joints' own
/// transforms reproduce the bind pose, so the skinned mesh fills exactly the POSITION
/// accessor's declared bounds (which a missing or misapplied inverse bind matrix moves by
/// tens of units). Posed mid-walk, the legs move (the pose differs from the first frame's),
/// while the skin keeps its size (area within 10%) and its feet on the ground.
#[test]
fn the_fox_walks() {
    use crate::scene::{load_with_options, AnimationChoice, LoadOptions};
    let Some(dir) = corpus_dir("BOUNCE_GLTF_ASSETS", "../shared/gltf-assets") else {
        return;
    };
    let path = dir.join("Fox/Fox.glb");
    let posed = |time: f32| {
        let options = LoadOptions {
            animation: Some(AnimationChoice {
                animation: Some("Walk".into()),
                time,
            }),
            ..LoadOptions::default()
        };
        load_with_options(&path, &options).unwrap()
    };
    let area = |s: &crate::scene::Scene| -> f32 {
        s.positions
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum()
    };
    let rest = load(&path).unwrap();
    let document = gltf::Gltf::open(&path).unwrap();
    let accessor = document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let accessor = accessor.get(&gltf::Semantic::Positions).unwrap();
    let declared = |v: Option<json::Value>| -> glam::Vec3 {
        let v: Vec<f32> = serde_json::from_value(v.unwrap()).unwrap();
        glam::Vec3::from_slice(&v)
    };
    let (min, max) = (declared(accessor.min()), declared(accessor.max()));
    assert!(
        (rest.bounds.min - min).abs().max_element() < 1e-3
            && (rest.bounds.max - max).abs().max_element() < 1e-3,
        "{:?} vs {min} .. {max}",
        rest.bounds
    );
    let (start, mid) = (posed(0.0), posed(0.35));
    assert!(mid.warnings.is_empty(), "{:?}", mid.warnings);
    assert_eq!(mid.chosen_animation, Some(("Walk".to_string(), 0.35)));
    assert_eq!(mid.positions.len(), rest.positions.len());
    let moved = start
        .positions
        .iter()
        .flatten()
        .zip(mid.positions.iter().flatten())
        .filter(|(a, b)| (**a - **b).length() > 1.0)
        .count();
    assert!(moved > 100, "only {moved} corners moved between the frames");
    for s in [&start, &mid] {
        let ratio = area(s) / area(&rest);
        assert!((0.9..1.1).contains(&ratio), "area ratio {ratio}");
        assert!(s.bounds.min.y.abs() < 5.0, "feet at y = {}", s.bounds.min.y);
        let height = s.bounds.max.y - s.bounds.min.y;
        let rest_height = rest.bounds.max.y - rest.bounds.min.y;
        assert!(height < 1.2 * rest_height, "{height} vs {rest_height}");
    }
}
