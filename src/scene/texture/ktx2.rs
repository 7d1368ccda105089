//! KHR_texture_basisu images: KTX2 files holding Basis Universal data (ETC1S with BasisLZ, or
//! UASTC, Zstandard-supercompressed or not), transcoded at load to RGBA8 by the pure-Rust
//! `basisu` transcoder, so they join the PNG, JPEG and WebP images as plain texels. Only the
//! base level is read: bounce builds every texture's mip maps itself, one way for all formats.

use super::decode::DecodeError;
use crate::scene::budget::HostBudget;

/// The extension naming a KTX2 image in place of the texture's `source`.
pub(crate) const EXTENSION: &str = "KHR_texture_basisu";

/// The 12-byte KTX2 file identifier (KTX 2.0 §3.1).
const IDENTIFIER: [u8; 12] = [
    0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, b'\r', b'\n', 0x1A, b'\n',
];

/// Whether `bytes` start like a KTX2 file.
pub(crate) fn is_ktx2(bytes: &[u8]) -> bool {
    bytes.starts_with(&IDENTIFIER)
}

/// The transcoder's failure in words (its error type has no `Display`).
fn describe(error: &basisu::Error) -> String {
    use basisu::Error as E;
    match error {
        E::InvalidData => "it is not Basis Universal data, or it is corrupt".into(),
        E::Truncated => "it is truncated (an offset points past its end)".into(),
        E::Unsupported { source, .. } => {
            format!("its {source:?} data has no transcode to RGBA8")
        }
        E::UnsupportedFeature(what) => format!("it uses a feature the transcoder lacks: {what}"),
        E::VideoRequiresState => "it is an ETC1S video, not a texture".into(),
        E::InvalidImageOrLevel => "it has no base level".into(),
        E::ZstdRequired => "its Zstandard supercompression cannot be undone".into(),
        other => format!("{other:?}"),
    }
}

/// The base level of a KTX2 image as `(width, height, texels)` (r | g << 8 | b << 16 | a << 24,
/// rows from the top as glTF requires of KHR_texture_basisu images), its size charged to
/// `budget` before the texels are allocated.
pub(crate) fn decode(
    bytes: &[u8],
    budget: &HostBudget,
    max_side: u32,
) -> Result<(u32, u32, Vec<u32>), DecodeError> {
    let invalid = |why: String| DecodeError::Invalid(format!("cannot decode its KTX2 data: {why}"));
    let transcoder = basisu::Transcoder::new(bytes).map_err(|e| invalid(describe(&e)))?;
    if transcoder.layer_count() > 1 || transcoder.face_count() > 1 {
        return Err(invalid(format!(
            "it has {} layers and {} faces, where a glTF texture is one 2D image",
            transcoder.layer_count().max(1),
            transcoder.face_count()
        )));
    }
    let (width, height) = transcoder.base_dimensions();
    if width == 0 || height == 0 || width > max_side || height > max_side {
        return Err(invalid(format!(
            "it is {width}x{height} texels; images must be 1 to {max_side} on each side"
        )));
    }
    budget
        .charge(u64::from(width) * u64::from(height) * 4)
        .map_err(|why| {
            DecodeError::Invalid(format!("decodes to {width}x{height} texels, which {why}"))
        })?;
    let rgba = transcoder
        .transcode(0, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE)
        .map_err(|e| invalid(describe(&e)))?;
    let texels: Vec<u32> = rgba
        .chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .collect();
    if texels.len() as u64 != u64::from(width) * u64::from(height) {
        return Err(invalid(format!(
            "its base level transcoded to {} texels, not {width}x{height}",
            texels.len()
        )));
    }
    Ok((width, height, texels))
}
