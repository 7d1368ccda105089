//! Mip chains: an image followed by its halvings down to 1x1, each level the 2x2 box-filtered
//! mean of the one before (sides rounded up), in linear light for sRGB colour. The kernel
//! (shaders/lib/textures.wgsl `texture_level`) finds a level by walking the sizes the same way.

use super::downscale_half;
use crate::scene::TextureImage;

/// The sizes of the levels of a chain whose base level is `width` x `height`, the base first:
/// each level's sides are half the last one's, rounded up, down to 1x1.
fn level_sizes(width: u32, height: u32) -> impl Iterator<Item = (u64, u64)> {
    let base = (u64::from(width.max(1)), u64::from(height.max(1)));
    std::iter::successors(Some(base), |&(w, h)| {
        (w > 1 || h > 1).then(|| (w.div_ceil(2), h.div_ceil(2)))
    })
}

/// The number of levels of a chain whose base level is `width` x `height`, the base included.
pub fn level_count(width: u32, height: u32) -> u32 {
    level_sizes(width, height).count() as u32
}

/// The texels of the levels below the base of a `width` x `height` chain.
pub fn below_base_texels(width: u32, height: u32) -> u64 {
    level_sizes(width, height).skip(1).map(|(w, h)| w * h).sum()
}

/// The levels of `image`'s chain below the base, in order, texels concatenated; `srgb` as for
/// [`downscale_half`].
pub fn below_base(image: &TextureImage, srgb: bool) -> Vec<u32> {
    let mut texels = Vec::with_capacity(below_base_texels(image.width, image.height) as usize);
    let mut level = std::borrow::Cow::Borrowed(image);
    while level.width > 1 || level.height > 1 {
        let next = downscale_half(&level, srgb);
        texels.extend_from_slice(&next.texels);
        level = std::borrow::Cow::Owned(next);
    }
    texels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chains_halve_rounding_up_to_one_texel() {
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_count(2, 1), 2);
        assert_eq!(level_count(1024, 1024), 11);
        // 5x3 -> 3x2 -> 2x1 -> 1x1.
        assert_eq!(level_count(5, 3), 4);
        assert_eq!(below_base_texels(5, 3), 6 + 2 + 1);
        assert_eq!(below_base_texels(1, 1), 0);
        // A square chain adds a third of the base, less the rounding.
        let below = below_base_texels(1024, 1024);
        assert_eq!(below, (1024 * 1024 - 1) / 3);
    }

    #[test]
    fn levels_are_box_filtered_means_in_order() {
        // 4x2: left half black, right half white (linear data).
        let black = u32::from_le_bytes([0, 0, 0, 255]);
        let white = u32::from_le_bytes([255, 255, 255, 255]);
        let image = TextureImage {
            name: "t".into(),
            width: 4,
            height: 2,
            texels: vec![black, black, white, white, black, black, white, white],
        };
        let texels = below_base(&image, false);
        // 2x1 (black, white), then 1x1 grey.
        assert_eq!(texels.len() as u64, below_base_texels(4, 2));
        assert_eq!(&texels[..2], &[black, white]);
        assert_eq!(texels[2].to_le_bytes(), [128, 128, 128, 255]);
        // In linear light an sRGB image's grey is code 188, not 128.
        assert_eq!(
            below_base(&image, true)[2].to_le_bytes(),
            [188, 188, 188, 255]
        );
    }
}
