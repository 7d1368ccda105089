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

/// Data Format Descriptor colour models of Basis Universal data (KDFS §5.6).
const MODEL_ETC1S: u8 = 163;
const MODEL_UASTC: u8 = 166;

/// KTX2 supercompression schemes (KTX 2.0 §3.1.2).
const SCHEME_NONE: u32 = 0;
const SCHEME_BASIS_LZ: u32 = 1;
const SCHEME_ZSTANDARD: u32 = 2;

/// Where the level index starts, and the size of one entry (KTX 2.0 §3.9.7).
const LEVEL_INDEX: usize = 80;
const LEVEL_ENTRY: usize = 24;

/// What the transcoder is given, as the header declares it and [`check_header`] has checked.
#[derive(Debug, PartialEq)]
struct Header {
    width: u32,
    height: u32,
    /// Bytes of level 0 once its Zstandard supercompression is undone (0 when it has none).
    inflated: u64,
}

/// The bytes of a UASTC level of `width` x `height` texels: 16 per 4x4 block.
fn uastc_level_bytes(width: u32, height: u32) -> u64 {
    u64::from(width.div_ceil(4)) * u64::from(height.div_ceil(4)) * 16
}

/// Checks everything the transcoder would otherwise trust: that the file is one 2D image of
/// ETC1S (BasisLZ) or UASTC data, as KHR_texture_basisu allows, whose every region lies inside
/// the file and whose UASTC levels decompress to exactly their blocks. The transcoder reads
/// offsets and sizes as the file gives them, so a damaged header could otherwise make it index
/// past the data or allocate what the budget never saw.
fn check_header(bytes: &[u8], max_side: u32) -> Result<Header, String> {
    let u32_at = |at: usize| -> Option<u32> {
        Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
    };
    let u64_at = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
    };
    let truncated = || "it is truncated (its header is incomplete)".to_string();
    let field = |at: usize| u32_at(at).ok_or_else(truncated);
    let [vk_format, width, height, depth, layers, faces, levels, scheme] =
        [12, 20, 24, 28, 32, 36, 40, 44].map(field);
    let (vk_format, width, height) = (vk_format?, width?, height?);
    let (depth, layers, faces, levels, scheme) = (depth?, layers?, faces?, levels?, scheme?);
    if vk_format != 0 {
        return Err(format!(
            "its vkFormat is {vk_format}; Basis Universal data has 0 (VK_FORMAT_UNDEFINED)"
        ));
    }
    if depth != 0 || layers > 1 || faces != 1 {
        return Err(format!(
            "it has depth {depth}, {layers} layers and {faces} faces, where a glTF texture is \
             one 2D image"
        ));
    }
    if width == 0 || height == 0 || width > max_side || height > max_side {
        return Err(format!(
            "it is {width}x{height} texels; images must be 1 to {max_side} on each side"
        ));
    }
    let most_levels = 32 - width.max(height).leading_zeros();
    if levels > most_levels {
        return Err(format!(
            "it declares {levels} levels; a {width}x{height} image has at most {most_levels}"
        ));
    }
    let inside = |what: &str, offset: u64, length: u64| -> Result<(), String> {
        match offset.checked_add(length) {
            Some(end) if end <= bytes.len() as u64 => Ok(()),
            _ => Err(format!(
                "its {what} (bytes {offset} + {length}) lies past its end ({} bytes)",
                bytes.len()
            )),
        }
    };
    let index = |at: usize| u32_at(at).map(u64::from).ok_or_else(truncated);
    let (dfd_offset, dfd_length) = (index(48)?, index(52)?);
    inside("data format descriptor", dfd_offset, dfd_length)?;
    inside("key/value data", index(56)?, index(60)?)?;
    let sgd = |at: usize| u64_at(at).ok_or_else(truncated);
    let (sgd_offset, sgd_length) = (sgd(64)?, sgd(72)?);
    inside("supercompression global data", sgd_offset, sgd_length)?;
    // The colour model: the third word of the descriptor block, after the total size.
    let model = usize::try_from(dfd_offset + 12)
        .ok()
        .filter(|_| dfd_length >= 16)
        .and_then(|at| bytes.get(at).copied())
        .ok_or("its data format descriptor is too short")?;
    match (model, scheme) {
        (MODEL_ETC1S, SCHEME_BASIS_LZ) if sgd_length > 0 => {}
        (MODEL_UASTC, SCHEME_NONE | SCHEME_ZSTANDARD) => {}
        (MODEL_ETC1S | MODEL_UASTC, _) => {
            return Err(format!(
                "its supercompression scheme {scheme} does not fit its colour model {model}"
            ))
        }
        _ => {
            return Err(format!(
                "its colour model is {model}, not Basis Universal ETC1S ({MODEL_ETC1S}) or \
                 UASTC ({MODEL_UASTC}), the two KHR_texture_basisu allows"
            ))
        }
    }
    let mut inflated = 0;
    for level in 0..levels.max(1) {
        let at = LEVEL_INDEX + LEVEL_ENTRY * level as usize;
        let [offset, length, uncompressed] = [at, at + 8, at + 16].map(u64_at);
        let (offset, length) = (offset.ok_or_else(truncated)?, length.ok_or_else(truncated)?);
        let uncompressed = uncompressed.ok_or_else(truncated)?;
        inside(&format!("level {level}"), offset, length)?;
        if model == MODEL_UASTC {
            let blocks = uastc_level_bytes((width >> level).max(1), (height >> level).max(1));
            let stored = if scheme == SCHEME_ZSTANDARD {
                uncompressed
            } else {
                length
            };
            if stored != blocks {
                return Err(format!(
                    "its level {level} holds {stored} bytes of UASTC blocks, not the {blocks} \
                     its size needs"
                ));
            }
            if level == 0 && scheme == SCHEME_ZSTANDARD {
                inflated = blocks;
            }
        }
    }
    Ok(Header {
        width,
        height,
        inflated,
    })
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
    let header = check_header(bytes, max_side).map_err(invalid)?;
    let (width, height) = (header.width, header.height);
    budget
        .charge(u64::from(width) * u64::from(height) * 4 + header.inflated)
        .map_err(|why| {
            DecodeError::Invalid(format!("decodes to {width}x{height} texels, which {why}"))
        })?;
    // The header is checked, but the transcoder is a young crate: should it still fail on a
    // file in a way it does not report, the scene gets an error naming the image, not a crash.
    let transcoded = std::panic::catch_unwind(|| {
        let transcoder = basisu::Transcoder::new(bytes)?;
        let size = transcoder.base_dimensions();
        let rgba =
            transcoder.transcode(0, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE)?;
        Ok((size, rgba))
    })
    .map_err(|_| invalid("the transcoder failed on it".into()))?;
    let (size, rgba) = transcoded.map_err(|e: basisu::Error| invalid(describe(&e)))?;
    if size != (width, height) {
        return Err(invalid(format!(
            "its Basis data is {}x{} texels, but its header says {width}x{height}",
            size.0, size.1
        )));
    }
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
