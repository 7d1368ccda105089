//! Long progressive runs: time and noise budgets, checkpoints surviving SIGKILL with a
//! bit-identical resume, SIGINT leaving complete outputs, merging sample ranges, and AOVs.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bounce::output::{read_exr, read_exr_layers};
use bounce::render::{self, PreparedScene, RenderSettings, SamplerKind, StopReason};

use crate::common;

/// The exit code of a render stopped by SIGINT or SIGTERM (see the README).
const EXIT_INTERRUPTED: i32 = 3;

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(args)
        .env("BOUNCE_VALIDATION", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bounce")
}

fn wait_for(path: &Path, limit: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < limit, "{} did not appear", path.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_time_budget_stops_within_one_batch() {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let budget = Duration::from_secs(5);
    let settings = RenderSettings {
        width: Some(64),
        height: Some(64),
        spp: u32::MAX,
        time: Some(budget),
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (_, stats) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    assert_eq!(stats.stop, StopReason::Time);
    // The last pass started before the budget ran out, and passes are short: it can overrun
    // by at most about one pass (wall / spp on average, with slack for a slow one).
    let per_pass = stats.wall.as_secs_f64() / f64::from(stats.spp);
    let over = stats.wall.as_secs_f64() - budget.as_secs_f64();
    assert!(over >= 0.0, "stopped early: {stats:?}");
    assert!(
        over <= 4.0 * per_pass + 0.25,
        "overran by {over:.3} s with {per_pass:.4} s per pass"
    );
    assert!(stats.spp > 16, "{stats:?}");
}

#[test]
fn a_noise_target_stops_where_the_reference_error_matches_it() {
    let target = 0.02f64;
    let (reference, _) = read_exr(&common::repo().join("tests/data/cornell-box-ref.exr")).unwrap();
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let settings = RenderSettings {
        width: Some(reference.width),
        height: Some(reference.height),
        spp: u32::MAX,
        noise: Some(target as f32),
        seed: 21,
        // The estimator assumes independent samples; Sobol points converge faster than it
        // predicts (its estimate is then conservative), so the comparison uses PCG.
        sampler: SamplerKind::Independent,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, stats) =
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet).unwrap();
    assert_eq!(stats.stop, StopReason::Noise, "{stats:?}");
    let estimate = stats.noise.unwrap();
    assert!(estimate <= target, "{stats:?}");
    let rel_mse = common::rel_mse(&image, &reference, &reference);
    println!(
        "noise target {target}: {} spp, estimate {estimate:.4}, relMSE vs reference {rel_mse:.3e}",
        stats.spp
    );
    let ratio = rel_mse / (target * target);
    assert!(
        (0.5..=2.0).contains(&ratio),
        "relMSE {rel_mse:.3e} is {ratio:.2}x target^2"
    );
}

fn render_args<'a>(scene: &'a str, out: &'a str, spp: &'a str) -> Vec<&'a str> {
    vec![
        "render", scene, "-o", out, "--width", "48", "--height", "48", "--spp", spp, "--seed", "5",
        "--quiet",
    ]
}

#[test]
fn a_run_killed_and_resumed_matches_an_uninterrupted_one_byte_for_byte() {
    let dir = common::temp_dir("resume-kill");
    let scene = common::scene_path("cornell-box.gltf");
    let full = dir.join("full.exr");
    let o = common::bounce(&render_args(s(&scene), s(&full), "1536"));
    assert!(o.status.success(), "{}", common::stderr(&o));

    let part = dir.join("part.exr");
    let part_png = dir.join("part.png");
    let ck = dir.join("part.ckpt");
    let mut args = render_args(s(&scene), s(&part), "1536");
    args.extend([
        "-o",
        s(&part_png),
        "--checkpoint",
        s(&ck),
        "--snapshot-every",
        "300ms",
    ]);
    let mut child = spawn(&args);
    wait_for(&ck, Duration::from_secs(60));
    std::thread::sleep(Duration::from_millis(400));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the render finished before it was killed; make it longer"
    );

    common::resume_ok(&ck, &[]);
    assert!(
        common::bytes(&part) == common::bytes(&full),
        "the resumed image differs"
    );
}

#[test]
fn resuming_with_other_settings_or_another_scene_is_refused() {
    let dir = common::temp_dir("resume-refuse");
    let scene = common::scene_path("cornell-box.gltf");
    let out = dir.join("a.exr");
    let ck = dir.join("a.ckpt");
    let mut args = render_args(s(&scene), s(&out), "4");
    args.extend(["--checkpoint", s(&ck)]);
    let o = common::bounce(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));

    // Another seed.
    let o = common::bounce(&[
        "render",
        s(&scene),
        "-o",
        s(&out),
        "--width",
        "48",
        "--height",
        "48",
        "--spp",
        "8",
        "--seed",
        "6",
        "--resume",
        s(&ck),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("seed: 5 vs 6"),
        "{}",
        common::stderr(&o)
    );

    // Another scene under the same settings.
    let furnace = common::scene_path("furnace.gltf");
    let mut args = render_args(s(&furnace), s(&out), "8");
    args.extend(["--resume", s(&ck)]);
    let o = common::bounce(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("scene data changed"),
        "{}",
        common::stderr(&o)
    );

    // The same settings continue it.
    let mut args = render_args(s(&scene), s(&out), "8");
    args.extend(["--resume", s(&ck)]);
    let o = common::bounce(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        common::stdout(&o).contains(", 8 spp,"),
        "{}",
        common::stdout(&o)
    );
}

#[test]
fn sigint_leaves_a_complete_image_and_a_valid_checkpoint() {
    let dir = common::temp_dir("sigint");
    let scene = common::scene_path("cornell-box.gltf");
    let out = dir.join("i.exr");
    let ck = dir.join("i.ckpt");
    let mut args = render_args(s(&scene), s(&out), "100000");
    args.extend(["--checkpoint", s(&ck)]);
    let child = spawn(&args);
    std::thread::sleep(Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(EXIT_INTERRUPTED),
        "{}",
        common::stderr(&o)
    );
    let (image, metadata) = read_exr(&out).unwrap();
    assert_eq!((image.width, image.height), (48, 48));
    let spp: u32 = metadata
        .iter()
        .find(|(k, _)| k == "bounce:spp")
        .unwrap()
        .1
        .parse()
        .unwrap();
    assert!(spp > 0 && spp < 100000, "spp {spp}");
    let checkpoint = bounce::film::checkpoint::read_checkpoint(&ck).unwrap();
    assert_eq!(
        checkpoint.get("samples_done"),
        Some(spp.to_string().as_str())
    );
}

/// Renders samples `range` of `scene` at 32x32 into `out`, with `extra` options.
pub(crate) fn render_sample_range(scene: &Path, range: &str, out: &Path, extra: &[&str]) {
    let mut args = vec!["--width", "32", "--height", "32", "--sample-range", range];
    args.extend_from_slice(extra);
    common::render_ok(scene, out, &args);
}

#[test]
fn merged_sample_ranges_equal_one_run() {
    let dir = common::temp_dir("merge");
    let scene = common::scene_path("cornell-box.gltf");
    let render_part = |scene: &Path, range: &str, name: &str, extra: &[&str]| -> PathBuf {
        let out = dir.join(name);
        render_sample_range(scene, range, &out, extra);
        out
    };
    let part = |range: &str, name: &str| render_part(&scene, range, name, &[]);
    let a = part("0..32", "a.exr");
    let b = part("32..64", "b.exr");
    let whole = part("0..64", "whole.exr");
    let merged = dir.join("merged.exr");
    let o = common::bounce(&["merge", s(&b), s(&a), "-o", s(&merged)]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (m, meta) = read_exr(&merged).unwrap();
    let (w, _) = read_exr(&whole).unwrap();
    assert_eq!(
        meta.iter()
            .find(|(k, _)| k == "bounce:sample_range")
            .unwrap()
            .1,
        "0..64"
    );
    for (pm, pw) in m.pixels.iter().zip(&w.pixels) {
        for c in 0..3 {
            // Averaging two f32 means in f64 vs one f32 running sum: a few ulps of the sum.
            let tolerance = 1e-5 * pw[c].abs().max(1e-3) * 64.0;
            assert!((pm[c] - pw[c]).abs() <= tolerance, "{pm:?} vs {pw:?}");
        }
    }
    // Overlapping ranges and other scenes are refused.
    let c = part("16..48", "c.exr");
    let o = common::bounce(&["merge", s(&a), s(&c), "-o", s(&dir.join("bad.exr"))]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("both contain samples 16..32"),
        "{}",
        common::stderr(&o)
    );
    // So is a part rendered with another BSDF model.
    let plain = render_part(&scene, "32..64", "plain.exr", &["--no-energy-compensation"]);
    let o = common::bounce(&["merge", s(&a), s(&plain), "-o", s(&dir.join("bad1.exr"))]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("energy_compensation"),
        "{}",
        common::stderr(&o)
    );
    let furnace = common::scene_path("furnace.gltf");
    let other = render_part(&furnace, "32..64", "other.exr", &[]);
    let o = common::bounce(&["merge", s(&a), s(&other), "-o", s(&dir.join("bad2.exr"))]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("bounce:scene"),
        "{}",
        common::stderr(&o)
    );
}

#[test]
fn aovs_of_a_plane_facing_the_camera() {
    let dir = common::temp_dir("aov");
    let scene = crate::closed_forms::write_quad(&dir, false, serde_json::json!({}));
    let out = dir.join("aov.exr");
    let o = common::bounce(&[
        "render",
        s(&scene),
        "-o",
        s(&out),
        "--width",
        "9",
        "--height",
        "9",
        "--spp",
        "16",
        "--aov",
        "albedo,normal,depth",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (width, _, layers, _) = read_exr_layers(&out).unwrap();
    let layer = |name: &str| {
        layers
            .iter()
            .find(|l| l.name == name)
            .unwrap_or_else(|| panic!("no {name} layer"))
    };
    let channel = |l: &str, c: &str| {
        layer(l)
            .channels
            .iter()
            .find(|(n, _)| n == c)
            .unwrap()
            .1
            .clone()
    };
    // The layers carry the names Blender, tev and OIDN tooling read: N, Albedo, and depth as
    // the main layer's Z.
    // The quad fills the view (yfov 0.5 at distance 3 sees a half height of 0.77 < 1).
    let (nx, ny, nz) = (channel("N", "X"), channel("N", "Y"), channel("N", "Z"));
    let (ar, ag, ab) = (
        channel("Albedo", "R"),
        channel("Albedo", "G"),
        channel("Albedo", "B"),
    );
    let depth = channel("", "Z");
    let tan_half = (0.5f64 / 2.0).tan();
    for i in 0..nx.len() {
        assert_eq!((nx[i], ny[i], nz[i]), (0.0, 0.0, 1.0), "normal at {i}");
        assert_eq!((ar[i], ag[i], ab[i]), (0.5, 0.5, 0.5), "albedo at {i}");
        // Depth: 3 / cos(angle off axis), averaged over the pixel; bound it by the pixel's
        // corners.
        let (x, y) = ((i % width as usize) as f64, (i / width as usize) as f64);
        let corner = |dx: f64, dy: f64| {
            let u = ((x + dx) / 9.0 * 2.0 - 1.0) * tan_half;
            let v = ((y + dy) / 9.0 * 2.0 - 1.0) * tan_half;
            3.0 * (1.0 + u * u + v * v).sqrt()
        };
        let corners = [
            corner(0.0, 0.0),
            corner(1.0, 0.0),
            corner(0.0, 1.0),
            corner(1.0, 1.0),
        ];
        let lo = corners.iter().cloned().fold(f64::MAX, f64::min).min(3.0);
        let hi = corners.iter().cloned().fold(f64::MIN, f64::max);
        let d = f64::from(depth[i]);
        assert!(
            d >= lo - 1e-4 && d <= hi + 1e-4,
            "depth {d} at {i} outside [{lo}, {hi}]"
        );
    }
}
