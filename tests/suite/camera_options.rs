//! The camera from the command line: `--look-from`/`--look-at` place it, `--fov` sets its
//! field of view, `--aperture`/`--focus-distance` give it a lens; flags that contradict each
//! other are refused, and a resumed render keeps all of them.

use std::path::{Path, PathBuf};

use bounce::harness::TempDir;
use bounce::output::{read_exr, Image};
use serde_json::json;

use crate::common;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The emissive quad of `closed_forms` ([-1, 1]^2 at z = 0, emitting (2, 3, 4) towards +z).
fn quad(test: &str) -> (TempDir, PathBuf) {
    let dir = common::temp_dir(test);
    let scene = crate::closed_forms::write_quad(&dir, false, json!({}));
    (dir, scene)
}

/// `bounce render` of `scene` at 16x16, emission only, with `extra`; the image.
fn render(scene: &Path, out: &Path, spp: &str, extra: &[&str]) -> Image {
    let mut args = vec![
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        spp,
        "--max-bounces",
        "0",
    ];
    args.extend_from_slice(extra);
    common::render_ok(scene, out, &args);
    read_exr(out).unwrap().0
}

// tan(fov / 2) = 2 / 3: from 3 units away the image spans [-2, 2], the quad its middle half.
const HALF_FOV_TAN: f64 = 2.0 / 3.0;

fn fov_degrees() -> String {
    (2.0 * HALF_FOV_TAN.atan()).to_degrees().to_string()
}

#[test]
fn look_from_and_look_at_place_the_camera() {
    let (dir, scene) = quad("look-at");
    let fov = fov_degrees();
    let front = render(
        &scene,
        &dir.join("front.exr"),
        "4",
        &["--look-from", "0,0,3", "--look-at", "0,0,0", "--fov", &fov],
    );
    // Pixels 4..=11 of 16 see the quad (its edges fall on pixel boundaries), the outer four
    // rings see nothing: a camera a pixel off, or a field of view a few percent off, fails.
    for y in 0..16 {
        for x in 0..16 {
            let on = (4..=11).contains(&x) && (4..=11).contains(&y);
            let expected = if on { [2.0, 3.0, 4.0] } else { [0.0; 3] };
            assert_eq!(front.get(x, y)[..3], expected, "pixel ({x}, {y})");
        }
    }
    // From behind, the quad shows its back, which does not emit; --up turns the image, which
    // the square quad hides, so it must at least be accepted.
    let back = render(
        &scene,
        &dir.join("back.exr"),
        "4",
        &[
            "--look-from",
            "-0.5,0,-3",
            "--look-at",
            "-0.5,0,0",
            "--up",
            "1,0,0",
        ],
    );
    assert!(back.pixels.iter().all(|p| p[..3] == [0.0; 3]));
}

#[test]
fn a_placed_camera_does_not_take_the_scene_cameras_aspect_ratio() {
    // The quad's own camera is square; a camera placed instead gets the default 16:9.
    let (dir, scene) = quad("look-aspect");
    let out = dir.join("wide.exr");
    let placed = [
        "--width",
        "32",
        "--spp",
        "1",
        "--look-from",
        "0,0,3",
        "--look-at",
        "0,0,0",
    ];
    common::render_ok(&scene, &out, &placed);
    let image = read_exr(&out).unwrap().0;
    assert_eq!((image.width, image.height), (32, 18));
    common::render_ok(&scene, &out, &["--width", "32", "--spp", "1"]);
    assert_eq!(read_exr(&out).unwrap().0.height, 32);
}

#[test]
fn contradicting_camera_flags_are_refused() {
    let (dir, scene) = quad("camera-conflicts");
    let out = dir.join("x.exr");
    for (args, expect) in [
        (vec!["--look-from", "0,0,3"], "--look-at"),
        (
            vec![
                "--look-from",
                "0,0,3",
                "--look-at",
                "0,0,0",
                "--camera",
                "0",
            ],
            "--camera",
        ),
        (vec!["--focus-distance", "2"], "--aperture"),
        (
            vec!["--aperture", "0", "--focus-distance", "2"],
            "--aperture",
        ),
        (vec!["--aperture", "0.1"], "--focus-distance"),
        (
            vec!["--look-from", "0,0,3", "--look-at", "0,0,3"],
            "same point",
        ),
        (vec!["--fov", "200"], "field of view"),
    ] {
        let mut all = vec![
            "render",
            s(&scene),
            "-o",
            s(&out),
            "--width",
            "8",
            "--spp",
            "1",
        ];
        all.extend(args.iter().copied());
        let o = common::bounce(&all);
        let err = common::stderr(&o);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            err.contains(expect),
            "{args:?}: {err:?} does not mention {expect:?}"
        );
    }
    assert!(!out.exists());
}

#[test]
fn a_resumed_render_keeps_the_camera_and_its_lens() {
    let (dir, scene) = quad("camera-resume");
    let fov = fov_degrees();
    let camera = [
        "--look-from",
        "0.3,0.2,3",
        "--look-at",
        "0,0,0",
        "--fov",
        &fov,
        "--aperture",
        "0.2",
        "--focus-distance",
        "2",
    ];
    let ck = dir.join("part.ckpt");
    let part = dir.join("part.exr");
    let mut first = camera.to_vec();
    first.extend(["--checkpoint", s(&ck)]);
    render(&scene, &part, "2", &first);
    common::resume_ok(&ck, &["--spp", "4"]);
    let whole = render(&scene, &dir.join("whole.exr"), "4", &camera);
    assert_eq!(read_exr(&part).unwrap().0.pixels, whole.pixels);
    // The lens blurs: the edge pixels are neither fully on nor fully off.
    assert!(whole.pixels.iter().any(|p| p[0] > 0.0 && p[0] < 2.0));
}
