//! The in-memory image the writers take: linear-light RGBA `f32`, rows top to bottom.

use std::path::Path;

use super::OutputError;

/// A linear-light RGBA float image, rows top to bottom, pixels left to right.
///
/// The fields are public so the renderer can fill `pixels` directly; the writers
/// check that `pixels.len() == width * height` and refuse the image otherwise.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 4]>,
}

impl Image {
    /// A `width` × `height` image of transparent black.
    pub fn new(width: u32, height: u32) -> Image {
        let count = (width as usize).saturating_mul(height as usize);
        Image {
            width,
            height,
            pixels: vec![[0.0; 4]; count],
        }
    }

    /// The pixel at column `x`, row `y` (row 0 at the top).
    ///
    /// Outside the image, or where `pixels` is shorter than the stated size, this
    /// returns transparent black rather than panicking.
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        if x >= self.width || y >= self.height {
            return [0.0; 4];
        }
        let index = y as usize * self.width as usize + x as usize;
        self.pixels.get(index).copied().unwrap_or([0.0; 4])
    }

    /// Checks that the image can be encoded: at least one pixel, and exactly
    /// `width * height` of them. `path` is only used to name the file in the error.
    pub(super) fn validate(&self, path: &Path) -> Result<(), OutputError> {
        let invalid = |reason: String| OutputError::InvalidImage {
            path: path.to_path_buf(),
            reason,
        };
        if self.width == 0 || self.height == 0 {
            return Err(invalid(format!(
                "the image is {}x{}; both sides must be at least 1 pixel",
                self.width, self.height
            )));
        }
        let expected = u64::from(self.width) * u64::from(self.height);
        if self.pixels.len() as u64 != expected {
            return Err(invalid(format!(
                "the image is {}x{} = {expected} pixels but holds {} pixels",
                self.width,
                self.height,
                self.pixels.len()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn get_reads_row_major_from_the_top() {
        let mut image = Image::new(3, 2);
        image.pixels[3 + 2] = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(image.get(2, 1), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(image.get(1, 1), [0.0; 4]);
    }

    #[test]
    fn get_outside_or_on_short_pixels_is_black_not_a_panic() {
        let mut image = Image::new(2, 2);
        image.pixels[0] = [1.0; 4];
        assert_eq!(image.get(2, 0), [0.0; 4]);
        assert_eq!(image.get(0, 2), [0.0; 4]);
        image.pixels.truncate(1);
        assert_eq!(image.get(1, 1), [0.0; 4]);
        assert_eq!(image.get(0, 0), [1.0; 4]);
    }

    #[test]
    fn validate_refuses_empty_and_mismatched_images() {
        let path = Path::new("out.exr");
        assert!(Image::new(2, 3).validate(path).is_ok());
        let empty = Image::new(0, 3).validate(path).unwrap_err().to_string();
        assert!(
            empty.contains("out.exr") && empty.contains("0x3"),
            "{empty}"
        );
        let mut short = Image::new(2, 3);
        short.pixels.pop();
        let message = short.validate(path).unwrap_err().to_string();
        assert!(message.contains("6 pixels but holds 5"), "{message}");
    }
}
