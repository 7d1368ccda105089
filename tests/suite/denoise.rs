//! Denoising with Open Image Denoise (`--denoise`): at 16 spp the denoised Cornell box is at
//! least 5× closer to the independent reference than the raw image; the EXR keeps the raw
//! beauty beside the denoised layer and the PNG shows the denoised one; `merge` denoises the
//! merged image and `resume` keeps denoising. Where the library is absent, a missing library
//! is an error before any rendering, and the tests that need it say they are skipped.

use std::io::Write as _;
use std::path::Path;

use bounce::denoise::{self, DenoiseError, DenoiseQuality, Denoiser, DENOISED_LAYER, LIBRARY_ENV};
use bounce::film::{Aov, FilmState};
use bounce::output::{read_exr, read_film_exr, Image, Layer};
use bounce::render::{PreparedScene, RenderSettings};

use crate::common;

/// The denoiser, or None where the library is not installed, saying so on the terminal (not
/// through the test's captured output, so the skip shows in every run). A library that is
/// found but fails is a failure, not a skip.
fn denoiser() -> Option<Denoiser> {
    match Denoiser::load(DenoiseQuality::High) {
        Ok(denoiser) => Some(denoiser),
        Err(e @ DenoiseError::NotFound { .. }) => {
            let _ = writeln!(std::io::stderr(), "skipped (denoise): {e}");
            None
        }
        Err(e) => panic!("Open Image Denoise was found but failed: {e}"),
    }
}

/// The Cornell box at the reference's 64x64, `spp` samples, with the AOVs that guide the
/// denoiser.
fn cornell_film(spp: u32, seed: u32) -> FilmState {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let settings = RenderSettings {
        width: Some(64),
        height: Some(64),
        spp,
        seed,
        aovs: vec![Aov::Albedo, Aov::Normal],
        ..RenderSettings::default()
    };
    common::render_film(&prepared, &settings)
}

fn denoised_image(denoiser: &Denoiser, state: &FilmState) -> Image {
    let layers = state.layers(&[Aov::Albedo, Aov::Normal]);
    let layer = denoiser
        .denoised_layer(state.width, state.height, &layers)
        .unwrap();
    denoise::layer_image(state.width, state.height, &layer)
}

#[test]
fn denoising_16_spp_comes_at_least_5x_closer_to_the_reference() {
    let Some(denoiser) = denoiser() else { return };
    let (reference, _) = read_exr(&common::repo().join("tests/data/cornell-box-ref.exr")).unwrap();
    let raw = cornell_film(16, 0);
    let raw_error = common::rel_mse(&raw.image(), &reference, &reference);
    let denoised_error = common::rel_mse(&denoised_image(&denoiser, &raw), &reference, &reference);
    let long = common::rel_mse(&cornell_film(256, 0).image(), &reference, &reference);
    let ratio = raw_error / denoised_error;
    println!(
        "relMSE at 16 spp: raw {raw_error:.3e}, denoised {denoised_error:.3e} ({ratio:.1}x \
         lower); raw at 256 spp {long:.3e}"
    );
    assert!(ratio >= 5.0, "denoising gains only {ratio:.2}x");
}

fn exr_layer<'a>(layers: &'a [Layer], name: &str) -> Option<&'a Layer> {
    layers.iter().find(|l| l.name == name)
}

fn render_args<'a>(scene: &'a str, out: &'a [&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["render", scene];
    for o in out {
        args.extend(["-o", o]);
    }
    args.extend(["--width", "32", "--height", "32", "--quiet"]);
    args.extend_from_slice(extra);
    args
}

fn run_ok(args: &[&str]) {
    let o = common::bounce(args);
    assert!(o.status.success(), "{}", common::stderr(&o));
}

/// Relative difference small enough for one denoiser run against another of the same input.
fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-4 * (1.0 + x.abs().max(y.abs())))
}

#[test]
fn the_exr_keeps_the_raw_beauty_beside_the_denoised_layer_and_the_png_shows_it() {
    let Some(denoiser) = denoiser() else { return };
    let dir = common::temp_dir("denoise-outputs");
    let scene = common::scene_path("cornell-box.gltf");
    let scene = scene.to_str().unwrap();
    let (exr, png) = (dir.join("d.exr"), dir.join("d.png"));
    let (exr_s, png_s) = (exr.to_str().unwrap(), png.to_str().unwrap());
    run_ok(&render_args(
        scene,
        &[exr_s, png_s],
        &["--spp", "8", "--denoise"],
    ));
    let plain = dir.join("plain.exr");
    run_ok(&render_args(
        scene,
        &[plain.to_str().unwrap()],
        &["--spp", "8", "--aov", "albedo,normal"],
    ));

    let (w, h, layers, _) = read_film_exr(&exr).unwrap();
    let (_, _, plain_layers, _) = read_film_exr(&plain).unwrap();
    // Denoising adds a layer and changes no sample.
    let without: Vec<&Layer> = layers.iter().filter(|l| l.name != DENOISED_LAYER).collect();
    assert_eq!(without, plain_layers.iter().collect::<Vec<_>>());
    let denoised = exr_layer(&layers, DENOISED_LAYER).expect("a denoised layer");
    let expected = denoiser.denoised_layer(w, h, &plain_layers).unwrap();
    for c in ["R", "G", "B"] {
        assert!(close(
            denoised.channel(c).unwrap(),
            expected.channel(c).unwrap()
        ));
    }
    assert_ne!(
        denoised.channel("R"),
        exr_layer(&layers, "").unwrap().channel("R")
    );

    // The PNG is the denoised image tone mapped, not the raw one.
    let shown = image::open(&png).unwrap().to_rgb8();
    let write = |image: &Image, name: &str| {
        let path = dir.join(name);
        bounce::output::write_png(&path, image, &Default::default()).unwrap();
        image::open(&path).unwrap().to_rgb8()
    };
    let from_denoised = write(&denoise::layer_image(w, h, denoised), "from-denoised.png");
    let (raw, _) = read_exr(&plain).unwrap();
    assert_eq!(shown, from_denoised);
    assert_ne!(shown, write(&raw, "from-raw.png"));
}

fn layer_values(path: &Path, layer: &str, channel: &str) -> Vec<f32> {
    let (_, _, layers, _) = read_film_exr(path).unwrap();
    exr_layer(&layers, layer)
        .and_then(|l| l.channel(channel))
        .unwrap_or_else(|| panic!("{}: no {layer}.{channel}", path.display()))
        .to_vec()
}

#[test]
fn merge_denoises_the_merged_image_and_resume_keeps_denoising() {
    let Some(denoiser) = denoiser() else { return };
    let dir = common::temp_dir("denoise-merge");
    let scene = common::scene_path("cornell-box.gltf");
    let scene = scene.to_str().unwrap();
    let parts: Vec<_> = ["0..4", "4..12"]
        .iter()
        .enumerate()
        .map(|(i, range)| {
            let part = dir.join(format!("part{i}.exr"));
            let out = part.to_str().unwrap().to_owned();
            run_ok(&render_args(
                scene,
                &[&out],
                &["--sample-range", range, "--denoise"],
            ));
            part
        })
        .collect();
    let (plain, denoised) = (dir.join("plain.exr"), dir.join("denoised.exr"));
    let merge = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "merge",
            parts[0].to_str().unwrap(),
            parts[1].to_str().unwrap(),
        ];
        args.extend(["-o", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        run_ok(&args);
    };
    merge(&plain, &[]);
    merge(&denoised, &["--denoise"]);

    // Without --denoise the parts' denoised layers are dropped, not averaged.
    let (w, h, plain_layers, _) = read_film_exr(&plain).unwrap();
    assert!(exr_layer(&plain_layers, DENOISED_LAYER).is_none());
    // With it, the merged image is denoised: not the average of the denoised parts.
    let expected = denoiser.denoised_layer(w, h, &plain_layers).unwrap();
    let merged_r = layer_values(&denoised, DENOISED_LAYER, "R");
    assert!(close(&merged_r, expected.channel("R").unwrap()));
    let (a, b) = (
        layer_values(&parts[0], DENOISED_LAYER, "R"),
        layer_values(&parts[1], DENOISED_LAYER, "R"),
    );
    let averaged: Vec<f32> = a
        .iter()
        .zip(&b)
        .map(|(a, b)| (4.0 * a + 8.0 * b) / 12.0)
        .collect();
    assert!(!close(&merged_r, &averaged));

    // A checkpointed --denoise render resumed: its outputs are denoised again at the end.
    let (out, ckpt) = (dir.join("resumed.exr"), dir.join("resumed.ckpt"));
    run_ok(&render_args(
        scene,
        &[out.to_str().unwrap()],
        &[
            "--spp",
            "4",
            "--denoise",
            "--checkpoint",
            ckpt.to_str().unwrap(),
        ],
    ));
    let before = layer_values(&out, DENOISED_LAYER, "R");
    common::resume_ok(&ckpt, &["--spp", "8"]);
    let after = layer_values(&out, DENOISED_LAYER, "R");
    assert_ne!(before, after, "the resumed render is denoised again");
}

#[test]
fn a_missing_library_stops_denoising_renders_before_they_start() {
    let dir = common::temp_dir("denoise-missing");
    let out = dir.join("never.png");
    let scene = common::scene_path("cornell-box.gltf");
    let o = common::bounce_with_env(
        &render_args(
            scene.to_str().unwrap(),
            &[out.to_str().unwrap()],
            &["--denoise"],
        ),
        &[(LIBRARY_ENV, "/nonexistent/libOpenImageDenoise.so.2")],
    );
    let stderr = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    for part in [
        "--denoise",
        "/nonexistent/libOpenImageDenoise.so.2",
        "scripts/install_oidn.sh",
        LIBRARY_ENV,
    ] {
        assert!(stderr.contains(part), "{stderr}");
    }
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(!out.exists());
}
