//! Bad input gets a clear one-line error and exit code 1 from the binary, never a panic
//! (which would exit 101) and never a half-written image.

use std::path::{Path, PathBuf};

use bounce::harness::gltf_doc::{write_value, Container, Doc, FLOAT};
use serde_json::json;

use crate::common;

/// Writes a one-mesh glTF with an external buffer holding `positions`, drawn in `mode`.
fn write_triangle_gltf(dir: &Path, name: &str, positions: &[[f32; 3]], mode: u32) -> PathBuf {
    let mut doc = Doc::default();
    let bytes: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let view = doc.view(&bytes, None);
    // Fixed bounds: some cases hold NaN or infinite positions, which JSON cannot bound.
    let accessor = doc.accessor(
        json!({
            "bufferView": view, "componentType": FLOAT, "count": positions.len(), "type": "VEC3",
            "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]
        })
        .to_string(),
    );
    let rest = json!({
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "node"}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": accessor}, "mode": mode}]}]
    });
    write_value(dir, name, &doc, &rest, Container::ExternalBin)
}

/// Rewrites the glTF JSON at `path` with `edit` applied.
fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut json);
    std::fs::write(path, serde_json::to_string(&json).unwrap()).unwrap();
}

/// Runs bounce with `args` and checks it failed cleanly (exit 1, one error line, no panic)
/// with a message containing every `expect`; returns its stderr.
fn fails_with(args: &[&str], expect: &[&str]) -> String {
    let o = common::bounce(args);
    let err = common::stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "args {args:?}: exit status; stderr: {err}"
    );
    assert!(!err.contains("panicked"), "args {args:?} panicked: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.starts_with("warning:")).collect();
    assert_eq!(lines.len(), 1, "args {args:?}: not one line: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for e in expect {
        assert!(
            err.contains(e),
            "args {args:?}: {err:?} does not mention {e:?}"
        );
    }
    err
}

fn render_to(scene: &Path, out: &Path) -> Vec<String> {
    vec![
        "render".into(),
        scene.display().to_string(),
        "-o".into(),
        out.display().to_string(),
        "--width".into(),
        "8".into(),
        "--height".into(),
        "8".into(),
        "--spp".into(),
        "1".into(),
        "--quiet".into(),
    ]
}

fn run_render(scene: &Path, out: &Path, expect: &[&str]) {
    let args = render_to(scene, out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    fails_with(&args, expect);
    assert!(!out.exists(), "an output was written despite the error");
}

#[test]
fn missing_file() {
    let dir = common::temp_dir("err-missing");
    run_render(&dir.join("nope.gltf"), &dir.join("o.png"), &["nope.gltf"]);
}

#[test]
fn malformed_json() {
    let dir = common::temp_dir("err-json");
    let scene = dir.join("bad.gltf");
    std::fs::write(
        &scene,
        "{ \"asset\": { \"version\": \"2.0\" }, \"nodes\": [ ",
    )
    .unwrap();
    run_render(&scene, &dir.join("o.png"), &["bad.gltf"]);
}

#[test]
fn malformed_glb() {
    let dir = common::temp_dir("err-glb");
    let scene = dir.join("bad.glb");
    let mut bytes = b"glTF".to_vec();
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&1000u32.to_le_bytes());
    bytes.extend_from_slice(b"JSON-truncated");
    std::fs::write(&scene, bytes).unwrap();
    run_render(&scene, &dir.join("o.png"), &["bad.glb"]);
}

#[test]
fn accessor_out_of_range() {
    let dir = common::temp_dir("err-accessor");
    let scene = write_triangle_gltf(
        &dir,
        "tri",
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        4,
    );
    edit_json(&scene, |json| {
        json["accessors"][0]["count"] = serde_json::json!(300)
    });
    run_render(&scene, &dir.join("o.png"), &["tri.gltf", "accessor"]);
}

#[test]
fn nan_position() {
    let dir = common::temp_dir("err-nan");
    let scene = write_triangle_gltf(
        &dir,
        "tri",
        &[[0.0; 3], [1.0, 0.0, 0.0], [f32::NAN, 1.0, 0.0]],
        4,
    );
    run_render(&scene, &dir.join("o.png"), &["tri.gltf", "tri"]);
}

#[test]
fn infinite_position() {
    let dir = common::temp_dir("err-inf");
    let scene = write_triangle_gltf(
        &dir,
        "tri",
        &[[0.0; 3], [f32::INFINITY, 0.0, 0.0], [0.0, 1.0, 0.0]],
        4,
    );
    run_render(&scene, &dir.join("o.png"), &["tri.gltf", "tri"]);
}

#[test]
fn no_triangles() {
    let dir = common::temp_dir("err-points");
    // mode 0: POINTS, skipped, which leaves nothing to render.
    let scene = write_triangle_gltf(
        &dir,
        "pts",
        &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        0,
    );
    run_render(&scene, &dir.join("o.png"), &["pts.gltf", "no triangles"]);
}

#[test]
fn unknown_device() {
    let dir = common::temp_dir("err-device");
    let out = dir.join("o.png");
    let scene = common::scene_path("cornell-box.gltf");
    let mut args = render_to(&scene, &out);
    args.extend(["--device".into(), "no-such-device-xyz".into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    fails_with(&args, &["no-such-device-xyz"]);
    assert!(!out.exists());
}

#[test]
fn zero_sized_image() {
    let dir = common::temp_dir("err-zero");
    let out = dir.join("o.png");
    let scene = common::scene_path("cornell-box.gltf");
    for (w, h) in [("0", "8"), ("8", "0")] {
        fails_with(
            &[
                "render",
                scene.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--width",
                w,
                "--height",
                h,
            ],
            &["at least 1"],
        );
    }
    assert!(!out.exists());
}

#[test]
fn unwritable_output() {
    let dir = common::temp_dir("err-output");
    let scene = common::scene_path("cornell-box.gltf");
    run_render(
        &scene,
        &dir.join("missing-dir").join("o.png"),
        &["missing-dir"],
    );
    run_render(&scene, &dir.join("o.jpg"), &["o.jpg"]);
}

#[test]
fn a_good_render_prints_one_summary_line() {
    let dir = common::temp_dir("ok-render");
    let png = dir.join("c.png");
    let exr = dir.join("c.exr");
    let scene = common::scene_path("cornell-box.gltf");
    let o = common::bounce(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "-o",
        exr.to_str().unwrap(),
        "--width",
        "16",
        "--spp",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert_eq!(out.lines().count(), 1, "{out}");
    // 16 wide with the camera's aspect ratio 1.
    assert!(out.starts_with("16x16, 2 spp, "), "{out}");
    assert!(out.contains("samples/s") && out.contains("rays/s"), "{out}");
    let (image, _) = bounce::output::read_exr(&exr).unwrap();
    assert_eq!((image.width, image.height), (16, 16));
    let decoded = image::open(&png).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (16, 16));
}

#[test]
fn no_vulkan_device() {
    // A loader pointed at a driver manifest that does not exist finds no device.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_bounce"))
        .arg("devices")
        .env("VK_DRIVER_FILES", "/nonexistent/bounce-test-icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/bounce-test-icd.json")
        .output()
        .unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no Vulkan device found") && err.contains("apt-get install"),
        "{err}"
    );
}

/// `bounce render` of the outdoor scene with `extra` arguments must fail mentioning `expect`.
fn env_render_fails(test: &str, extra: &[&str], expect: &[&str]) {
    let dir = common::temp_dir(test);
    let out = dir.join("o.png");
    let mut args = render_to(&common::scene_path("outdoor.gltf"), &out);
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    fails_with(&args, expect);
    assert!(!out.exists(), "an output was written despite the error");
}

#[test]
fn bad_environment_maps() {
    let dir = common::temp_dir("err-env-files");
    let missing = dir.join("missing.exr");
    env_render_fails(
        "err-env-missing",
        &["--env", &missing.display().to_string()],
        &["missing.exr"],
    );
    let png = dir.join("sky.png");
    std::fs::write(&png, b"not used").unwrap();
    env_render_fails(
        "err-env-png",
        &["--env", &png.display().to_string()],
        &["sky.png", ".exr or .hdr"],
    );
    let hdr = dir.join("truncated.hdr");
    std::fs::write(&hdr, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n").unwrap();
    env_render_fails(
        "err-env-hdr",
        &["--env", &hdr.display().to_string()],
        &["truncated.hdr"],
    );
    // A NaN texel is refused with its position.
    let nan = dir.join("nan.exr");
    let mut image = bounce::output::Image::new(4, 2);
    image.pixels[5] = [f32::NAN, 0.0, 0.0, 1.0];
    bounce::output::write_exr(&nan, &image, &Vec::new()).unwrap();
    env_render_fails(
        "err-env-nan",
        &["--env", &nan.display().to_string()],
        &["nan.exr", "(1, 1)"],
    );
}

#[test]
fn scene_warnings_come_before_an_environment_error() {
    // The scene loads with a warning; the map then fails. Both reach the user.
    let dir = common::temp_dir("err-env-warnings");
    let scene = write_triangle_gltf(
        &dir,
        "tri",
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        4,
    );
    edit_json(&scene, |json| {
        json["extensionsUsed"] = serde_json::json!(["EXT_not_a_real_extension"]);
    });
    let out = dir.join("o.png");
    let missing = dir.join("missing.exr");
    let mut args = render_to(&scene, &out);
    args.extend(["--env".to_string(), missing.display().to_string()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let err = fails_with(&args, &["missing.exr"]);
    let warning = err
        .lines()
        .position(|l| l.starts_with("warning:") && l.contains("EXT_not_a_real_extension"));
    let error = err.lines().position(|l| l.starts_with("error:"));
    assert!(
        matches!((warning, error), (Some(w), Some(e)) if w < e),
        "the scene's warning must precede the error: {err}"
    );
}

#[test]
fn bad_environment_options() {
    // Values the argument parser refuses: a usage error (exit 2, as for any bad option)
    // that names the value, and nothing written.
    let sky = common::scene_path("sky.exr").display().to_string();
    for (test, extra, expect) in [
        ("err-env-intensity", ["--env-intensity", "-1"], "-1"),
        ("err-env-rotate", ["--env-rotate", "inf"], "inf"),
        ("err-env-visible", ["--env-visible", "maybe"], "maybe"),
        ("err-env-background", ["--background", "1"], "--background"),
    ] {
        let dir = common::temp_dir(test);
        let out = dir.join("o.png");
        let mut args = render_to(&common::scene_path("outdoor.gltf"), &out);
        args.extend(["--env".to_string(), sky.clone()]);
        args.extend(extra.iter().map(|s| s.to_string()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = common::bounce(&args);
        let err = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(expect),
            "{args:?}: {err}"
        );
        assert!(!out.exists());
    }
    let o = common::bounce(&["render", "scene.gltf", "--env-rotate", "10"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("--env <FILE>"),
        "{}",
        common::stderr(&o)
    );
}
