//! Texel storage on the device: every image's RGBA8 texels packed into at most
//! [`TEXEL_PAGES`] storage buffers ("pages"), each within the device's storage range and each
//! image entirely in one page, plus one header per texture (size, page, offset, sampler). When
//! the images do not fit, the largest is halved (box filter) until they do, with a warning.

mod downscale;

pub use downscale::downscale_half;

use crate::gpu_types::{self as g, TEXEL_PAGES};
use crate::scene::{Filter, Texture, TextureImage, Wrap};

/// What the kernel's texture bindings hold.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackedTextures {
    /// One per texture of the scene.
    pub headers: Vec<g::TextureHeader>,
    /// Texel words per page; at most [`TEXEL_PAGES`], unused pages absent.
    pub pages: Vec<Vec<u32>>,
    /// Images that had to be downscaled, for the user.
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
/// which decides how it is averaged if downscaled) into pages of at most `page_bytes`.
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
    let mut working: Vec<std::borrow::Cow<TextureImage>> =
        images.iter().map(std::borrow::Cow::Borrowed).collect();
    let page_of = loop {
        let sizes: Vec<u64> = working.iter().map(|i| i.byte_size()).collect();
        if let Some(pages) = assign_pages(&sizes, page_bytes) {
            break pages;
        }
        // Halve the largest image and try again.
        let largest = (0..working.len())
            .max_by_key(|&i| sizes[i])
            .ok_or_else(too_many)?;
        let image = &working[largest];
        if image.width == 1 && image.height == 1 {
            return Err(too_many());
        }
        let half = downscale_half(image, srgb.get(largest).copied().unwrap_or(false));
        working[largest] = std::borrow::Cow::Owned(half);
    };
    let mut pages: Vec<Vec<u32>> = Vec::new();
    let mut placed = Vec::with_capacity(working.len());
    for (image, &page) in working.iter().zip(&page_of) {
        if pages.len() <= page {
            pages.resize(page + 1, Vec::new());
        }
        placed.push((page as u32, pages[page].len() as u32));
        pages[page].extend_from_slice(&image.texels);
    }
    let mut warnings = Vec::new();
    for (original, now) in images.iter().zip(&working) {
        if now.width != original.width || now.height != original.height {
            warnings.push(format!(
                "{} downscaled from {}x{} to {}x{} so that all texels fit the device ({TEXEL_PAGES} buffers of at most {} MiB)",
                original.name,
                original.width,
                original.height,
                now.width,
                now.height,
                page_bytes >> 20
            ));
        }
    }
    let headers = textures
        .iter()
        .map(|t| {
            let image = t.image as usize;
            let (page, offset) = placed.get(image).copied().unwrap_or((0, 0));
            let (width, height) = working.get(image).map_or((1, 1), |i| (i.width, i.height));
            let nearest = if t.sampler.filter == Filter::Nearest {
                g::TEXTURE_NEAREST
            } else {
                0
            };
            g::TextureHeader {
                width,
                height,
                offset,
                flags: page
                    | wrap_bits(t.sampler.wrap_s) << 2
                    | wrap_bits(t.sampler.wrap_t) << 4
                    | nearest,
            }
        })
        .collect();
    Ok(PackedTextures {
        headers,
        pages,
        warnings,
    })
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
                g::WRAP_MIRRORED_REPEAT | g::WRAP_CLAMP_TO_EDGE << 2 | g::TEXTURE_NEAREST >> 2
            );
        }
    }

    #[test]
    fn what_does_not_fit_is_halved_largest_first() {
        // Four pages of 16 texels: a 8x8 image (64 texels) must become 4x4; the others fit.
        let images = [image("big", 8, 8, 7), image("small", 4, 2, 9)];
        let textures = [
            texture(0, Sampler::default()),
            texture(1, Sampler::default()),
            texture(0, Sampler::default()),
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
}
