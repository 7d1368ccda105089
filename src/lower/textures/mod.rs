//! Texel storage on the device: every image's RGBA8 texels, with its mip chain where a
//! sampler of it asks for one, packed into at most [`TEXEL_PAGES`] storage buffers ("pages"),
//! each within the device's storage range and each image entirely in one page, plus one header
//! per texture (size, page, offset, sampler, last mip level). When the images do not fit, mip
//! chains are dropped first (largest image first: a texture without one is still right, only
//! aliased from afar), then the largest image is halved (box filter) until they do, each with
//! a warning.

mod downscale;
mod mip_chain;

pub use downscale::downscale_half;
pub use mip_chain::{below_base_texels, level_count};

use rayon::prelude::*;

use crate::gpu_types::{self as g, TEXEL_PAGES};
use crate::scene::{Filter, MipMaps, Texture, TextureImage, Wrap};

/// What the kernel's texture bindings hold.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackedTextures {
    /// One per texture of the scene.
    pub headers: Vec<g::TextureHeader>,
    /// Texel words per page; at most [`TEXEL_PAGES`], unused pages absent.
    pub pages: Vec<Vec<u32>>,
    /// Images that lost their mip chain or had to be downscaled, for the user.
    pub warnings: Vec<String>,
}

/// Texel pages stay below this even where the device allows more, so a page is an allocation
/// every driver can make.
const MAX_PAGE_BYTES: u64 = 1 << 31;

/// The page size for a device whose storage bindings reach `max_storage_buffer_range` bytes:
/// the one fact about the device that lowering needs.
pub fn page_bytes(max_storage_buffer_range: u64) -> u64 {
    max_storage_buffer_range.min(MAX_PAGE_BYTES)
}

/// The scene's images do not fit the device's texel pages even when every one is halved
/// down to a single texel.
#[derive(Debug, thiserror::Error)]
#[error(
    "{images} textures do not fit {TEXEL_PAGES} storage buffers of {page_bytes} bytes even at 1x1"
)]
pub struct PackError {
    pub images: usize,
    pub page_bytes: u64,
}

fn wrap_bits(w: Wrap) -> u32 {
    match w {
        Wrap::Repeat => g::WRAP_REPEAT,
        Wrap::MirroredRepeat => g::WRAP_MIRRORED_REPEAT,
        Wrap::ClampToEdge => g::WRAP_CLAMP_TO_EDGE,
    }
}

/// Which images get a mip chain: those some texture samples with mip maps.
pub fn wants_mip_chain(textures: &[Texture], image_count: usize) -> Vec<bool> {
    let mut wants = vec![false; image_count];
    for t in textures {
        if t.sampler.mip_maps != MipMaps::None {
            if let Some(w) = wants.get_mut(t.image as usize) {
                *w = true;
            }
        }
    }
    wants
}

/// The bytes an image of `width` x `height` takes in a page, with its mip chain or without.
pub fn stored_bytes(width: u32, height: u32, chain: bool) -> u64 {
    let below = if chain {
        below_base_texels(width, height)
    } else {
        0
    };
    (u64::from(width) * u64::from(height) + below) * 4
}

/// First-fit decreasing: the page of each image (by index), or `None` when some image fits
/// no page of `page_bytes`.
fn assign_pages(sizes: &[u64], page_bytes: u64) -> Option<Vec<usize>> {
    let mut order: Vec<usize> = (0..sizes.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(sizes[i]));
    let mut used = [0u64; TEXEL_PAGES];
    let mut page_of = vec![0; sizes.len()];
    for i in order {
        let page = used.iter().position(|&u| u + sizes[i] <= page_bytes)?;
        used[page] += sizes[i];
        page_of[i] = page;
    }
    Some(page_of)
}

/// Packs `images` (with `srgb[i]` telling whether image i is only ever decoded as sRGB colour,
/// which decides how it is averaged when filtered down) into pages of at most `page_bytes`.
pub fn pack(
    textures: &[Texture],
    images: &[TextureImage],
    srgb: &[bool],
    page_bytes: u64,
) -> Result<PackedTextures, PackError> {
    let too_many = || PackError {
        images: images.len(),
        page_bytes,
    };
    let is_srgb = |i: usize| srgb.get(i).copied().unwrap_or(false);
    let mut working: Vec<std::borrow::Cow<TextureImage>> =
        images.iter().map(std::borrow::Cow::Borrowed).collect();
    let wanted = wants_mip_chain(textures, images.len());
    let mut chain = wanted.clone();
    let page_of = loop {
        let sizes: Vec<u64> = working
            .iter()
            .zip(&chain)
            .map(|(i, &c)| stored_bytes(i.width, i.height, c))
            .collect();
        if let Some(pages) = assign_pages(&sizes, page_bytes) {
            break pages;
        }
        // The largest image loses its mip chain; if it has none, it is halved, and gets its
        // chain back (a quarter of the texels and a third of that is less than it had).
        let largest = (0..working.len())
            .max_by_key(|&i| sizes[i])
            .ok_or_else(too_many)?;
        if chain[largest] {
            chain[largest] = false;
            continue;
        }
        let image = &working[largest];
        if image.width == 1 && image.height == 1 {
            return Err(too_many());
        }
        let half = downscale_half(image, is_srgb(largest));
        working[largest] = std::borrow::Cow::Owned(half);
        chain[largest] = wanted[largest];
    };
    // Each chain is built from the image as stored, in parallel: they are independent.
    let chains: Vec<Vec<u32>> = working
        .par_iter()
        .enumerate()
        .map(|(i, image)| {
            if chain[i] {
                mip_chain::below_base(image, is_srgb(i))
            } else {
                Vec::new()
            }
        })
        .collect();
    let mut pages: Vec<Vec<u32>> = Vec::new();
    let mut placed = Vec::with_capacity(working.len());
    for ((image, below), &page) in working.iter().zip(&chains).zip(&page_of) {
        if pages.len() <= page {
            pages.resize(page + 1, Vec::new());
        }
        placed.push((page as u32, pages[page].len() as u32));
        pages[page].extend_from_slice(&image.texels);
        pages[page].extend_from_slice(below);
    }
    let mut warnings = Vec::new();
    let fit = format!(
        "so that all texels fit the device ({TEXEL_PAGES} buffers of at most {} MiB)",
        page_bytes >> 20
    );
    for (i, (original, now)) in images.iter().zip(&working).enumerate() {
        if wanted[i] && !chain[i] {
            warnings.push(format!(
                "{} has no mip maps {fit}: from afar it aliases (noise that more samples remove)",
                original.name
            ));
        }
        if now.width != original.width || now.height != original.height {
            warnings.push(format!(
                "{} downscaled from {}x{} to {}x{} {fit}",
                original.name, original.width, original.height, now.width, now.height,
            ));
        }
    }
    let headers = textures
        .iter()
        .map(|t| {
            let image = t.image as usize;
            let (page, offset) = placed.get(image).copied().unwrap_or((0, 0));
            let (width, height) = working.get(image).map_or((1, 1), |i| (i.width, i.height));
            let chained = chain.get(image).copied().unwrap_or(false);
            g::TextureHeader {
                width,
                height,
                offset,
                flags: page
                    | wrap_bits(t.sampler.wrap_s) << 2
                    | wrap_bits(t.sampler.wrap_t) << 4
                    | filter_bits(t, chained, level_count(width, height)),
            }
        })
        .collect();
    Ok(PackedTextures {
        headers,
        pages,
        warnings,
    })
}

/// The filtering bits of texture `t`'s header, for an image of `levels` mip levels stored with
/// its chain (`chained`) or without.
fn filter_bits(t: &Texture, chained: bool, levels: u32) -> u32 {
    let mut bits = 0;
    if t.sampler.filter == Filter::Nearest {
        bits |= g::TEXTURE_NEAREST;
    }
    if t.sampler.min_filter == Filter::Nearest {
        bits |= g::TEXTURE_MIN_NEAREST;
    }
    if t.sampler.mip_maps == MipMaps::Nearest {
        bits |= g::TEXTURE_MIP_NEAREST;
    }
    if chained && t.sampler.mip_maps != MipMaps::None {
        bits |= (levels - 1).min(g::TEXTURE_LEVELS_MASK) << g::TEXTURE_LEVELS_SHIFT;
    }
    bits
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Sampler;

    fn image(name: &str, width: u32, height: u32, fill: u32) -> TextureImage {
        TextureImage {
            name: name.into(),
            width,
            height,
            texels: vec![fill; (width * height) as usize],
        }
    }

    fn texture(image: u32, sampler: Sampler) -> Texture {
        Texture {
            name: format!("texture {image}"),
            image,
            sampler,
        }
    }

    #[test]
    fn pages_take_the_device_range_up_to_two_gib() {
        assert_eq!(page_bytes(128 << 20), 128 << 20);
        assert_eq!(page_bytes(1 << 31), 1 << 31);
        assert_eq!(page_bytes(u64::from(u32::MAX)), 1 << 31);
    }

    #[test]
    fn images_fill_pages_whole_and_headers_point_at_them() {
        // Pages of 64 texels: 48 + 16 in one, 40 + 8 in another, 33 alone.
        let images = [
            image("a", 8, 6, 1),
            image("b", 4, 4, 2),
            image("c", 8, 5, 3),
            image("d", 11, 3, 4),
            image("e", 2, 4, 5),
        ];
        let sampler = Sampler {
            wrap_s: Wrap::MirroredRepeat,
            wrap_t: Wrap::ClampToEdge,
            filter: Filter::Nearest,
            min_filter: Filter::Nearest,
            mip_maps: MipMaps::None,
        };
        let textures: Vec<Texture> = (0..5).map(|i| texture(i, sampler)).collect();
        let packed = pack(&textures, &images, &[false; 5], 64 * 4).unwrap();
        assert!(packed.warnings.is_empty());
        assert!(packed.pages.len() <= TEXEL_PAGES);
        for page in &packed.pages {
            assert!(page.len() <= 64);
        }
        for (h, img) in packed.headers.iter().zip(&images) {
            assert_eq!((h.width, h.height), (img.width, img.height));
            let page = &packed.pages[(h.flags & 3) as usize];
            let texels = &page[h.offset as usize..][..img.texels.len()];
            assert_eq!(texels, &img.texels[..], "{}", img.name);
            assert_eq!(
                h.flags >> 2,
                g::WRAP_MIRRORED_REPEAT
                    | g::WRAP_CLAMP_TO_EDGE << 2
                    | (g::TEXTURE_NEAREST | g::TEXTURE_MIN_NEAREST) >> 2
            );
        }
    }

    fn without_mip_maps() -> Sampler {
        Sampler {
            mip_maps: MipMaps::None,
            ..Sampler::default()
        }
    }

    #[test]
    fn what_does_not_fit_is_halved_largest_first() {
        // Four pages of 16 texels: a 8x8 image (64 texels) must become 4x4; the others fit.
        let images = [image("big", 8, 8, 7), image("small", 4, 2, 9)];
        let textures = [
            texture(0, without_mip_maps()),
            texture(1, without_mip_maps()),
            texture(0, without_mip_maps()),
        ];
        let packed = pack(&textures, &images, &[true, false], 16 * 4).unwrap();
        assert_eq!(packed.warnings.len(), 1, "{:?}", packed.warnings);
        assert!(packed.warnings[0].contains("big downscaled from 8x8 to 4x4"));
        assert_eq!((packed.headers[0].width, packed.headers[0].height), (4, 4));
        assert_eq!(packed.headers[2], packed.headers[0]);
        assert_eq!((packed.headers[1].width, packed.headers[1].height), (4, 2));
        // A uniform image stays uniform when averaged.
        let h = packed.headers[0];
        let page = &packed.pages[(h.flags & 3) as usize];
        assert!(page[h.offset as usize..][..16].iter().all(|&t| t == 7));
        // Nothing fits pages of 2 bytes.
        assert!(pack(&textures, &images, &[true, false], 2).is_err());
    }

    #[test]
    fn mip_chains_follow_their_image_and_headers_name_the_last_level() {
        let images = [image("a", 5, 3, 1), image("b", 2, 2, 2)];
        let nearest_levels = Sampler {
            min_filter: Filter::Nearest,
            mip_maps: MipMaps::Nearest,
            ..Sampler::default()
        };
        let textures = [
            texture(0, Sampler::default()),
            texture(1, nearest_levels),
            texture(0, without_mip_maps()),
        ];
        let packed = pack(&textures, &images, &[false, false], 1 << 20).unwrap();
        assert!(packed.warnings.is_empty());
        let last =
            |h: &g::TextureHeader| h.flags >> g::TEXTURE_LEVELS_SHIFT & g::TEXTURE_LEVELS_MASK;
        // 5x3 -> 3x2 -> 2x1 -> 1x1; a sampler without mip maps reads the base only.
        assert_eq!(last(&packed.headers[0]), 3);
        assert_eq!(last(&packed.headers[2]), 0);
        assert_eq!(packed.headers[0].offset, packed.headers[2].offset);
        assert_eq!(
            packed.headers[0].flags & (g::TEXTURE_MIN_NEAREST | g::TEXTURE_MIP_NEAREST),
            0
        );
        let b = packed.headers[1];
        assert_eq!(last(&b), 1);
        assert_ne!(b.flags & g::TEXTURE_MIN_NEAREST, 0);
        assert_ne!(b.flags & g::TEXTURE_MIP_NEAREST, 0);
        // Every texel of a uniform image's chain is the image's value, right after the base.
        for (h, img) in [(packed.headers[0], &images[0]), (b, &images[1])] {
            let page = &packed.pages[(h.flags & 3) as usize];
            let n = stored_bytes(img.width, img.height, true) as usize / 4;
            assert!(page[h.offset as usize..][..n]
                .iter()
                .all(|&t| t == img.texels[0]));
        }
    }

    #[test]
    fn chains_are_dropped_before_images_are_halved() {
        // Pages of 64 texels. "big" is 8x8 (64 texels, 85 with its chain), "small" 4x4 (16,
        // 21 with its chain): only big's chain has to go, and nothing is halved.
        let images = [image("big", 8, 8, 7), image("small", 4, 4, 9)];
        let textures = [
            texture(0, Sampler::default()),
            texture(1, Sampler::default()),
        ];
        let packed = pack(&textures, &images, &[false, false], 64 * 4).unwrap();
        assert_eq!(packed.warnings.len(), 1, "{:?}", packed.warnings);
        assert!(packed.warnings[0].starts_with("big has no mip maps"));
        let last =
            |h: &g::TextureHeader| h.flags >> g::TEXTURE_LEVELS_SHIFT & g::TEXTURE_LEVELS_MASK;
        assert_eq!((packed.headers[0].width, last(&packed.headers[0])), (8, 0));
        assert_eq!((packed.headers[1].width, last(&packed.headers[1])), (4, 2));
        // Pages of 32 texels: big must be halved, and keeps a chain at 4x4 (21 texels).
        let packed = pack(&textures, &images, &[false, false], 32 * 4).unwrap();
        assert_eq!((packed.headers[0].width, last(&packed.headers[0])), (4, 2));
        assert!(packed
            .warnings
            .iter()
            .any(|w| w.contains("big downscaled from 8x8 to 4x4")));
        assert!(!packed
            .warnings
            .iter()
            .any(|w| w.starts_with("big has no mip maps")));
    }
}
