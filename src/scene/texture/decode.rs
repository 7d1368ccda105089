//! A glTF image's bytes (buffer view, data URI or external file; glTF 2.0 §3.8.3) decoded to
//! RGBA8: PNG, JPEG and WebP (EXT_texture_webp) with the `image` crate, KTX2
//! (KHR_texture_basisu) with the Basis Universal transcoder. Formats are recognised by their
//! signatures, whatever the declared mimeType says.

use std::io::Cursor;
use std::path::Path;

use gltf::json;

use super::ktx2;
use super::TextureImage;
use crate::scene::budget::HostBudget;
use crate::scene::container;
use crate::scene::uri::{self, UriTarget};

/// Decoding refuses images larger than this on either side (16384 is the largest texture
/// size common GPUs support); it also bounds what a tiny compressed file can make us allocate.
const MAX_SIDE: u32 = 16384;

/// Why an image was not decoded.
#[derive(Debug)]
pub(crate) enum DecodeError {
    /// Bad data or a missing file: the scene is refused.
    Invalid(String),
    /// A format bounce does not read (e.g. DDS): the textures using it are ignored.
    Unsupported(String),
}

/// The encoded bytes of `image`, from its buffer view or URI.
fn encoded_bytes(
    base: &Path,
    root: &json::Root,
    buffers: &[Result<Vec<u8>, String>],
    image: &json::Image,
) -> Result<Vec<u8>, DecodeError> {
    let invalid = DecodeError::Invalid;
    if let Some(view_index) = image.buffer_view {
        let view_index = view_index.value();
        if root
            .buffer_views
            .get(view_index)
            .is_some_and(|v| v.byte_stride.is_some())
        {
            return Err(invalid(format!(
                "buffer view {view_index} has a byteStride, which image data may not have"
            )));
        }
        return container::view_bytes(root, buffers, view_index)
            .map(<[u8]>::to_vec)
            .map_err(invalid);
    }
    let Some(uri) = &image.uri else {
        return Err(invalid("has neither a uri nor a bufferView".into()));
    };
    match uri::parse(uri).map_err(invalid)? {
        UriTarget::Data(bytes) => Ok(bytes),
        UriTarget::Relative(relative) => {
            let path = base.join(&relative);
            std::fs::read(&path)
                .map_err(|e| invalid(format!("cannot read '{}': {e}", path.display())))
        }
    }
}

/// Loads and decodes image `index` of the document whose directory is `base`.
pub(crate) fn decode(
    base: &Path,
    root: &json::Root,
    buffers: &[Result<Vec<u8>, String>],
    index: usize,
    name: String,
    budget: &HostBudget,
) -> Result<TextureImage, DecodeError> {
    let image = root
        .images
        .get(index)
        .ok_or_else(|| DecodeError::Invalid("does not exist".into()))?;
    let bytes = encoded_bytes(base, root, buffers, image)?;
    if ktx2::is_ktx2(&bytes) {
        let (width, height, texels) = ktx2::decode(&bytes, budget, MAX_SIDE)?;
        return Ok(TextureImage {
            name,
            width,
            height,
            texels,
        });
    }
    let format = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        image::ImageFormat::Png
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        image::ImageFormat::Jpeg
    } else if bytes.len() >= 12 && bytes.starts_with(b"RIFF") && &bytes[8..12] == b"WEBP" {
        image::ImageFormat::WebP
    } else {
        let declared = image
            .mime_type
            .as_ref()
            .map_or(String::new(), |m| format!(" (mimeType {})", m.0));
        return Err(DecodeError::Unsupported(format!(
            "is not PNG, JPEG, WebP or KTX2{declared}"
        )));
    };
    // The size from the header, charged before the texels are allocated: images can share
    // one small, highly compressed file, so the file's size says little about theirs.
    let header = image::ImageReader::with_format(Cursor::new(&bytes), format);
    if let Ok((width, height)) = header.into_dimensions() {
        budget
            .charge(u64::from(width) * u64::from(height) * 4)
            .map_err(|why| {
                DecodeError::Invalid(format!("decodes to {width}x{height} texels, which {why}"))
            })?;
    }
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| {
        let kind = match format {
            image::ImageFormat::Png => "PNG",
            image::ImageFormat::WebP => "WebP",
            _ => "JPEG",
        };
        DecodeError::Invalid(format!("cannot decode its {kind} data: {e}"))
    })?;
    let rgba = decoded.into_rgba8();
    let (width, height) = rgba.dimensions();
    let texels = rgba
        .as_raw()
        .chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .collect();
    Ok(TextureImage {
        name,
        width,
        height,
        texels,
    })
}
