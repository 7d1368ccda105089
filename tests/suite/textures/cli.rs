//! What the binary says about textured files: required extensions it lacks are errors naming
//! them, optional ones warnings; broken images are errors naming the image; `bounce info`
//! lists textures, vertex attributes and extensions.

use std::path::Path;

use super::plane::{Plane, Texels};
use crate::common;

fn arg(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Runs `bounce args`; checks a clean failure (exit 1, one error line naming `expect`).
fn fails(args: &[&str], expect: &[&str]) {
    let o = common::bounce(args);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    for e in expect {
        assert!(errors[0].contains(e), "{err:?} does not mention {e:?}");
    }
}

#[test]
fn a_required_extension_bounce_lacks_is_an_error_naming_it() {
    let dir = common::temp_dir("tex-required");
    for extension in ["MSFT_texture_dds", "KHR_materials_pbrSpecularGlossiness"] {
        let mut plane = Plane::new(Texels::distinct(2, 2));
        plane.extensions_used = vec![extension];
        plane.extensions_required = vec![extension];
        let path = plane.write(&dir, extension);
        let expect = [
            "requires extension",
            extension,
            "which bounce does not support",
        ];
        fails(&["info", arg(&path)], &expect);
        if extension == "MSFT_texture_dds" {
            let out = dir.join("out.exr");
            fails(&["render", arg(&path), "-o", arg(&out), "--quiet"], &expect);
            assert!(!out.exists());
        }
    }
}

#[test]
fn an_optional_extension_bounce_lacks_is_a_warning_naming_it() {
    let dir = common::temp_dir("tex-optional");
    let mut plane = Plane::new(Texels::distinct(2, 2));
    plane.extensions_used = vec!["KHR_materials_pbrSpecularGlossiness", "MSFT_texture_dds"];
    let path = plane.write(&dir, "optional");
    let o = common::bounce(&["info", arg(&path)]);
    let err = common::stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.starts_with("warning: "), "{err}");
    assert!(
        err.contains(
            "optional.gltf: ignoring unsupported optional extension(s): KHR_materials_pbrSpecularGlossiness, MSFT_texture_dds"
        ),
        "{err}"
    );
}

#[test]
fn info_lists_textures_attributes_and_extensions() {
    let dir = common::temp_dir("tex-info");
    let mut plane = Plane::new(Texels::distinct(4, 2));
    plane.colors = Some([[255; 4], [255; 4], [255; 4]]);
    plane.extensions_used = vec!["KHR_texture_transform"];
    let path = plane.write(&dir, "info");
    let o = common::bounce(&["info", arg(&path)]);
    let out = common::stdout(&o);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        out.contains("textures   1 (1 images, 32 B of RGBA8 texels)"),
        "{out}"
    );
    assert!(out.contains("attributes TEXCOORD_0, COLOR_0"), "{out}");
    assert!(out.contains("extensions KHR_texture_transform"), "{out}");
    // The kernel features the scene needs: a textured plane keeps the texture code.
    assert!(
        out.lines()
            .any(|l| l.starts_with("kernel ") && l.contains("textures")),
        "{out}"
    );
}

#[test]
fn broken_images_are_errors_and_unknown_formats_warnings() {
    let dir = common::temp_dir("tex-broken");
    let plane = Plane::new(Texels::distinct(2, 2));
    let path = plane.write(&dir, "broken");
    let image = dir.join("broken texture.png");
    // Cut the PNG short: its data cannot be decoded.
    let png = std::fs::read(&image).unwrap();
    std::fs::write(&image, &png[..png.len() / 2]).unwrap();
    fails(
        &["info", arg(&path)],
        &["broken.gltf: image 0: cannot decode its PNG data"],
    );
    std::fs::remove_file(&image).unwrap();
    fails(
        &["info", arg(&path)],
        &["image 0: cannot read", "broken texture.png"],
    );
    // Another format (a GIF signature): the texture is dropped with a warning.
    std::fs::write(&image, b"GIF89a\x01\x00\x01\x00").unwrap();
    let o = common::bounce(&["info", arg(&path)]);
    let err = common::stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("image 0 (used by texture 0) is not PNG, JPEG, WebP or KTX2"),
        "{err}"
    );
    assert!(common::stdout(&o).contains("textures   0"));
}
