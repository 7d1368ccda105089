//! The bundled Cornell box against a reference rendered by an independent renderer (Mitsuba 3,
//! scripts/reference_cornell.py). Two independent bounce renders give the variance their
//! noise predicts; the image must match the reference in relative MSE and mean luminance
//! within that prediction.

use bounce::output::{read_exr, Image};
use bounce::render::{self, PreparedScene, RenderSettings};

use crate::common;

const SPP: u32 = 512;

fn render(prepared: &PreparedScene, width: u32, height: u32, seed: u32) -> Image {
    let settings = RenderSettings {
        width: Some(width),
        height: Some(height),
        spp: SPP,
        seed,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

#[test]
fn cornell_box_matches_the_mitsuba_reference() {
    let (reference, _) = read_exr(&common::repo().join("tests/data/cornell-box-ref.exr"))
        .expect("tests/data/cornell-box-ref.exr (made by scripts/reference_cornell.py)");
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let a = render(&prepared, reference.width, reference.height, 11);
    let b = render(&prepared, reference.width, reference.height, 12);

    // E[relMSE(a, ref)] = noise(a) + bias^2 + noise(ref), and E[relMSE(a, b)] = 2 noise(a).
    let noise = common::rel_mse(&a, &b, &reference) / 2.0;
    let error_a = common::rel_mse(&a, &reference, &reference);
    let error_b = common::rel_mse(&b, &reference, &reference);
    // The reference has 256x our spp, so its own noise is well under 1% of ours. The mean of
    // the two errors scatters by about 10% around its expectation (measured: the two errors
    // differ by up to 30%), which the 1.2 margin covers; a bias shows as an excess over it.
    let bound = 1.2 * noise;
    println!("relMSE vs reference {error_a:.3e} / {error_b:.3e}; noise predicts {noise:.3e}");
    assert!(
        (error_a + error_b) / 2.0 <= bound,
        "relMSE vs reference {error_a:.3e} / {error_b:.3e}, noise predicts {noise:.3e}"
    );

    // Mean luminance: pixels are independent, so Var(mean) = sum of per-pixel variances / N^2.
    let n = a.pixels.len() as f64;
    let var_sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| (common::luminance(*pa) - common::luminance(*pb)).powi(2) / 2.0)
        .sum();
    let sigma = (var_sum / (n * n)).sqrt();
    let mean_ref = common::mean_luminance(&reference);
    println!(
        "mean luminance {:.5} / {:.5}, reference {mean_ref:.5}, sigma {sigma:.2e}",
        common::mean_luminance(&a),
        common::mean_luminance(&b)
    );
    for (image, name) in [(&a, "a"), (&b, "b")] {
        let mean = common::mean_luminance(image);
        assert!(
            (mean - mean_ref).abs() <= 4.0 * sigma,
            "render {name}: mean luminance {mean:.5} vs reference {mean_ref:.5} (sigma {sigma:.2e})"
        );
    }
}
