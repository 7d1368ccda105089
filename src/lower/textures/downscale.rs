//! Halving an image with a 2x2 box filter, for scenes whose textures exceed what the device
//! can hold. Colour is averaged in linear light when every use of the image decodes sRGB.

use crate::output::linear_to_srgb;
use crate::scene::texture::{srgb_to_linear_table, TextureImage};

/// The image at half the size (rounded up; a 1-texel edge stays): each texel is the mean of
/// the up to four source texels it covers.
pub fn downscale_half(image: &TextureImage, srgb: bool) -> TextureImage {
    let (w, h) = (image.width as usize, image.height as usize);
    let (nw, nh) = (w.div_ceil(2).max(1), h.div_ceil(2).max(1));
    let table = srgb_to_linear_table();
    let mut texels = Vec::with_capacity(nw * nh);
    for y in 0..nh {
        for x in 0..nw {
            let mut sum = [0.0f32; 4];
            let mut count = 0.0;
            for sy in (2 * y)..(2 * y + 2).min(h) {
                for sx in (2 * x)..(2 * x + 2).min(w) {
                    let bytes = image
                        .texels
                        .get(sy * w + sx)
                        .copied()
                        .unwrap_or(0)
                        .to_le_bytes();
                    for (c, (s, b)) in sum.iter_mut().zip(bytes).enumerate() {
                        *s += if srgb && c < 3 {
                            table[usize::from(b)]
                        } else {
                            f32::from(b) / 255.0
                        };
                    }
                    count += 1.0;
                }
            }
            let mut out = [0u8; 4];
            for (c, (o, s)) in out.iter_mut().zip(sum).enumerate() {
                let mean = s / count;
                let encoded = if srgb && c < 3 {
                    linear_to_srgb(mean)
                } else {
                    mean
                };
                *o = (encoded * 255.0).round().clamp(0.0, 255.0) as u8;
            }
            texels.push(u32::from_le_bytes(out));
        }
    }
    TextureImage {
        name: image.name.clone(),
        width: nw as u32,
        height: nh as u32,
        texels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_with_a_box_filter_and_keeps_odd_edges() {
        // 3x2: columns 0-1 average, column 2 stands alone.
        let image = TextureImage {
            name: "t".into(),
            width: 3,
            height: 2,
            texels: vec![
                u32::from_le_bytes([0, 0, 0, 255]),
                u32::from_le_bytes([100, 0, 0, 255]),
                u32::from_le_bytes([7, 0, 0, 255]),
                u32::from_le_bytes([200, 0, 0, 255]),
                u32::from_le_bytes([100, 0, 0, 255]),
                u32::from_le_bytes([9, 0, 0, 255]),
            ],
        };
        let half = downscale_half(&image, false);
        assert_eq!((half.width, half.height), (2, 1));
        assert_eq!(half.texels[0].to_le_bytes(), [100, 0, 0, 255]);
        assert_eq!(half.texels[1].to_le_bytes(), [8, 0, 0, 255]);
        // In linear light, black and white average to linear 0.5, sRGB code 188.
        let pair = TextureImage {
            name: "p".into(),
            width: 2,
            height: 1,
            texels: vec![
                u32::from_le_bytes([0, 0, 0, 0]),
                u32::from_le_bytes([255, 255, 255, 255]),
            ],
        };
        let mean = downscale_half(&pair, true);
        assert_eq!(mean.texels[0].to_le_bytes(), [188, 188, 188, 128]);
        assert_eq!(downscale_half(&pair, false).texels[0].to_le_bytes()[0], 128);
        // A 1x1 image stays 1x1.
        let one = downscale_half(&mean, true);
        assert_eq!((one.width, one.height), (1, 1));
    }
}
