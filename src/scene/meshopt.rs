//! `EXT_meshopt_compression`: buffer views whose bytes are stored compressed by
//! meshoptimizer's codecs, decoded with the reference implementation (the `meshopt` crate
//! binds it) before any accessor reads them.
//!
//! Each compressed view names, in its extension object, where the compressed bytes are
//! (`buffer`, `byteOffset`, `byteLength`), what they decode to (`count` elements of
//! `byteStride` bytes), the codec (`mode`: ATTRIBUTES for vertex data, TRIANGLES for a
//! triangle list's indices, INDICES for other index data) and an optional `filter` undone
//! after decoding (OCTAHEDRAL unit vectors, QUATERNION rotations, EXPONENTIAL floats). The
//! decoded bytes become a buffer of their own and the view is pointed at it, so the view's
//! own buffer (often a `fallback` buffer with no data) is never read.
//!
//! The C decoders assert their preconditions (element sizes, counts) rather than report
//! them, so every one is checked here first: a bad file is an error, never an abort.

use gltf::json;
use gltf::json::validation::USize64;

use super::budget::HostBudget;
use super::container;

pub(crate) const EXTENSION: &str = "EXT_meshopt_compression";

/// The codec of a compressed view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Attributes => "ATTRIBUTES",
            Mode::Triangles => "TRIANGLES",
            Mode::Indices => "INDICES",
        }
    }
}

/// The filter undone after decoding ATTRIBUTES.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
}

impl Filter {
    fn name(self) -> &'static str {
        match self {
            Filter::None => "NONE",
            Filter::Octahedral => "OCTAHEDRAL",
            Filter::Quaternion => "QUATERNION",
            Filter::Exponential => "EXPONENTIAL",
        }
    }
}

/// One view's extension object, checked.
#[derive(Debug)]
struct Compressed {
    buffer: usize,
    offset: usize,
    length: usize,
    stride: usize,
    count: usize,
    mode: Mode,
    filter: Filter,
}

/// Reads and checks the extension object of a compressed view.
fn parse(object: &json::Value) -> Result<Compressed, String> {
    let integer = |key: &str, default: Option<u64>| -> Result<usize, String> {
        match object.get(key) {
            Some(v) => v
                .as_u64()
                .and_then(|v| usize::try_from(v).ok())
                .ok_or_else(|| format!("{key} is not a non-negative integer")),
            None => default
                .map(|d| d as usize)
                .ok_or_else(|| format!("has no {key}")),
        }
    };
    let text = |key: &str, default: &'static str| -> Result<String, String> {
        match object.get(key) {
            Some(v) => v
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| format!("{key} is not a string")),
            None => Ok(default.to_string()),
        }
    };
    let mode = match text("mode", "")?.as_str() {
        "ATTRIBUTES" => Mode::Attributes,
        "TRIANGLES" => Mode::Triangles,
        "INDICES" => Mode::Indices,
        "" => return Err("has no mode".into()),
        other => {
            return Err(format!(
                "has mode {other:?}, not ATTRIBUTES, TRIANGLES or INDICES"
            ))
        }
    };
    let filter = match text("filter", "NONE")?.as_str() {
        "NONE" => Filter::None,
        "OCTAHEDRAL" => Filter::Octahedral,
        "QUATERNION" => Filter::Quaternion,
        "EXPONENTIAL" => Filter::Exponential,
        other => return Err(format!("has filter {other:?}, which bounce does not know")),
    };
    let c = Compressed {
        buffer: integer("buffer", None)?,
        offset: integer("byteOffset", Some(0))?,
        length: integer("byteLength", None)?,
        stride: integer("byteStride", None)?,
        count: integer("count", None)?,
        mode,
        filter,
    };
    check(&c)?;
    Ok(c)
}

/// The codecs' preconditions (what the C decoders assert), as errors.
fn check(c: &Compressed) -> Result<(), String> {
    match c.mode {
        Mode::Attributes => {
            if c.stride == 0 || c.stride > 256 || c.stride % 4 != 0 {
                return Err(format!(
                    "ATTRIBUTES need a byteStride that is a multiple of 4 in 4..=256, not {}",
                    c.stride
                ));
            }
        }
        Mode::Triangles | Mode::Indices => {
            if c.stride != 2 && c.stride != 4 {
                return Err(format!(
                    "index data needs byteStride 2 or 4, not {}",
                    c.stride
                ));
            }
            if c.mode == Mode::Triangles && c.count % 3 != 0 {
                return Err(format!(
                    "TRIANGLES count {} is not a multiple of 3",
                    c.count
                ));
            }
        }
    }
    let filter_ok = match c.filter {
        Filter::None => true,
        _ if c.mode != Mode::Attributes => false,
        Filter::Octahedral => c.stride == 4 || c.stride == 8,
        Filter::Quaternion => c.stride == 8,
        Filter::Exponential => c.stride % 4 == 0,
    };
    if !filter_ok {
        return Err(format!(
            "filter {} cannot apply to {} data of byteStride {}",
            c.filter.name(),
            c.mode.name(),
            c.stride
        ));
    }
    Ok(())
}

/// Decodes `c` from the bytes of its buffer.
fn decode(c: &Compressed, source: &[u8]) -> Result<Vec<u8>, String> {
    let size = c
        .count
        .checked_mul(c.stride)
        .ok_or("decodes to more bytes than this machine addresses")?;
    let mut out = vec![0u8; size];
    let src_ptr = source.as_ptr();
    let dst = out.as_mut_ptr().cast();
    // SAFETY: `out` holds count * stride bytes, `source` is a live slice of its stated
    // length, and `check` has established every precondition the decoders assert; they
    // read only within `source` (meshoptimizer validates untrusted input) and write only
    // within `count * stride` bytes of `out`.
    let status = unsafe {
        match c.mode {
            Mode::Attributes => ::meshopt::ffi::meshopt_decodeVertexBuffer(
                dst,
                c.count,
                c.stride,
                src_ptr,
                source.len(),
            ),
            Mode::Triangles => ::meshopt::ffi::meshopt_decodeIndexBuffer(
                dst,
                c.count,
                c.stride,
                src_ptr,
                source.len(),
            ),
            Mode::Indices => ::meshopt::ffi::meshopt_decodeIndexSequence(
                dst,
                c.count,
                c.stride,
                src_ptr,
                source.len(),
            ),
        }
    };
    if status != 0 {
        return Err(format!(
            "its {} data does not decode (meshoptimizer error {status})",
            c.mode.name()
        ));
    }
    // SAFETY: as above; each filter rewrites `count` elements of `stride` bytes in place,
    // and `check` has matched the stride to the filter.
    unsafe {
        let data = out.as_mut_ptr().cast();
        match c.filter {
            Filter::None => {}
            Filter::Octahedral => ::meshopt::ffi::meshopt_decodeFilterOct(data, c.count, c.stride),
            Filter::Quaternion => ::meshopt::ffi::meshopt_decodeFilterQuat(data, c.count, c.stride),
            Filter::Exponential => ::meshopt::ffi::meshopt_decodeFilterExp(data, c.count, c.stride),
        }
    }
    Ok(out)
}

/// Decodes every compressed buffer view of `root` into a buffer of its own (appended to
/// `root.buffers` and `buffers`) and points the view at it. What the decoded data takes is
/// charged to `budget` first. Errors name the view.
pub(crate) fn decompress(
    root: &mut json::Root,
    buffers: &mut Vec<Result<Vec<u8>, String>>,
    budget: &HostBudget,
) -> Result<(), (String, String)> {
    // Decoded buffers are appended below; the extension may only name the file's own, and
    // never a fallback buffer (which holds no data).
    let declared = root.buffers.len();
    let is_fallback = |b: &json::Buffer| {
        b.extensions
            .as_ref()
            .and_then(|e| e.others.get(EXTENSION))
            .and_then(|e| e.get("fallback"))
            .and_then(json::Value::as_bool)
            == Some(true)
    };
    for index in 0..root.buffer_views.len() {
        let object = root.buffer_views[index]
            .extensions
            .as_ref()
            .and_then(|e| e.others.get(EXTENSION))
            .cloned();
        let Some(object) = object else { continue };
        let name = format!("buffer view {index}");
        let fail = |cause: String| (name.clone(), format!("{EXTENSION}: {cause}"));
        let c = parse(&object).map_err(fail)?;
        if c.buffer >= declared {
            return Err(fail(format!("buffer {} does not exist", c.buffer)));
        }
        if root.buffers.get(c.buffer).is_some_and(is_fallback) {
            return Err(fail(format!(
                "names buffer {}, a fallback buffer",
                c.buffer
            )));
        }
        // The view describes the decoded data: its stride (if any) and length must agree.
        let view = &root.buffer_views[index];
        if let Some(stride) = view.byte_stride.filter(|s| s.0 != c.stride) {
            return Err(fail(format!(
                "byteStride {} differs from the view's {}",
                c.stride, stride.0
            )));
        }
        let size = (c.count as u64).saturating_mul(c.stride as u64);
        if view.byte_length.0 != size {
            return Err(fail(format!(
                "decodes to {size} bytes ({} x {}) but the view's byteLength is {}",
                c.count, c.stride, view.byte_length.0
            )));
        }
        let source = container::loaded_buffer(buffers, c.buffer).map_err(fail)?;
        let bytes = container::byte_range(source, c.buffer, c.offset as u64, c.length as u64)
            .map_err(fail)?;
        budget
            .charge(size)
            .map_err(|why| fail(format!("decodes to {size} bytes, which {why}")))?;
        let decoded = decode(&c, bytes).map_err(fail)?;
        let new_buffer = container::append_buffer(root, buffers, decoded);
        let view = &mut root.buffer_views[index];
        view.buffer = new_buffer;
        view.byte_offset = None;
        view.byte_length = USize64(size);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compressed(mode: &str, stride: u64, count: u64, filter: &str) -> json::Value {
        serde_json::json!({"buffer": 0, "byteLength": 8, "byteStride": stride, "count": count,
                           "mode": mode, "filter": filter})
    }

    #[test]
    fn the_codecs_preconditions_are_errors_before_any_decoding() {
        assert!(parse(&compressed("ATTRIBUTES", 12, 4, "NONE")).is_ok());
        assert!(parse(&compressed("TRIANGLES", 2, 6, "NONE")).is_ok());
        assert!(parse(&compressed("ATTRIBUTES", 8, 4, "QUATERNION")).is_ok());
        for (object, expected) in [
            (compressed("ATTRIBUTES", 6, 4, "NONE"), "multiple of 4"),
            (compressed("ATTRIBUTES", 260, 4, "NONE"), "multiple of 4"),
            (compressed("TRIANGLES", 2, 5, "NONE"), "not a multiple of 3"),
            (compressed("INDICES", 1, 5, "NONE"), "byteStride 2 or 4"),
            (
                compressed("ATTRIBUTES", 12, 4, "OCTAHEDRAL"),
                "cannot apply",
            ),
            (compressed("TRIANGLES", 4, 3, "EXPONENTIAL"), "cannot apply"),
            (compressed("SPLINES", 4, 3, "NONE"), "has mode \"SPLINES\""),
            (compressed("ATTRIBUTES", 4, 3, "COLOR"), "filter \"COLOR\""),
        ] {
            let error = parse(&object).unwrap_err();
            assert!(error.contains(expected), "{error}");
        }
    }

    #[test]
    fn corrupt_data_is_an_error() {
        let c = parse(&compressed("ATTRIBUTES", 12, 4, "NONE")).unwrap();
        let error = decode(&c, &[0xa0, 1, 2, 3, 4, 5, 6, 7]).unwrap_err();
        assert!(error.contains("does not decode"), "{error}");
    }
}
