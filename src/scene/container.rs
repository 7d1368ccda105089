//! The bytes around the glTF JSON: the GLB container and the buffers a document references.

use std::path::Path;

use gltf::json;
use gltf::json::validation::USize64;

use super::error::SceneError;
use super::uri::{self, UriTarget};

/// glTF 2.0 §4.4.2: the 12-byte GLB header starts with the ASCII magic "glTF".
const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_HEADER_LEN: usize = 12;
const CHUNK_HEADER_LEN: usize = 8;
/// glTF 2.0 §4.4.3.1: chunk types "JSON" and "BIN\0" as little-endian u32.
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// The JSON text of a glTF file and, for GLB, its binary chunk.
#[derive(Debug)]
pub(crate) struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
    /// Bytes after the GLB's declared length (tolerated, with a warning).
    pub trailing_bytes: usize,
}

/// The signatures of image files that are given where a scene is expected (an easy slip with
/// `bounce info` and `render`, which also write and read such images): named in the error
/// instead of a JSON parse error at line 1.
const IMAGE_SIGNATURES: &[(&[u8], &str)] = &[
    (&[0x76, 0x2f, 0x31, 0x01], "an OpenEXR image"),
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (&[0xff, 0xd8, 0xff], "a JPEG image"),
    (b"#?RADIANCE", "a Radiance HDR image"),
    (b"#?RGBE", "a Radiance HDR image"),
    (b"\xabKTX 20\xbb", "a KTX2 texture"),
];

/// What kind of image `bytes` start like (or that they are empty), if any.
fn image_kind(bytes: &[u8]) -> Option<&'static str> {
    if bytes.is_empty() {
        return Some("an empty file");
    }
    if bytes.len() >= 12 && bytes.starts_with(b"RIFF") && &bytes[8..12] == b"WEBP" {
        return Some("a WebP image");
    }
    IMAGE_SIGNATURES
        .iter()
        .find(|(signature, _)| bytes.starts_with(signature))
        .map(|&(_, kind)| kind)
}

/// Splits a file's bytes into JSON and the optional GLB binary chunk.
pub(crate) fn split<'a>(file: &Path, bytes: &'a [u8]) -> Result<Container<'a>, SceneError> {
    if let Some(kind) = image_kind(bytes) {
        return Err(SceneError::NotAScene {
            file: file.to_path_buf(),
            kind,
        });
    }
    if bytes.starts_with(GLB_MAGIC) {
        split_glb(bytes).map_err(|cause| SceneError::Glb {
            file: file.to_path_buf(),
            cause,
        })
    } else {
        Ok(Container {
            json: bytes,
            bin: None,
            trailing_bytes: 0,
        })
    }
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    match bytes.get(at..at.checked_add(4)?)? {
        &[a, b, c, d] => Some(u32::from_le_bytes([a, b, c, d])),
        _ => None,
    }
}

/// glTF 2.0 §4.4: header (magic, version 2, total length), a JSON chunk, then an optional BIN chunk.
/// Chunks of unknown type after those are ignored, as the spec requires.
fn split_glb(bytes: &[u8]) -> Result<Container<'_>, String> {
    let (Some(version), Some(length)) = (read_u32(bytes, 4), read_u32(bytes, 8)) else {
        return Err(format!(
            "truncated: {} bytes is shorter than the {GLB_HEADER_LEN}-byte header",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!("container version {version}, only 2 is supported"));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(format!(
            "truncated: header says {length} bytes but the file has {}",
            bytes.len()
        ));
    }
    let trailing_bytes = bytes.len() - length;
    let bytes = bytes.get(..length).unwrap_or_default();
    let mut json = None;
    let mut bin = None;
    let mut at = GLB_HEADER_LEN;
    let mut chunk_index = 0usize;
    while at < bytes.len() {
        let (Some(chunk_len), Some(chunk_type)) = (read_u32(bytes, at), read_u32(bytes, at + 4))
        else {
            return Err(format!("truncated chunk header at byte {at}"));
        };
        let start = at + CHUNK_HEADER_LEN;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&end| end <= bytes.len())
            .ok_or_else(|| {
                format!(
                    "truncated: chunk {chunk_index} at byte {at} claims {chunk_len} bytes but only {} remain",
                    bytes.len().saturating_sub(start)
                )
            })?;
        let data = bytes.get(start..end).unwrap_or_default();
        match (chunk_index, chunk_type) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, other) => return Err(format!("first chunk has type {other:#010x}, expected JSON")),
            (1, CHUNK_BIN) => bin = Some(data),
            (_, CHUNK_JSON) => return Err("more than one JSON chunk".to_string()),
            (_, CHUNK_BIN) => return Err("BIN chunk is not the second chunk".to_string()),
            _ => {}
        }
        // Chunks are padded to 4 bytes (§4.4.3.1); the padding is counted in chunk_len.
        at = end;
        chunk_index += 1;
    }
    let json = json.ok_or("no JSON chunk")?;
    Ok(Container {
        json,
        bin,
        trailing_bytes,
    })
}

/// Buffer `index` of `buffers` (as `load_buffers` returned them): an error names the buffer
/// that is missing or could not be loaded.
pub(crate) fn loaded_buffer(
    buffers: &[Result<Vec<u8>, String>],
    index: usize,
) -> Result<&[u8], String> {
    buffers
        .get(index)
        .ok_or_else(|| format!("buffer {index} does not exist"))?
        .as_deref()
        .map_err(|cause| format!("buffer {index} could not be loaded: {cause}"))
}

/// The `length` bytes from `start` of `buffer` (buffer `index`), or an error saying that they
/// lie past its end ("covers bytes a..b but buffer i has n", for the caller to prefix).
pub(crate) fn byte_range(
    buffer: &[u8],
    index: usize,
    start: u64,
    length: u64,
) -> Result<&[u8], String> {
    let end = start.saturating_add(length);
    usize::try_from(start)
        .ok()
        .zip(usize::try_from(end).ok())
        .and_then(|(s, e)| buffer.get(s..e))
        .ok_or_else(|| {
            format!(
                "covers bytes {start}..{end} but buffer {index} has {}",
                buffer.len()
            )
        })
}

/// The bytes buffer view `view_index` covers in `buffers` (as `load_buffers` returned them):
/// an error names the view or buffer that is missing, unloadable or too short.
pub(crate) fn view_bytes<'a>(
    root: &json::Root,
    buffers: &'a [Result<Vec<u8>, String>],
    view_index: usize,
) -> Result<&'a [u8], String> {
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or_else(|| format!("buffer view {view_index} does not exist"))?;
    let index = view.buffer.value();
    let buffer = loaded_buffer(buffers, index)?;
    let start = view.byte_offset.map_or(0, |o| o.0);
    byte_range(buffer, index, start, view.byte_length.0)
        .map_err(|short| format!("buffer view {view_index} {short}"))
}

/// Appends `bytes` to the document as a new buffer (one that a decoder made: no URI, no
/// GLB chunk) and returns its index.
pub(crate) fn append_buffer(
    root: &mut json::Root,
    buffers: &mut Vec<Result<Vec<u8>, String>>,
    bytes: Vec<u8>,
) -> json::Index<json::Buffer> {
    let index = json::Index::new(root.buffers.len() as u32);
    root.buffers.push(json::Buffer {
        byte_length: USize64(bytes.len() as u64),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    buffers.push(Ok(bytes));
    index
}

/// Loads every buffer of `root`, each cut to its declared `byteLength`.
/// The directory of `file` resolves relative URIs; `bin` is the GLB binary chunk.
/// A buffer that cannot be loaded is kept as its error: it only matters if data is read
/// from it (placeholder buffers without a source are legal for some extensions).
pub(crate) fn load_buffers(
    file: &Path,
    root: &json::Root,
    bin: Option<&[u8]>,
) -> Vec<Result<Vec<u8>, String>> {
    let base = file.parent().unwrap_or(Path::new(""));
    root.buffers
        .iter()
        .enumerate()
        .map(|(index, buffer)| load_buffer(base, index, buffer, bin))
        .collect()
}

fn load_buffer(
    base: &Path,
    index: usize,
    buffer: &json::Buffer,
    bin: Option<&[u8]>,
) -> Result<Vec<u8>, String> {
    let mut data = match (&buffer.uri, bin) {
        (Some(uri), _) => match uri::parse(uri)? {
            UriTarget::Data(bytes) => bytes,
            UriTarget::Relative(relative) => {
                let path = base.join(&relative);
                std::fs::read(&path)
                    .map_err(|e| format!("cannot read '{}': {e}", path.display()))?
            }
        },
        // glTF 2.0 §4.4.3.3: only the first buffer may refer to the GLB-stored BIN chunk.
        (None, Some(bin)) if index == 0 => bin.to_vec(),
        (None, _) => return Err("has no uri and there is no GLB binary chunk for it".into()),
    };
    let declared = usize::try_from(buffer.byte_length.0).unwrap_or(usize::MAX);
    if data.len() < declared {
        return Err(format!(
            "declares byteLength {declared} but its data has only {} bytes",
            data.len()
        ));
    }
    data.truncate(declared);
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(chunks: &[(u32, &[u8])], length_adjust: i64) -> Vec<u8> {
        let mut body = Vec::new();
        for (kind, data) in chunks {
            body.extend_from_slice(&(data.len() as u32).to_le_bytes());
            body.extend_from_slice(&kind.to_le_bytes());
            body.extend_from_slice(data);
        }
        let total = (GLB_HEADER_LEN + body.len()) as i64 + length_adjust;
        let mut out = Vec::new();
        out.extend_from_slice(GLB_MAGIC);
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }

    #[test]
    fn splits_json_and_bin_and_skips_unknown_chunks() {
        let bytes = glb(
            &[(CHUNK_JSON, b"{}  "), (CHUNK_BIN, b"abcd"), (0x1234, b"zz")],
            0,
        );
        let c = split(Path::new("x.glb"), &bytes).unwrap();
        assert_eq!(c.json, b"{}  ");
        assert_eq!(c.bin, Some(&b"abcd"[..]));
    }

    #[test]
    fn rejects_truncation_and_bad_headers() {
        let good = glb(&[(CHUNK_JSON, b"{}  ")], 0);
        let msg = |bytes: &[u8]| split(Path::new("x.glb"), bytes).unwrap_err().to_string();
        assert!(msg(&good[..good.len() - 1]).contains("truncated"));
        // Extra bytes after the declared length are counted, not parsed.
        let mut extra = good.clone();
        extra.extend_from_slice(b"junk");
        assert_eq!(split(Path::new("x.glb"), &extra).unwrap().trailing_bytes, 4);
        assert!(msg(&good[..6]).contains("truncated"));
        assert!(msg(&glb(&[(CHUNK_JSON, b"{}  ")], 4)).contains("truncated"));
        assert!(msg(&glb(&[(CHUNK_BIN, b"{}  ")], 0)).contains("expected JSON"));
        let mut v1 = good.clone();
        v1[4] = 1;
        assert!(msg(&v1).contains("version 1"));
        // A chunk length that runs past the end must not be trusted.
        let mut long = good.clone();
        long[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(msg(&long).contains("claims"));
        assert!(split(Path::new("x.glb"), &good).is_ok());
    }
}
