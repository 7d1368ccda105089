//! The record through a checkpoint file and back, and the resumability check, without the
//! binary or a device.

use std::path::{Path, PathBuf};

use super::*;
use crate::denoise::DenoiseQuality;
use crate::film::checkpoint::{read_checkpoint, write_checkpoint};
use crate::film::Aov;
use crate::output::Tonemap;

fn camera() -> Camera {
    let bounds = crate::scene::Bounds {
        min: glam::Vec3::splat(-1.0),
        max: glam::Vec3::new(1.0, 2.0, 0.5),
    };
    Camera::framing(&bounds, 1.5, 0.7)
}

fn record() -> RenderRecord {
    RenderRecord {
        scene_path: PathBuf::from("scenes/cornell-box.gltf"),
        scene_fingerprint: "0123456789abcdef".into(),
        settings: RenderSettings {
            width: Some(6),
            spp: 16,
            sample_start: 8,
            seed: 3,
            aovs: vec![Aov::Normal],
            noise: Some(0.05),
            ..RenderSettings::default()
        },
        size: (6, 4),
        camera: camera(),
        outputs: vec![PathBuf::from("out.exr"), PathBuf::from("out.png")],
        png: PngSettings {
            exposure_ev: -1.5,
            tonemap: Tonemap::Neutral,
        },
        denoise: Some(DenoiseQuality::Balanced),
    }
}

/// A film with distinct values everywhere, `done` samples into the render.
fn film(done: u32) -> FilmState {
    let mut state = FilmState::new(6, 4, true, true);
    state.samples_done = done;
    let value = |i: usize, k: f32| [i as f32 * k, 0.5, -k, done as f32];
    for (i, p) in state.film.iter_mut().enumerate() {
        *p = value(i, 1.0);
    }
    for (i, p) in state.moments.iter_mut().enumerate() {
        *p = value(i, 2.0);
    }
    let sums = state.aovs.as_mut().unwrap();
    for (i, p) in sums.albedo_depth.iter_mut().enumerate() {
        *p = value(i, 3.0);
    }
    for (i, p) in sums.normal.iter_mut().enumerate() {
        *p = value(i, 4.0);
    }
    state
}

fn through_a_file(name: &str, c: &Checkpoint) -> Checkpoint {
    let dir = crate::harness::temp_dir(&format!("record-{name}"));
    let path = dir.join("r.ckpt");
    write_checkpoint(&path, c).unwrap();
    read_checkpoint(&path).unwrap()
}

#[test]
fn a_checkpoint_gives_back_the_record_and_the_film() {
    let record = record();
    let state = film(5);
    let c = through_a_file("round-trip", &record.checkpoint(&state));

    let stored = StoredRender::from_checkpoint(&c).unwrap();
    assert_eq!(stored.scene_path, record.scene_path);
    assert_eq!(stored.outputs, record.outputs);
    assert_eq!(stored.png.exposure_ev, -1.5);
    assert_eq!(stored.png.tonemap, Tonemap::Neutral);
    assert_eq!(stored.denoise, Some(DenoiseQuality::Balanced));
    let expected = RenderSettings {
        height: Some(4),
        ..record.settings.clone()
    };
    assert_eq!(stored.settings, expected);

    let back = film_state(&c, true, true).unwrap();
    assert_eq!(back.samples_done, 5);
    assert_eq!((back.width, back.height), (6, 4));
    let bits =
        |v: &[[f32; 4]]| -> Vec<[u32; 4]> { v.iter().map(|p| p.map(f32::to_bits)).collect() };
    assert_eq!(bits(&back.film), bits(&state.film));
    assert_eq!(bits(&back.moments), bits(&state.moments));
    let (a, b) = (back.aovs.unwrap(), state.aovs.unwrap());
    assert_eq!(bits(&a.albedo_depth), bits(&b.albedo_depth));
    assert_eq!(bits(&a.normal), bits(&b.normal));
    // Pixels whose count reached the passes run are the ones still sampling.
    assert_eq!(back.active.unwrap(), vec![1; 24]);

    // Asked for without AOVs, none are read; a film without them cannot give them.
    assert!(film_state(&c, false, false).unwrap().aovs.is_none());
    let mut bare = c.clone();
    bare.buffers
        .retain(|(name, _)| name != keys::checkpoint::NORMAL);
    let error = film_state(&bare, true, false).unwrap_err();
    assert_eq!(error.to_string(), "the checkpoint has no normal buffer");
}

#[test]
fn a_checkpoint_from_before_denoising_resumes_without_it() {
    let mut c = record().checkpoint(&film(5));
    c.header.retain(|(k, _)| k != keys::checkpoint::DENOISE);
    assert_eq!(StoredRender::from_checkpoint(&c).unwrap().denoise, None);
    c.header
        .push((keys::checkpoint::DENOISE.into(), "off".into()));
    assert_eq!(StoredRender::from_checkpoint(&c).unwrap().denoise, None);
    c.header.retain(|(k, _)| k != keys::checkpoint::DENOISE);
    c.header
        .push((keys::checkpoint::DENOISE.into(), "maybe".into()));
    let error = StoredRender::from_checkpoint(&c).unwrap_err().to_string();
    assert!(
        error.contains("denoise") && error.contains("maybe"),
        "{error}"
    );
}

#[test]
fn the_record_resumes_its_own_checkpoint_and_names_every_difference() {
    let record = record();
    let path = Path::new("r.ckpt");
    let c = record.checkpoint(&film(5));
    record.check_resumable(path, &c).unwrap();

    let refusal = |changed: &RenderRecord| -> String {
        let error = changed.check_resumable(path, &c).unwrap_err();
        assert!(matches!(error, RecordError::Differs { .. }));
        error.to_string()
    };
    let mut other = record.clone();
    other.settings.seed = 4;
    other.settings.max_bounces = 2;
    let message = refusal(&other);
    assert!(message.starts_with("cannot resume r.ckpt: it was made with different settings: "));
    assert!(message.contains("seed: 3 vs 4"), "{message}");
    assert!(message.contains("max_bounces: 16 vs 2"), "{message}");

    let mut other = record.clone();
    other.scene_fingerprint = "fedcba9876543210".into();
    assert!(refusal(&other)
        .contains("the scene data changed (r.ckpt was rendered from scenes/cornell-box.gltf)"));

    let mut other = record.clone();
    other.size = (6, 5);
    assert!(refusal(&other).contains("size: 6x4 vs 6x5"));

    let mut other = record.clone();
    other.settings.noise = None;
    assert!(refusal(&other).contains("noise: \"0.05\" vs \"\""));

    let mut other = record.clone();
    other.settings.sample_start = 0;
    assert!(refusal(&other).contains("sample range start: 8 vs 0"));

    // What only decides how long to render, or where the outputs go, may change.
    let mut other = record.clone();
    other.settings.spp = 1000;
    other.settings.time = Some(std::time::Duration::from_secs(1));
    other.outputs.clear();
    other.check_resumable(path, &c).unwrap();
}

#[test]
fn exr_attributes_hold_what_merge_reads() {
    let record = record();
    let metadata = record.exr_metadata(&film(5));
    let get = |key: &str| {
        metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    };
    assert_eq!(get(keys::SCENE_KEY), Some("0123456789abcdef"));
    assert_eq!(get(keys::SETTINGS_KEY), Some(record.identity().as_str()));
    assert_eq!(get(keys::SPP_KEY), Some("5"));
    let range = get(keys::SAMPLE_RANGE_KEY).unwrap();
    assert_eq!(parse_sample_ranges(range).unwrap(), [(8, 13)]);
    assert_eq!(get(keys::VERSION_KEY), Some(env!("CARGO_PKG_VERSION")));
}

/// The checkpoint's header keys, in order, are part of the file format: files already written
/// must keep resuming, so a rename here is a format change, not a refactoring.
#[test]
fn checkpoint_header_keys_are_the_file_format() {
    let c = record().checkpoint(&film(5));
    let keys: Vec<&str> = c.header.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "bounce_version",
            "scene",
            "scene_fingerprint",
            "identity",
            "width",
            "height",
            "seed",
            "max_bounces",
            "sampling",
            "sampler",
            "energy_compensation",
            "texture_lod",
            "clamp",
            "background",
            "camera",
            "camera_overrides",
            "variant",
            "animation",
            "frame_time",
            "env",
            "env_rotate",
            "env_intensity",
            "env_visible",
            "aovs",
            "noise",
            "sample_start",
            "spp",
            "samples_done",
            "exposure",
            "tonemap",
            "denoise",
            "output.0",
            "output.1",
        ]
    );
    let names: Vec<&str> = c.buffers.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["film", "moments", "albedo_depth", "normal"]);
    let identity = record().identity();
    let identity: Vec<&str> = identity
        .split(' ')
        .map(|kv| kv.split_once('=').unwrap().0)
        .collect();
    assert_eq!(
        identity,
        [
            "size",
            "seed",
            "max_bounces",
            "sampling",
            "sampler",
            "clamp",
            "background",
            "energy_compensation",
            "environment",
            "camera",
            "aovs"
        ]
    );
}
