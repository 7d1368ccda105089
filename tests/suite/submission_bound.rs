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
fn a_tight_bound_cuts_every_sample_into_parts_and_keeps_the_image() {
    // One submission per sample of the whole (single-band) film: the reference cut.
    let (whole, whole_stats) = render(&RenderSettings {
        batch: Some(1),
        ..settings(6)
    });
    assert_eq!(whole_stats.batches, 6);
    // A bound no sample of 3,072 pixels can meet on any device this suite runs on.
    let (parts, stats) = render(&RenderSettings {
        max_submission: Duration::from_nanos(1),
        ..settings(6)
    });
    assert!(
        parts == whole,
        "cutting samples into parts changed the image"
    );
    // Each sample: a first part, then one-pixel parts at most twice the last (the bound
    // sizes them down to the minimum).
    assert!(
        stats.batches > 6 * 2,
        "{} submissions for 6 samples under a 1 ns bound",
        stats.batches
    );
    assert_eq!(stats.batches, stats.dispatches);
    assert_eq!(stats.spp, 6);
}

#[test]
fn the_first_sample_is_cut_and_later_ones_are_batched_whole() {
    // 12,288 pixels, three times the first part: before anything is measured, the first
    // sample goes in at least two parts.
    let size = |spp| RenderSettings {
        width: Some(128),
        height: Some(96),
        ..settings(spp)
    };
    let (_, first) = render(&size(1));
    assert!(
        first.batches >= 2,
        "the first sample went in {} submission(s)",
        first.batches
    );
    assert_eq!(first.batches, first.dispatches);
    // Once measured, whole samples fit the default bound on this film and are batched: far
    // fewer submissions than samples, and the same image as one batch of everything.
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
