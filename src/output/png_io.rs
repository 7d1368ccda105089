//! PNG output: exposure, tone mapping and sRGB encoding to 8-bit RGB.

use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

use super::atomic::atomic_write;
use super::srgb::{linear_to_srgb, quantize_u8};
use super::{tonemap_rgb, Image, OutputError, PngSettings};

/// Writes `image` as an 8-bit sRGB RGB PNG: per pixel [`tonemap_rgb`], then
/// [`linear_to_srgb`], then rounding half up to 8 bits. Alpha is dropped (the
/// renderer's alpha is coverage, and a display image is viewed opaque).
pub fn write_png(path: &Path, image: &Image, settings: &PngSettings) -> Result<(), OutputError> {
    image.validate(path)?;
    let bytes = encode_rgb8(image, settings);
    atomic_write(path, |writer| {
        PngEncoder::new(&mut *writer)
            .write_image(&bytes, image.width, image.height, ExtendedColorType::Rgb8)
            .map_err(|source| OutputError::PngEncode {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// The display-referred 8-bit RGB bytes of `image`, rows top to bottom.
fn encode_rgb8(image: &Image, settings: &PngSettings) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|&[r, g, b, _]| {
            tonemap_rgb([r, g, b], settings).map(|c| quantize_u8(linear_to_srgb(c)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::{test_dir, Tonemap};
    use super::*;

    #[test]
    fn known_image_reads_back_with_expected_bytes() {
        let dir = test_dir("png-known");
        let path = dir.join("known.png");
        let mut image = Image::new(3, 2);
        // Row 0: black, white, linear 0.5 (sRGB 0.735356 -> 187.52 -> 188).
        // Row 1: over-range and negative (clamped), NaN (0), and the breakpoint
        // 0.0031308 (sRGB 0.04045 -> 10.31 -> 10), one per channel.
        image.pixels = vec![
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0, 0.0],
            [0.5, 0.5, 0.5, 1.0],
            [4.0, -1.0, f32::NAN, 1.0],
            [0.003_130_8, 0.0, 1.0, 1.0],
            // sRGB(0.2) = 1.055 * 0.2^(1/2.4) - 0.055 = 0.484529 -> 123.56 -> 124.
            [0.2, 0.2, 0.2, 1.0],
        ];
        let settings = PngSettings {
            exposure_ev: 0.0,
            tonemap: Tonemap::Clamp,
        };
        write_png(&path, &image, &settings).unwrap();

        let decoded = image::open(&path).unwrap();
        assert_eq!(decoded.color(), image::ColorType::Rgb8);
        let rgb = decoded.to_rgb8();
        assert_eq!(rgb.dimensions(), (3, 2));
        let expected: [[u8; 3]; 6] = [
            [0, 0, 0],
            [255, 255, 255],
            [188, 188, 188],
            [255, 0, 0],
            [10, 0, 255],
            [124, 124, 124],
        ];
        for (i, want) in expected.iter().enumerate() {
            let (x, y) = (i as u32 % 3, i as u32 / 3);
            assert_eq!(rgb.get_pixel(x, y).0, *want, "pixel ({x}, {y})");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exposure_and_tonemapper_are_applied() {
        let dir = test_dir("png-settings");
        let path = dir.join("gray.png");
        let mut image = Image::new(1, 1);
        image.pixels[0] = [0.25, 0.25, 0.25, 1.0];
        // +1 EV turns 0.25 into 0.5, which clamp maps to sRGB 188.
        let plus_one = PngSettings {
            exposure_ev: 1.0,
            tonemap: Tonemap::Clamp,
        };
        write_png(&path, &image, &plus_one).unwrap();
        assert_eq!(
            image::open(&path).unwrap().to_rgb8().get_pixel(0, 0).0,
            [188; 3]
        );
        // Neutral at 0.25: 0.25 - 0.04 = 0.21 -> sRGB 0.495610 -> 126.38 -> 126.
        let neutral = PngSettings {
            exposure_ev: 0.0,
            tonemap: Tonemap::Neutral,
        };
        write_png(&path, &image, &neutral).unwrap();
        assert_eq!(
            image::open(&path).unwrap().to_rgb8().get_pixel(0, 0).0,
            [126; 3]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn invalid_image_is_refused_before_touching_the_file() {
        let dir = test_dir("png-invalid");
        let path = dir.join("bad.png");
        std::fs::write(&path, b"keep").unwrap();
        let mut image = Image::new(2, 2);
        image.pixels.pop();
        let error = write_png(&path, &image, &PngSettings::default()).unwrap_err();
        assert!(error.to_string().contains("bad.png"), "{error}");
        assert_eq!(std::fs::read(&path).unwrap(), b"keep");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
