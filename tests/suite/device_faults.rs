//! The device failing under a render: a lost device (a fault injected through
//! `BOUNCE_FAULT_LOSE_DEVICE_AT`, which only test builds honour) must save the film last read
//! back as a checkpoint, say how to resume, and exit with code 4, and the resumed render must
//! equal one that was never interrupted; a device-memory cap (`BOUNCE_DEVICE_MEMORY_LIMIT`)
//! too small for the render must be one error with the sizes, before or during allocation.

use std::path::Path;

use bounce::render::PreparedScene;

use crate::common;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A short Cornell box render to `out`, with `extra` arguments.
fn cornell_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let scene = common::scene_path("cornell-box.gltf");
    let mut args = vec![
        "render",
        s(&scene),
        "-o",
        s(out),
        "--width",
        "32",
        "--height",
        "32",
        "--spp",
        "24",
        "--seed",
        "3",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    args.iter().map(|a| a.to_string()).collect()
}

fn bounce_with_env(args: &[String], env: &[(&str, &str)]) -> std::process::Output {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::bounce_with_env(&args, env)
}

#[test]
fn a_lost_device_saves_the_last_film_and_the_render_resumes_to_the_same_image() {
    let dir = common::temp_dir("device-lost");
    let full = dir.join("full.exr");
    let o = bounce_with_env(&cornell_args(&full, &[]), &[]);
    assert!(o.status.success(), "{}", common::stderr(&o));

    // The first batch (one sample) succeeds and a snapshot reads it back; the second
    // kernel submission loses the device. No --checkpoint: the film goes beside the output.
    let part = dir.join("part.exr");
    let o = bounce_with_env(
        &cornell_args(&part, &["--snapshot-every", "1ms"]),
        &[("BOUNCE_FAULT_LOSE_DEVICE_AT", "2")],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{err}");
    let ckpt = dir.join("part.ckpt");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "one error line: {err}");
    for expect in [
        "the device was lost while running the trace kernel (VK_ERROR_DEVICE_LOST)",
        "after 1 of 24 samples per pixel",
        "(1 sample per pixel) is saved in",
        &format!("bounce resume {}", ckpt.display()),
    ] {
        assert!(lines[0].contains(expect), "missing {expect:?} in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let saved = bounce::film::checkpoint::read_checkpoint(&ckpt).expect("a valid checkpoint");
    assert_eq!(saved.get("samples_done"), Some("1"));

    common::resume_ok(&ckpt, &[]);
    assert!(
        common::bytes(&part) == common::bytes(&full),
        "the image resumed after the lost device differs from the uninterrupted one"
    );
}

#[test]
fn a_device_lost_before_any_readback_still_leaves_a_checkpoint_to_start_from() {
    let dir = common::temp_dir("device-lost-first");
    let part = dir.join("first.png");
    let ckpt = dir.join("named.ckpt");
    let o = bounce_with_env(
        &cornell_args(&part, &["--checkpoint", s(&ckpt)]),
        &[("BOUNCE_FAULT_LOSE_DEVICE_AT", "1")],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{err}");
    assert!(err.contains("(0 samples per pixel) is saved in"), "{err}");
    assert!(
        err.contains(&format!("bounce resume {}", ckpt.display())),
        "{err}"
    );
    let saved = bounce::film::checkpoint::read_checkpoint(&ckpt).expect("a valid checkpoint");
    assert_eq!(saved.get("samples_done"), Some("0"));
    assert!(!part.exists(), "no image was rendered, so none is written");
}

/// The device memory the render in `cornell_args` needs by bounce's own estimate.
fn cornell_estimate() -> u64 {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    prepared.arrays.device_bytes() + 32 * 32 * 16 * 2
}

#[test]
fn a_render_larger_than_the_device_memory_cap_is_refused_with_both_sizes() {
    let dir = common::temp_dir("memory-cap");
    let out = dir.join("o.png");
    let o = bounce_with_env(
        &cornell_args(&out, &[]),
        &[("BOUNCE_DEVICE_MEMORY_LIMIT", "4K")],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let needed = bounce::bytes::format_bytes(cornell_estimate());
    for expect in [
        "error: not enough device memory for the scene and a 32x32 film",
        &format!("it needs {needed}"),
        "has 4.00 KiB allowed by BOUNCE_DEVICE_MEMORY_LIMIT",
    ] {
        assert!(err.contains(expect), "missing {expect:?} in {err}");
    }
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!out.exists());
}

#[test]
fn an_allocation_past_the_cap_is_the_same_error_naming_the_buffer() {
    // Room for the estimate but not for the staging buffers and tables around it: the
    // check up front passes, and an allocation during the upload fails.
    let dir = common::temp_dir("memory-cap-late");
    let out = dir.join("o.png");
    let cap = (cornell_estimate() + 64).to_string();
    let o = bounce_with_env(
        &cornell_args(&out, &[]),
        &[("BOUNCE_DEVICE_MEMORY_LIMIT", &cap)],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("error: not enough device memory for ")
            && !err.contains("the scene and a 32x32 film")
            && err.contains("more than the")
            && err.contains("allowed by BOUNCE_DEVICE_MEMORY_LIMIT"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_malformed_memory_cap_is_an_error() {
    let dir = common::temp_dir("memory-cap-bad");
    let out = dir.join("o.png");
    let o = bounce_with_env(
        &cornell_args(&out, &[]),
        &[("BOUNCE_DEVICE_MEMORY_LIMIT", "lots")],
    );
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("BOUNCE_DEVICE_MEMORY_LIMIT=\"lots\"") && err.contains("512M"),
        "{err}"
    );
}
