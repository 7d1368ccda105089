//! Every submission stays within `max_submission`, the first included: a band whose one
//! sample would take longer (or whose speed nothing has measured yet, as before its first
//! sample) is submitted in parts, a sample at a time. Parts change how the work is cut, never
//! the image: each pixel still takes one path per sample, whatever its part.

use std::time::Duration;

use bounce::render::{self, PreparedScene, RenderSettings, RenderStats};

use crate::common;

fn render(settings: &RenderSettings) -> (Vec<u32>, RenderStats) {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let context = common::gpu();
    let (image, stats) =
        render::render_prepared(&context, &prepared, settings, &mut render::Quiet).unwrap();
    let bits = image.pixels.iter().flatten().map(|x| x.to_bits()).collect();
    (bits, stats)
}

fn settings(spp: u32) -> RenderSettings {
    RenderSettings {
        width: Some(64),
        height: Some(48),
        spp,
        seed: 2,
        ..RenderSettings::default()
    }
}

#[test]
fn under_a_bound_no_part_can_meet_every_sample_after_the_first_goes_pixel_by_pixel() {
    // A 16x12 film: one band of 192 pixels, fewer than the first part takes.
    let small = |spp| RenderSettings {
        width: Some(16),
        height: Some(12),
        ..settings(spp)
    };
    // One submission per sample of the whole band: the reference cut.
    let (whole, whole_stats) = render(&RenderSettings {
        batch: Some(1),
        ..small(4)
    });
    assert_eq!(whole_stats.batches, 4);
    // A bound no pixel can meet: the first sample goes as one part (nothing is measured yet,
    // and the band is smaller than a first part); once measured, every later sample goes in
    // parts of the least size, one pixel.
    let (parts, stats) = render(&RenderSettings {
        max_submission: Duration::from_nanos(1),
        ..small(4)
    });
    assert!(
        parts == whole,
        "cutting samples into parts changed the image"
    );
    assert_eq!(stats.batches, 1 + 3 * 192);
    assert_eq!(stats.dispatches, stats.batches);
    assert_eq!(stats.spp, 4);
}

#[test]
fn the_first_sample_is_cut_and_later_ones_are_batched_whole() {
    // 12,288 pixels, three times the first part: before anything is measured, the first
    // sample goes in at least two parts, whatever the bound. The bound is generous so that a
    // whole sample fits it on any device (on Mesa 22.3 one sample of this film can take more
    // than half the default 100 ms).
    let size = |spp| RenderSettings {
        width: Some(128),
        height: Some(96),
        max_submission: Duration::from_secs(10),
        ..settings(spp)
    };
    let (_, first) = render(&size(1));
    assert!(
        first.batches >= 2,
        "the first sample went in {} submission(s)",
        first.batches
    );
    assert_eq!(first.batches, first.dispatches);
    // Once measured, whole samples fit the bound and are batched: far fewer submissions than
    // samples, and the same image as one batch of everything.
    let (default_cut, stats) = render(&size(32));
    let (whole, _) = render(&RenderSettings {
        batch: Some(32),
        ..size(32)
    });
    assert!(default_cut == whole, "the default cut changed the image");
    assert!(
        stats.batches < 32,
        "{} submissions for 32 samples: later samples were not batched",
        stats.batches
    );
}
