//! Writes that fail: a file-size limit (what `ulimit -f` sets, here through `prlimit`), a
//! full disk (a 64 KiB tmpfs the test mounts, where it may), a directory the writer may not
//! write into (EACCES) and a directory removed while a render runs. Each failure must be one line naming the file and
//! the cause, leave the previous file as it was and no temporary file behind; a failed
//! snapshot must not stop the render, and a failed final write exits with code 1.
//!
//! The file-size limit is tried on `bounce merge`, which writes an EXR without a device, and
//! on a render after its first snapshot: lavapipe backs device memory with memory files that
//! count against the same limit, so a limit small enough for a test image, set before the
//! driver has made them, stops the driver itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bounce::harness::TempDir;
use bounce::output::read_exr;

use crate::common;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The names of the files in `dir`, sorted.
fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read the test directory")
        .map(|e| {
            e.expect("directory entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

fn lines_with<'a>(text: &'a str, needle: &str) -> Vec<&'a str> {
    text.lines().filter(|l| l.contains(needle)).collect()
}

/// Renders samples `range` of the Cornell box at 32 x 32 into `out`.
fn render_part(out: &Path, range: &str) {
    let scene = common::scene_path("cornell-box.gltf");
    crate::progressive::render_sample_range(&scene, range, out, &[]);
}

/// Two parts to merge in `dir` (samples 0..2 and 2..4), and the merge's output path, where a
/// previous file already is: (a, b, merged).
fn merge_inputs(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    render_part(&a, "0..2");
    render_part(&b, "2..4");
    let merged = dir.join("merged.exr");
    std::fs::write(&merged, PREVIOUS).unwrap();
    (a, b, merged)
}

/// What merge_inputs leaves at the output path.
const PREVIOUS: &[u8] = b"the previous image";

/// The merge into `dir`/merged.exr failed as a write must: exit code 1, one error line
/// naming the file and `cause`, the previous file intact, no temporary file left.
fn assert_merge_write_failed(o: &std::process::Output, dir: &Path, cause: &str) {
    let err = common::stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let errors = lines_with(&err, "error:");
    assert_eq!(errors.len(), 1, "{err}");
    assert!(
        errors[0].contains("merged.exr") && errors[0].contains(cause),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("merged.exr")).unwrap(), PREVIOUS);
    assert_eq!(
        files_in(dir),
        ["a.exr", "b.exr", "merged.exr"],
        "a temporary file was left"
    );
}

#[test]
fn a_write_past_the_file_size_limit_is_an_error_and_keeps_the_old_file() {
    let dir = common::temp_dir("write-fail-size");
    let (a, b, merged) = merge_inputs(&dir);
    // The merged 32 x 32 EXR is well over 2 KiB. Without a SIGXFSZ handler the signal would
    // kill bounce part way through the write.
    let o = Command::new("prlimit")
        .args(["--fsize=2048", "--", env!("CARGO_BIN_EXE_bounce"), "merge"])
        .args([s(&a), s(&b), "-o", s(&merged)])
        .output()
        .expect("run prlimit (util-linux)");
    assert_merge_write_failed(&o, &dir, "File too large");
}

/// Runs `bounce args` as a user who may not write into `dir`. As root, which no permission
/// stops, through `setpriv` as the unprivileged `nobody` (uid 65534); otherwise as this user
/// with `dir` made read-only for the run. None (and a note why) where neither can be done.
fn bounce_without_write_permission(dir: &Path, args: &[&str]) -> Option<std::process::Output> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let bin = env!("CARGO_BIN_EXE_bounce");
    // The test created `dir`, so its owner is the user the tests run as.
    if std::fs::metadata(dir).unwrap().uid() == 0 {
        let as_nobody = |args: &[&str]| {
            Command::new("setpriv")
                .args([
                    "--reuid=65534",
                    "--regid=65534",
                    "--clear-groups",
                    "--",
                    bin,
                ])
                .args(args)
                .output()
        };
        // nobody must be able to run the binary at all (a checkout under /root is not).
        match as_nobody(&["--version"]) {
            Ok(o) if o.status.success() => {}
            other => {
                eprintln!(
                    "skipped: as root, and nobody cannot run {bin} through setpriv: {other:?}"
                );
                return None;
            }
        }
        return Some(as_nobody(args).expect("run setpriv"));
    }
    let set_mode = |mode| std::fs::set_permissions(dir, std::fs::Permissions::from_mode(mode));
    set_mode(0o555).unwrap();
    let o = Command::new(bin).args(args).output();
    set_mode(0o755).unwrap();
    Some(o.expect("run bounce"))
}

#[test]
fn a_write_into_a_directory_without_permission_is_an_error_and_keeps_the_old_file() {
    let dir = common::temp_dir("write-fail-eacces");
    let (a, b, merged) = merge_inputs(&dir);
    let args = ["merge", s(&a), s(&b), "-o", s(&merged)];
    if let Some(o) = bounce_without_write_permission(&dir, &args) {
        assert_merge_write_failed(&o, &dir, "Permission denied");
    }
}

/// Starts a 32 x 32 Cornell box render of `spp` samples to `out`, with a snapshot of it and
/// of the checkpoint `ck` every 100 ms, and returns once the first snapshot is on disk.
fn spawn_snapshotting_render(out: &Path, ck: &Path, spp: u32) -> std::process::Child {
    let scene = common::scene_path("cornell-box.gltf");
    let child = Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(["render", s(&scene), "--width", "32", "--height", "32"])
        .args(["--spp", &spp.to_string(), "--quiet", "-o", s(out)])
        .args(["--checkpoint", s(ck), "--snapshot-every", "100ms"])
        .env("BOUNCE_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bounce");
    let start = Instant::now();
    while !ck.exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "no snapshot");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

#[test]
fn a_failed_snapshot_warns_once_and_the_render_goes_on_to_its_end() {
    let dir = common::temp_dir("write-fail-snapshot");
    let gone = dir.join("removed");
    std::fs::create_dir(&gone).unwrap();
    let (out, ck) = (dir.join("out.exr"), gone.join("render.ckpt"));
    let spp = 1500;
    let child = spawn_snapshotting_render(&out, &ck, spp);
    // The first snapshot lands; then the checkpoint's directory goes away. A snapshot may
    // create its temporary file there while the directory is being emptied, so try again.
    let start = Instant::now();
    while let Err(e) = std::fs::remove_dir_all(&gone) {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "removing {gone:?}: {e}"
        );
    }
    let o = child.wait_with_output().unwrap();
    let err = common::stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "the final checkpoint write must fail: {err}"
    );
    // Several snapshots failed the same way; one warning says so.
    let warnings = lines_with(&err, "warning: a snapshot failed, rendering goes on");
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].contains("render.ckpt"), "{err}");
    let errors = lines_with(&err, "error:");
    assert_eq!(errors.len(), 1, "{err}");
    assert!(errors[0].contains("render.ckpt"), "{err}");
    // The render went on to its last sample: the image, written before the checkpoint, has
    // them all.
    let (_, meta) = read_exr(&out).unwrap();
    let spp_written = meta.iter().find(|(k, _)| k == "bounce:spp").map(|(_, v)| v);
    assert_eq!(spp_written.map(String::as_str), Some("1500"), "{meta:?}");
    assert_eq!(files_in(&dir), ["out.exr"], "a temporary file was left");
}

#[test]
fn a_file_size_limit_set_mid_render_fails_the_snapshots_and_the_final_write() {
    // The limit is set on the running process after its first snapshot, once lavapipe has
    // made its memory files (see above), so every later write of the image and the
    // checkpoint returns EFBIG: the snapshots warn once, the render goes on, the final write
    // exits 1, and both files stay valid earlier versions.
    let dir = common::temp_dir("write-fail-fsize-mid");
    let (out, ck) = (dir.join("out.exr"), dir.join("render.ckpt"));
    let spp = 1500;
    let child = spawn_snapshotting_render(&out, &ck, spp);
    let limited = Command::new("prlimit")
        .args(["--pid", &child.id().to_string(), "--fsize=1024"])
        .status()
        .expect("run prlimit (util-linux)");
    assert!(limited.success());
    let o = child.wait_with_output().unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "the final write must fail: {err}");
    let warnings = lines_with(&err, "warning: a snapshot failed, rendering goes on");
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].contains("File too large"), "{err}");
    let errors = lines_with(&err, "error:");
    assert_eq!(errors.len(), 1, "{err}");
    assert!(
        errors[0].contains("out.exr") && errors[0].contains("File too large"),
        "{err}"
    );
    // What is on disk is the last snapshot that was written in full.
    let (_, meta) = read_exr(&out).unwrap();
    let written = meta.iter().find(|(k, _)| k == "bounce:spp").map(|(_, v)| v);
    let written: u32 = written.unwrap().parse().unwrap();
    assert!(written > 0 && written < spp, "{written} spp in the image");
    let checkpoint = bounce::film::checkpoint::read_checkpoint(&ck).expect("valid");
    assert!(checkpoint.get("samples_done").is_some());
    assert_eq!(
        files_in(&dir),
        ["out.exr", "render.ckpt"],
        "a temporary file was left"
    );
}

/// A tmpfs of `size` mounted on a fresh directory, unmounted on drop; `None` (with a note)
/// where this process may not mount one (it needs root or CAP_SYS_ADMIN).
struct SmallFilesystem {
    mount_point: std::path::PathBuf,
    /// Holds the mount point; removed after the unmount.
    _parent: TempDir,
}

impl SmallFilesystem {
    fn mount(test: &str, size: &str) -> Option<SmallFilesystem> {
        let base = common::temp_dir(test);
        let dir = base.join("small");
        std::fs::create_dir(&dir).unwrap();
        let mounted = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                s(&dir),
            ])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success());
        if !mounted {
            println!("skipped: cannot mount a small tmpfs here (needs root or CAP_SYS_ADMIN)");
            return None;
        }
        Some(SmallFilesystem {
            mount_point: dir,
            _parent: base,
        })
    }
}

impl Drop for SmallFilesystem {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.mount_point).status();
    }
}

#[test]
fn a_full_disk_fails_the_snapshots_and_the_final_write() {
    // 64 KiB hold the first snapshot (a 32 x 32 EXR of about 17 KiB and a 32 KiB checkpoint)
    // but not a second copy of either beside it, which an atomic write needs: later writes
    // fail with ENOSPC.
    let Some(fs) = SmallFilesystem::mount("write-fail-enospc", "64k") else {
        return;
    };
    let scene = common::scene_path("cornell-box.gltf");
    let (out, ck) = (
        fs.mount_point.join("out.exr"),
        fs.mount_point.join("render.ckpt"),
    );
    let o = common::bounce(&[
        "render",
        s(&scene),
        "--width",
        "32",
        "--height",
        "32",
        "--spp",
        "600",
        "--quiet",
        "-o",
        s(&out),
        "--checkpoint",
        s(&ck),
        "--snapshot-every",
        "100ms",
    ]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "the final write must fail: {err}");
    let warnings = lines_with(&err, "warning: a snapshot failed, rendering goes on");
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].contains("No space left on device"), "{err}");
    let errors = lines_with(&err, "error:");
    assert_eq!(errors.len(), 1, "{err}");
    assert!(errors[0].contains("No space left on device"), "{err}");
    // The files are whole earlier versions, and no temporary file is left.
    read_exr(&out).expect("the image on disk is a complete EXR");
    bounce::film::checkpoint::read_checkpoint(&ck).expect("the checkpoint is valid");
    assert_eq!(
        files_in(&fs.mount_point),
        ["out.exr", "render.ckpt"],
        "a temporary file was left"
    );
}
