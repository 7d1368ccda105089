//! State files damaged on disk, end to end through the binary: a checkpoint with a flipped
//! byte or a truncated tail is refused by `bounce resume` and `render --resume` with what is
//! wrong, and a merge part with a damaged header is refused naming the file. Each test also
//! shows the undamaged file is accepted, so the refusal is the damage's doing.

use std::path::Path;

use crate::common;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn render_args<'a>(scene: &'a str, out: &'a str) -> Vec<&'a str> {
    vec![
        "render", scene, "-o", out, "--width", "16", "--height", "16", "--spp", "6", "--quiet",
    ]
}

/// A checkpoint of 3 of 6 samples, with the render's output path inside it.
fn checkpoint_of_half_a_render(dir: &Path) -> std::path::PathBuf {
    let scene = common::scene_path("cornell-box.gltf");
    let out = dir.join("o.exr");
    let ckpt = dir.join("c.ckpt");
    let mut args = render_args(s(&scene), s(&out));
    args[9] = "3";
    args.extend(["--checkpoint", s(&ckpt)]);
    let o = common::bounce(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    ckpt
}

/// `bounce resume` of `path` must fail with exit code 1 and one error line holding `expect`.
fn resume_fails(path: &Path, expect: &[&str]) {
    let o = common::bounce(&["resume", s(path), "--spp", "6", "--quiet"]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    for e in expect {
        assert!(err.contains(e), "missing {e:?} in {err}");
    }
}

#[test]
fn a_checkpoint_with_a_flipped_byte_or_a_cut_tail_is_refused() {
    let dir = common::temp_dir("corrupt-checkpoint");
    let ckpt = checkpoint_of_half_a_render(&dir);
    let good = common::bytes(&ckpt);

    // A flipped bit in the pixel data, past the header: only the checksum can tell.
    let flipped = dir.join("flipped.ckpt");
    let mut bytes = good.clone();
    let middle = bytes.len() * 3 / 4;
    bytes[middle] ^= 0x10;
    std::fs::write(&flipped, &bytes).unwrap();
    resume_fails(
        &flipped,
        &["flipped.ckpt", "the checkpoint is damaged", "checksum"],
    );

    // The same through `render --resume`.
    let scene = common::scene_path("cornell-box.gltf");
    let out = dir.join("o.exr");
    let mut args = render_args(s(&scene), s(&out));
    args.extend(["--resume", s(&flipped)]);
    let o = common::bounce(&args);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("flipped.ckpt") && err.contains("checksum"),
        "{err}"
    );

    // A tail cut off, as a full disk or a copy that stopped would leave it.
    let cut = dir.join("cut.ckpt");
    std::fs::write(&cut, &good[..good.len() - 100]).unwrap();
    resume_fails(&cut, &["cut.ckpt", "the checkpoint is truncated"]);

    // Untouched, it resumes.
    let o = common::bounce(&["resume", s(&ckpt), "--spp", "6", "--quiet"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
}

/// `path` with the first occurrence of `from` replaced by `to` (same length, so every
/// offset in the file stays where it was).
fn patched(path: &Path, from: &str, to: &str, into: &Path) {
    assert_eq!(from.len(), to.len());
    let mut bytes = common::bytes(path);
    let at = bytes
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap_or_else(|| panic!("{from:?} is not in {}", path.display()));
    bytes[at..at + to.len()].copy_from_slice(to.as_bytes());
    std::fs::write(into, bytes).unwrap();
}

#[test]
fn a_merge_part_with_a_damaged_header_is_refused_naming_it() {
    let dir = common::temp_dir("corrupt-merge");
    let scene = common::scene_path("cornell-box.gltf");
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    crate::progressive::render_sample_range(&scene, "0..2", &a, &[]);
    crate::progressive::render_sample_range(&scene, "2..4", &b, &[]);
    let merged = dir.join("m.exr");
    let merge = |second: &Path| common::bounce(&["merge", s(&a), s(second), "-o", s(&merged)]);

    // The sample range made unreadable.
    let range = dir.join("range.exr");
    patched(&b, "2..4", "2.,4", &range);
    let o = merge(&range);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("range.exr") && err.contains("bounce:sample_range"),
        "{err}"
    );

    // An attribute's type name damaged: the file is no valid OpenEXR header any more.
    let kind = dir.join("kind.exr");
    patched(&b, "string", "strinG", &kind);
    let o = merge(&kind);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("kind.exr") && !err.contains("panicked"),
        "{err}"
    );

    // The attribute that marks a partial render renamed away.
    let unmarked = dir.join("unmarked.exr");
    patched(&b, "bounce:settings", "bounce:Settings", &unmarked);
    let o = merge(&unmarked);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("unmarked.exr") && err.contains("has no bounce:settings"),
        "{err}"
    );
    assert!(
        !merged.exists(),
        "nothing is written when a part is refused"
    );

    let o = merge(&b);
    assert!(o.status.success(), "{}", common::stderr(&o));
}
