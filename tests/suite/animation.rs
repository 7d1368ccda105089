//! Animation poses from the command line (`--animation`, `--frame-time`) on the Fox: a pose
//! renders another image than the bind pose, the same pose chosen by index or by name is
//! the same render with one identity, `bounce info` lists the animations, an unknown one
//! is an error naming them, and a checkpoint keeps the pose for `resume`.

use std::path::{Path, PathBuf};

use crate::common;
use crate::common::{exr_pixels as pixels, recorded_settings as settings};

fn fox() -> Option<PathBuf> {
    Some(common::gltf_assets()?.join("Fox/Fox.glb"))
}

/// A side view, where the legs show.
const SIDE: [&str; 10] = [
    "--width",
    "32",
    "--height",
    "24",
    "--spp",
    "4",
    "--look-from",
    "260,40,-10",
    "--look-at",
    "0,40,-10",
];

fn render(fox: &Path, out: &Path, extra: &[&str]) {
    let mut args = SIDE.to_vec();
    args.extend_from_slice(extra);
    common::render_ok(fox, out, &args);
}

#[test]
fn a_pose_renders_the_animation_at_that_time_and_is_recorded_by_name() {
    let Some(fox) = fox() else { return };
    let dir = common::temp_dir("animation");
    let out = |name: &str| dir.join(name);
    render(&fox, &out("rest.exr"), &[]);
    render(
        &fox,
        &out("walk.exr"),
        &["--animation", "Walk", "--frame-time", "0.35"],
    );
    render(
        &fox,
        &out("by-index.exr"),
        &["--animation", "1", "--frame-time", "0.35"],
    );
    render(
        &fox,
        &out("later.exr"),
        &["--animation", "Walk", "--frame-time", "0.5"],
    );
    assert_ne!(pixels(&out("walk.exr")), pixels(&out("rest.exr")));
    assert_ne!(pixels(&out("walk.exr")), pixels(&out("later.exr")));
    assert_eq!(pixels(&out("by-index.exr")), pixels(&out("walk.exr")));
    assert_eq!(settings(&out("by-index.exr")), settings(&out("walk.exr")));
    assert!(settings(&out("walk.exr")).contains("animation=Walk@0.35"));
    assert!(!settings(&out("rest.exr")).contains("animation"));

    let info = common::bounce(&["info", fox.to_str().unwrap()]);
    let text = common::stdout(&info);
    assert!(
        text.contains("animations \"Survey\" (3.42 s), \"Walk\" (0.71 s), \"Run\" (1.16 s)"),
        "{text}"
    );

    let wrong = common::bounce(&[
        "render",
        fox.to_str().unwrap(),
        "--animation",
        "Trot",
        "-o",
        out("never.png").to_str().unwrap(),
    ]);
    let stderr = common::stderr(&wrong);
    assert_eq!(wrong.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("Fox.glb")
            && stderr.contains("\"Trot\"")
            && stderr.contains("0 \"Survey\", 1 \"Walk\", 2 \"Run\""),
        "{stderr}"
    );
    assert!(!out("never.png").exists());
}

#[test]
fn a_checkpoint_resumes_the_pose_it_was_rendered_with() {
    let Some(fox) = fox() else { return };
    let dir = common::temp_dir("animation-resume");
    let pose = ["--animation", "Walk", "--frame-time", "0.35"];
    let whole = dir.join("whole.exr");
    render(&fox, &whole, &pose);
    let resumed = dir.join("resumed.exr");
    let ckpt = dir.join("resumed.ckpt");
    let mut args = SIDE.to_vec();
    args[5] = "2";
    args.extend_from_slice(&pose);
    args.extend_from_slice(&["--checkpoint", ckpt.to_str().unwrap()]);
    common::render_ok(&fox, &resumed, &args);
    common::resume_ok(&ckpt, &["--spp", "4"]);
    assert_eq!(pixels(&resumed), pixels(&whole));
}
