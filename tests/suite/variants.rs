//! `KHR_materials_variants` (`--variant`): on SheenChair, whose first variant maps every
//! primitive to the material it has anyway, that variant renders the default image bit for
//! bit and the second variant another; `bounce info` lists them; an unknown one is an error
//! naming them; a checkpoint keeps the variant for `resume`.

use std::path::{Path, PathBuf};

use crate::common;
use crate::common::exr_pixels as pixels;

fn chair() -> Option<PathBuf> {
    Some(common::gltf_assets()?.join("SheenChair/SheenChair.gltf"))
}

fn render(chair: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec!["--width", "32", "--height", "32", "--spp", "4"];
    args.extend_from_slice(extra);
    common::render_ok(chair, out, &args);
}

#[test]
fn a_variant_swaps_the_materials_it_maps_and_the_default_is_the_primitives_own() {
    let Some(chair) = chair() else { return };
    let dir = common::temp_dir("variants");
    let out = |name: &str| dir.join(name);
    render(&chair, &out("default.exr"), &[]);
    render(&chair, &out("mango.exr"), &["--variant", "Mango Velvet"]);
    render(
        &chair,
        &out("peacock.exr"),
        &["--variant", "Peacock Velvet"],
    );
    render(&chair, &out("index1.exr"), &["--variant", "1"]);
    assert_eq!(pixels(&out("mango.exr")), pixels(&out("default.exr")));
    assert_ne!(pixels(&out("peacock.exr")), pixels(&out("default.exr")));
    assert_eq!(pixels(&out("index1.exr")), pixels(&out("peacock.exr")));
    // Chosen by index or by name, the render records the name: one identity, so they merge.
    let settings = |name: &str| common::recorded_settings(&out(name));
    assert_eq!(settings("index1.exr"), settings("peacock.exr"));
    assert!(settings("peacock.exr").contains("variant=Peacock%20Velvet"));
    assert!(!settings("default.exr").contains("variant"));

    let info = common::bounce(&["info", chair.to_str().unwrap()]);
    let text = common::stdout(&info);
    assert!(
        text.contains("variants   \"Mango Velvet\", \"Peacock Velvet\""),
        "{text}"
    );
    assert!(
        text.contains("KHR_materials_variants") && !text.contains("KHR_materials_variants (not"),
        "{text}"
    );

    let wrong = common::bounce(&[
        "render",
        chair.to_str().unwrap(),
        "--variant",
        "Teal",
        "-o",
        out("never.png").to_str().unwrap(),
    ]);
    let stderr = common::stderr(&wrong);
    assert_eq!(wrong.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("\"Teal\"") && stderr.contains("\"Mango Velvet\", \"Peacock Velvet\""),
        "{stderr}"
    );
    assert!(!out("never.png").exists());
}

#[test]
fn a_checkpoint_resumes_the_variant_it_was_rendered_with() {
    let Some(chair) = chair() else { return };
    let dir = common::temp_dir("variants-resume");
    let whole = dir.join("whole.exr");
    render(&chair, &whole, &["--variant", "Peacock Velvet"]);
    let resumed = dir.join("resumed.exr");
    let ckpt = dir.join("resumed.ckpt");
    common::render_ok(
        &chair,
        &resumed,
        &[
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "2",
            "--variant",
            "Peacock Velvet",
            "--checkpoint",
            ckpt.to_str().unwrap(),
        ],
    );
    common::resume_ok(&ckpt, &["--spp", "4"]);
    assert_eq!(pixels(&resumed), pixels(&whole));
}
