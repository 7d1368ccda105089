//! Image output: linear EXR (single or multilayer) and tone-mapped sRGB PNG writers, the tone mappers, and atomic file replacement.
//!
//! Pure CPU; knows images, not scenes. Every file is written through
//! [`atomic_write`], so an interrupted or failed write never leaves a partial image
//! where a previous one was.

mod agx;
mod aov_names;
mod atomic;
mod error;
mod exr_header;
mod exr_io;
mod exr_layers;
mod neutral;
mod png_io;
mod rgba_image;
mod srgb;
mod tonemap;

use std::path::Path;

pub use self::aov_names::{read_film_exr, read_film_exr_info, write_film_exr};
pub use self::atomic::atomic_write;
pub use self::error::OutputError;
pub use self::exr_io::{read_exr, write_exr};
pub use self::exr_layers::{read_exr_info, read_exr_layers, write_exr_layers, ExrInfo, Layer};
pub use self::png_io::write_png;
pub use self::rgba_image::Image;
pub use self::srgb::linear_to_srgb;
pub use self::tonemap::{tonemap_rgb, ParseTonemapError, PngSettings, Tonemap};

/// String attributes written into the EXR header (e.g. sample count, seed, bounce
/// version); ignored for PNG.
pub type Metadata = Vec<(String, String)>;

/// An output file format, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR: scene-linear RGBA `f32` with metadata.
    Exr,
    /// PNG: tone-mapped, sRGB-encoded 8-bit RGB.
    Png,
}

/// The format for `path` from its extension, ignoring case (`.exr`, `.png`).
pub fn format_for(path: &Path) -> Result<Format, OutputError> {
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if extension.eq_ignore_ascii_case("exr") {
        Ok(Format::Exr)
    } else if extension.eq_ignore_ascii_case("png") {
        Ok(Format::Png)
    } else {
        Err(OutputError::UnsupportedFormat {
            path: path.to_path_buf(),
        })
    }
}

#[cfg(test)]
use crate::harness::temp_dir as test_dir;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_follows_the_extension_ignoring_case() {
        assert_eq!(format_for(Path::new("a/b.exr")).unwrap(), Format::Exr);
        assert_eq!(format_for(Path::new("B.EXR")).unwrap(), Format::Exr);
        assert_eq!(format_for(Path::new("c.png")).unwrap(), Format::Png);
        assert_eq!(format_for(Path::new("c.PnG")).unwrap(), Format::Png);
    }

    #[test]
    fn unknown_extension_names_the_path_and_the_supported_ones() {
        let message = format_for(Path::new("renders/out.jpg"))
            .unwrap_err()
            .to_string();
        assert!(message.contains("renders/out.jpg"), "{message}");
        assert!(message.contains(".jpg"), "{message}");
        assert!(
            message.contains(".exr") && message.contains(".png"),
            "{message}"
        );
        let message = format_for(Path::new("noext")).unwrap_err().to_string();
        assert!(
            message.contains("noext") && message.contains("no extension"),
            "{message}"
        );
    }
}
