//! Same scene, settings and seed give bit-identical output, however the samples are batched.

use bounce::render::{self, PreparedScene, RenderSettings};

use crate::common;

fn render_batched(prepared: &PreparedScene, batch: u32, seed: u32) -> (Vec<[f32; 4]>, u32) {
    let settings = RenderSettings {
        width: Some(32),
        height: Some(32),
        spp: 64,
        seed,
        batch: Some(batch),
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let (image, stats) =
        render::render_prepared(&context, prepared, &settings, &mut render::Quiet).unwrap();
    (image.pixels, stats.batches)
}

#[test]
fn one_batch_of_64_equals_eight_of_8_bit_for_bit() {
    // The large scene: curved, smooth-shaded surfaces make paths chaotic, so any rounding
    // difference between batchings shows (a loop over samples inside the kernel once did).
    let prepared = PreparedScene::load(&common::scene_path("blob-field.glb")).unwrap();
    let (one, batches_one) = render_batched(&prepared, 64, 7);
    let (eight, batches_eight) = render_batched(&prepared, 8, 7);
    assert_eq!((batches_one, batches_eight), (1, 8));
    for batch in [1, 17, 63] {
        assert!(
            render_batched(&prepared, batch, 7).0 == one,
            "batches of {batch} changed the image"
        );
    }
    let same = one
        .iter()
        .zip(&eight)
        .all(|(a, b)| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(same, "batching changed the image");
    // And the seed matters, so the comparison above could fail.
    let (other, _) = render_batched(&prepared, 64, 8);
    assert_ne!(one, other, "a different seed gave the same image");
}

#[test]
fn same_seed_gives_a_byte_identical_exr() {
    let dir = common::temp_dir("determinism-exr");
    let scene = common::scene_path("cornell-box.gltf");
    let mut files = Vec::new();
    for run in 0..2 {
        let out = dir.join(format!("run{run}.exr"));
        let o = common::bounce(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "16",
            "--seed",
            "3",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        files.push(common::bytes(&out));
    }
    assert!(files[0] == files[1], "two runs with one seed differ");
}
