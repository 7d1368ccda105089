//! What a render does when the user names no light: a scene without lights of its own is lit
//! by a uniform white environment and says so; a scene with lights keeps a black background;
//! a resumed render keeps the lighting it started with.

use std::path::Path;

use bounce::output::{read_exr, Image};

use crate::common;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Renders `scene` into `out` at 32x32 with `spp` samples and the extra arguments; returns
/// stderr and the image.
fn render(scene: &Path, out: &Path, spp: &str, extra: &[&str]) -> (String, Image) {
    let mut args = vec!["--width", "32", "--height", "32", "--spp", spp];
    args.extend_from_slice(extra);
    let stderr = common::render_ok(scene, out, &args);
    (stderr, read_exr(out).unwrap().0)
}

#[test]
fn a_scene_without_lights_is_lit_by_a_white_environment() {
    let dir = common::temp_dir("default-lighting");
    // The white furnace: a white Lambertian sphere and nothing else.
    let scene = common::scene_path("furnace.gltf");
    let (note, lit) = render(&scene, &dir.join("lit.exr"), "4", &[]);
    assert!(
        note.contains("has no lights") && note.contains("--background 0,0,0"),
        "no note naming the flag that turns the default light off: {note:?}"
    );
    assert_eq!(note.lines().count(), 1, "{note}");
    // The default is exactly an explicit uniform white background of radiance 1 ...
    let (_, explicit) = render(
        &scene,
        &dir.join("explicit.exr"),
        "4",
        &["--background", "1,1,1"],
    );
    assert_eq!(lit.pixels, explicit.pixels);
    // ... under which a white Lambertian sphere in the open reads 1 everywhere (a furnace),
    // within the noise of the mean.
    let values: Vec<f64> = lit.pixels.iter().map(|p| common::luminance(*p)).collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sigma = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    assert!(
        (mean - 1.0).abs() < 5.0 * sigma + 1e-3,
        "mean {mean} ± {sigma}"
    );
    // Asked for black, it is black, and nothing is said.
    let (quiet, dark) = render(
        &scene,
        &dir.join("dark.exr"),
        "4",
        &["--background", "0,0,0"],
    );
    assert!(!quiet.contains("has no lights"), "{quiet}");
    assert!(dark.pixels.iter().all(|p| p[..3] == [0.0; 3]));
}

#[test]
fn a_scene_with_lights_keeps_a_black_background() {
    let dir = common::temp_dir("default-black");
    let scene = common::scene_path("cornell-box.gltf");
    let (note, plain) = render(&scene, &dir.join("plain.exr"), "2", &[]);
    assert!(!note.contains("has no lights"), "{note}");
    let (_, black) = render(
        &scene,
        &dir.join("black.exr"),
        "2",
        &["--background", "0,0,0"],
    );
    assert_eq!(plain.pixels, black.pixels);
}

#[test]
fn a_resumed_render_keeps_the_default_lighting() {
    let dir = common::temp_dir("default-resume");
    let scene = common::scene_path("furnace.gltf");
    let ck = dir.join("part.ckpt");
    let part = dir.join("part.exr");
    render(&scene, &part, "2", &["--checkpoint", s(&ck)]);
    common::resume_ok(&ck, &["--spp", "4"]);
    let (_, whole) = render(&scene, &dir.join("whole.exr"), "4", &[]);
    assert_eq!(read_exr(&part).unwrap().0.pixels, whole.pixels);
}
