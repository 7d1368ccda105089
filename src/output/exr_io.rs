//! OpenEXR output and input: linear RGBA `f32` with string metadata, byte-for-byte reproducible.

use std::collections::HashSet;
use std::fs::File;
use std::io::{BufReader, BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use exr::meta::attribute::{AttributeValue, ChannelList, Text};
use exr::meta::header::{standard_names, LayerAttributes};
use exr::meta::MetaData;
use exr::prelude::{
    read, Encoding, Layer, ReadChannels, ReadLayers, SpecificChannels, Vec2, WritableImage,
};

use super::atomic::atomic_write;
use super::exr_header::sort_header_attributes;
use super::{Image, Metadata, OutputError};

/// The largest image `read_exr` accepts: 2^28 pixels (16384 × 16384), 4 GiB as RGBA
/// `f32`. A damaged or hostile header could otherwise ask for any allocation.
pub(super) const MAX_READ_PIXELS: u64 = 1 << 28;

/// How many times its size an OpenEXR file may decode to, with a floor below which any
/// header is believed. The tightest compressions OpenEXR has, ZIP and RLE on constant
/// data, stay near deflate's limit of about 1,000 : 1 of the samples' own bytes, so a header
/// that declares more than this cannot be backed by its file: a few hundred damaged bytes
/// could otherwise make the reader allocate gigabytes before finding out.
const MAX_DECODE_RATIO: u64 = 2048;
const DECODE_FLOOR_BYTES: u64 = 64 << 20;

/// Refuses a header whose `samples` (pixels x channels, read as f32) are far more than the
/// `file_len` bytes of `path` can hold (see [`MAX_DECODE_RATIO`]).
pub(super) fn check_plausible_size(
    path: &Path,
    file_len: u64,
    (width, height): (usize, usize),
    samples: u64,
) -> Result<(), OutputError> {
    let decoded = samples.saturating_mul(4);
    if decoded
        > file_len
            .saturating_mul(MAX_DECODE_RATIO)
            .max(DECODE_FLOOR_BYTES)
    {
        return Err(OutputError::ExrDecode {
            path: path.to_path_buf(),
            source: exr::error::Error::Invalid(
                format!(
                    "its header declares {width}x{height} pixels, {} of samples, far more than \
                     its {file_len} bytes can hold: the file is damaged",
                    crate::bytes::format_bytes(decoded)
                )
                .into(),
            ),
        });
    }
    Ok(())
}

/// Writes `image` as a single-layer scan-line OpenEXR file with channels R, G, B, A
/// in 32-bit float, and `metadata` as string attributes of its header.
///
/// Compression is ZIP over blocks of 16 lines: lossless (the bits of every sample,
/// NaN payloads included, come back unchanged) and deterministic, and the header
/// attributes are written sorted by name, so the same input always gives the same
/// bytes. Metadata values are stored as their UTF-8 bytes; names must be 1 to 255
/// bytes without NUL, unique, and not one of the standard OpenEXR attribute names.
pub fn write_exr(path: &Path, image: &Image, metadata: &Metadata) -> Result<(), OutputError> {
    image.validate(path)?;
    let attributes = layer_attributes(path, metadata)?;
    let size = (image.width as usize, image.height as usize);
    let channels = SpecificChannels::rgba(|position: Vec2<usize>| {
        // Positions lie inside `size`, which came from the u32 width and height.
        let [r, g, b, a] = image.get(position.x() as u32, position.y() as u32);
        (r, g, b, a)
    });
    // SMALL_LOSSLESS is ZIP16 scan lines in increasing line order; the fixed order
    // keeps the chunk sequence independent of which compression thread finishes first.
    let layer = Layer::new(size, attributes, Encoding::SMALL_LOSSLESS, channels);
    let exr_image = exr::prelude::Image::from_layer(layer);

    write_exr_atomically(path, |writer| exr_image.write().to_buffered(writer))
}

/// Runs the EXR `encode` step on a temporary file through [`atomic_write`], then
/// sorts the header attributes so the bytes do not depend on hash order.
pub(super) fn write_exr_atomically(
    path: &Path,
    encode: impl FnOnce(&mut BufWriter<File>) -> exr::error::UnitResult,
) -> Result<(), OutputError> {
    atomic_write(path, |writer| {
        encode(&mut *writer).map_err(|source| OutputError::ExrEncode {
            path: path.to_path_buf(),
            source,
        })?;
        let io_error = |source| OutputError::Write {
            path: path.to_path_buf(),
            source,
        };
        writer.flush().map_err(io_error)?;
        sort_header_attributes(writer.get_mut()).map_err(io_error)
    })
}

/// The layer attributes: defaults plus one text attribute per metadata entry.
pub(super) fn layer_attributes(
    path: &Path,
    metadata: &Metadata,
) -> Result<LayerAttributes, OutputError> {
    let mut attributes = LayerAttributes::default();
    let mut seen = HashSet::new();
    for (key, value) in metadata {
        let refuse = |reason: &str| OutputError::InvalidMetadata {
            path: path.to_path_buf(),
            key: key.clone(),
            reason: reason.to_owned(),
        };
        if key.is_empty() {
            return Err(refuse("has an empty name"));
        }
        if key.len() > 255 {
            return Err(refuse("has a name longer than 255 bytes"));
        }
        if key.as_bytes().contains(&0) {
            return Err(refuse("has a NUL byte in its name"));
        }
        if standard_names::ALL.contains(&key.as_bytes()) {
            return Err(refuse("uses the name of a standard OpenEXR attribute"));
        }
        if !seen.insert(key.as_str()) {
            return Err(refuse("appears more than once"));
        }
        attributes.other.insert(
            Text::from_slice_unchecked(key.as_bytes()),
            AttributeValue::Text(Text::from_slice_unchecked(value.as_bytes())),
        );
    }
    Ok(attributes)
}

/// Reads the first layer with R, G and B channels of an OpenEXR file as RGBA `f32`
/// (16-bit, 32-bit float and 32-bit integer samples are converted; A is 1 where the
/// file has no alpha), and its custom string attributes sorted by name.
///
/// Reads what [`write_exr`] writes, and plain RGB(A) files from other renderers.
/// The image is the layer's data window; a display window offset is ignored.
/// Attribute text that is not UTF-8 is decoded as Latin-1.
pub fn read_exr(path: &Path) -> Result<(Image, Metadata), OutputError> {
    let file = File::open(path).map_err(|source| OutputError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = BufReader::new(file);
    let decode_error = |source| OutputError::ExrDecode {
        path: path.to_path_buf(),
        source,
    };

    // Check the header first, to report a missing RGB layer or an oversized image
    // clearly instead of failing (or allocating) inside the decoder.
    let meta = MetaData::read_from_buffered(&mut reader, false).map_err(decode_error)?;
    let file_len = reader.get_ref().metadata().map_or(u64::MAX, |m| m.len());
    check_readable(path, &meta, file_len)?;
    reader
        .seek(SeekFrom::Start(0))
        .map_err(|source| OutputError::Open {
            path: path.to_path_buf(),
            source,
        })?;

    let exr_image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| PixelGrid::new(resolution.width(), resolution.height()),
            |grid: &mut PixelGrid, position, (r, g, b, a): (f32, f32, f32, f32)| {
                grid.set(position.x(), position.y(), [r, g, b, a]);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(decode_error)?;

    let mut metadata: Metadata = exr_image
        .layer_data
        .attributes
        .other
        .iter()
        .chain(exr_image.attributes.other.iter())
        .filter_map(|(name, value)| match value {
            AttributeValue::Text(text) => Some((decode_text(name), decode_text(text))),
            _ => None,
        })
        .collect();
    metadata.sort();

    let grid = exr_image.layer_data.channel_data.pixels;
    let oversized = || too_large(path, grid.width, grid.height);
    let image = Image {
        width: u32::try_from(grid.width).map_err(|_| oversized())?,
        height: u32::try_from(grid.height).map_err(|_| oversized())?,
        pixels: grid.pixels,
    };
    Ok((image, metadata))
}

/// Refuses files without an RGB layer, or too large to hold, before decoding.
fn check_readable(path: &Path, meta: &MetaData, file_len: u64) -> Result<(), OutputError> {
    let has_rgb = |channels: &ChannelList| {
        ["R", "G", "B"]
            .iter()
            .all(|name| channels.list.iter().any(|c| c.name.eq(name)))
    };
    let mut rgb_headers = meta
        .headers
        .iter()
        .filter(|h| !h.deep && has_rgb(&h.channels))
        .peekable();
    if rgb_headers.peek().is_none() {
        let names: Vec<String> = meta
            .headers
            .iter()
            .flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string()))
            .collect();
        return Err(OutputError::ExrDecode {
            path: path.to_path_buf(),
            source: exr::error::Error::NotSupported(
                format!(
                    "no layer has R, G and B channels (channels: {})",
                    names.join(", ")
                )
                .into(),
            ),
        });
    }
    for header in rgb_headers {
        let (width, height) = (header.layer_size.width(), header.layer_size.height());
        if width as u64 * height as u64 > MAX_READ_PIXELS {
            return Err(too_large(path, width, height));
        }
        // Read as RGBA f32, whatever the file holds.
        let samples = width as u64 * height as u64 * 4;
        check_plausible_size(path, file_len, (width, height), samples)?;
    }
    Ok(())
}

pub(super) fn too_large(path: &Path, width: usize, height: usize) -> OutputError {
    OutputError::ExrDecode {
        path: path.to_path_buf(),
        source: exr::error::Error::NotSupported(
            format!(
                "{width}x{height} pixels is more than the {MAX_READ_PIXELS} this reader accepts"
            )
            .into(),
        ),
    }
}

/// UTF-8 if it is valid UTF-8, otherwise each byte as its Latin-1 character
/// (what OpenEXR files from older tools contain).
pub(super) fn decode_text(text: &Text) -> String {
    let bytes = text.as_slice();
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_owned(),
        Err(_) => bytes.iter().map(|&b| char::from(b)).collect(),
    }
}

/// Row-major pixel storage the EXR decoder fills.
struct PixelGrid {
    width: usize,
    height: usize,
    pixels: Vec<[f32; 4]>,
}

impl PixelGrid {
    fn new(width: usize, height: usize) -> PixelGrid {
        // Bounded by MAX_READ_PIXELS, checked on the header before decoding.
        let count = width.saturating_mul(height);
        PixelGrid {
            width,
            height,
            pixels: vec![[0.0, 0.0, 0.0, 1.0]; count],
        }
    }

    fn set(&mut self, x: usize, y: usize, value: [f32; 4]) {
        if x < self.width {
            if let Some(slot) = self.pixels.get_mut(y * self.width + x) {
                *slot = value;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_dir;
    use super::*;

    /// An image whose samples exercise the whole f32 range: gradients, negatives,
    /// -0, subnormals, infinities, a NaN with a payload, and alpha.
    fn test_image(width: u32, height: u32) -> Image {
        let mut image = Image::new(width, height);
        for (i, pixel) in image.pixels.iter_mut().enumerate() {
            let t = i as f32 / (width * height) as f32;
            *pixel = [t * 3.7, (t * 40.0).sin(), 1.0 - t, (i % 5) as f32 / 4.0];
        }
        image.pixels[0] = [-0.0, f32::from_bits(1), f32::INFINITY, f32::NEG_INFINITY];
        image.pixels[1] = [
            f32::from_bits(0x7fc0_1234),
            -1.5e-30,
            f32::MAX,
            f32::MIN_POSITIVE,
        ];
        image
    }

    fn test_metadata() -> Metadata {
        let mut metadata: Metadata = (0..8)
            .map(|i| (format!("bounce:key{i}"), format!("value {i}")))
            .collect();
        metadata.push(("bounce:version".into(), "0.1.0".into()));
        metadata.push(("bounce:note".into(), "UTF-8 survives: λ ≈ 550 nm".into()));
        metadata.push(("bounce:empty".into(), String::new()));
        metadata
    }

    fn bits(image: &Image) -> Vec<[u32; 4]> {
        image.pixels.iter().map(|p| p.map(f32::to_bits)).collect()
    }

    #[test]
    fn round_trip_is_bit_exact_with_metadata() {
        let dir = test_dir("exr-round-trip");
        let path = dir.join("image.exr");
        // 37 rows: two full 16-line ZIP blocks and a partial one.
        let image = test_image(23, 37);
        let metadata = test_metadata();
        write_exr(&path, &image, &metadata).unwrap();
        let (read_back, read_metadata) = read_exr(&path).unwrap();
        assert_eq!((read_back.width, read_back.height), (23, 37));
        assert_eq!(bits(&read_back), bits(&image));
        let mut sorted = metadata.clone();
        sorted.sort();
        assert_eq!(read_metadata, sorted);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn same_input_gives_identical_bytes() {
        let dir = test_dir("exr-deterministic");
        let image = test_image(64, 100);
        let metadata = test_metadata();
        let first = dir.join("first.exr");
        write_exr(&first, &image, &metadata).unwrap();
        let first_bytes = std::fs::read(&first).unwrap();
        // Each write builds a new attribute map with a new random hash seed; several
        // rewrites (and a reversed metadata order) would expose any order dependence.
        let mut reversed = metadata.clone();
        reversed.reverse();
        for (i, entries) in [&metadata, &reversed, &metadata, &reversed]
            .iter()
            .enumerate()
        {
            let other = dir.join(format!("again{i}.exr"));
            write_exr(&other, &image, entries).unwrap();
            assert!(
                std::fs::read(&other).unwrap() == first_bytes,
                "write {i} differs"
            );
        }
        // The file really is compressed (ZIP), not stored raw: 64*100 RGBA f32 = 102400 bytes.
        assert!(first_bytes.len() < 102_400, "{} bytes", first_bytes.len());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rewriting_replaces_the_previous_file() {
        let dir = test_dir("exr-rewrite");
        let path = dir.join("image.exr");
        write_exr(&path, &test_image(8, 8), &Metadata::new()).unwrap();
        let smaller = test_image(3, 2);
        write_exr(&path, &smaller, &Metadata::new()).unwrap();
        let (image, metadata) = read_exr(&path).unwrap();
        assert_eq!(bits(&image), bits(&smaller));
        assert!(metadata.is_empty());
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["image.exr"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reads_half_float_rgb_without_alpha_from_another_writer() {
        use exr::prelude::f16;
        let dir = test_dir("exr-foreign");
        let path = dir.join("foreign.exr");
        let (width, height) = (5usize, 3usize);
        let value = |x: usize, y: usize, c: usize| (x + 10 * y) as f32 * 0.125 + c as f32 * 0.5;
        // Written with the exr crate's own convenience API (channels R, G, B in f16,
        // no alpha, no custom attributes), as a plain renderer output would be.
        exr::prelude::write_rgb_file(&path, width, height, |x, y| {
            (
                f16::from_f32(value(x, y, 0)),
                f16::from_f32(value(x, y, 1)),
                f16::from_f32(value(x, y, 2)),
            )
        })
        .unwrap();
        let (image, metadata) = read_exr(&path).unwrap();
        assert_eq!((image.width, image.height), (5, 3));
        assert!(metadata.is_empty(), "{metadata:?}");
        for y in 0..height {
            for x in 0..width {
                // Multiples of 1/8 below 64 are exact in f16.
                let expected = [value(x, y, 0), value(x, y, 1), value(x, y, 2), 1.0];
                assert_eq!(image.get(x as u32, y as u32), expected, "({x}, {y})");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn file_without_rgb_is_refused_naming_its_channels() {
        use exr::prelude::{AnyChannel, AnyChannels, FlatSamples};
        let dir = test_dir("exr-no-rgb");
        let path = dir.join("depth.exr");
        let depth = AnyChannel::new("Z", FlatSamples::F32(vec![1.0; 4]));
        let layer = Layer::new(
            (2, 2),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(vec![depth].into()),
        );
        exr::prelude::Image::from_layer(layer)
            .write()
            .to_file(&path)
            .unwrap();
        let message = read_exr(&path).unwrap_err().to_string();
        assert!(message.contains("depth.exr"), "{message}");
        let error = read_exr(&path).unwrap_err();
        let cause = std::error::Error::source(&error)
            .map(|s| s.to_string())
            .unwrap_or_default();
        assert!(
            cause.contains("R, G and B") && cause.contains('Z'),
            "{cause}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_header_declaring_far_more_pixels_than_the_file_holds_is_refused_before_decoding() {
        // An 8 x 4 image whose data window is stretched to 67 million pixels wide by its
        // xMin (as the fuzzer found one): 4 GiB of samples from a file of under a kilobyte.
        let dir = test_dir("exr-stretched");
        let path = dir.join("stretched.exr");
        write_exr(&path, &test_image(8, 4), &Metadata::new()).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let tag = b"dataWindow\0box2i\0";
        let at = bytes.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len() + 4;
        bytes[at..at + 4].copy_from_slice(&(-67_108_850i32).to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        // The message with its causes, as the CLI prints it.
        let chain = |e: &dyn std::error::Error| {
            let mut text = e.to_string();
            let mut source = e.source();
            while let Some(cause) = source {
                text = format!("{text}: {cause}");
                source = cause.source();
            }
            text
        };
        let error = chain(&read_exr(&path).unwrap_err());
        assert!(
            error.contains("stretched.exr")
                && error.contains("declares 67108858x4 pixels, 4.00 GiB of samples")
                && error.contains("the file is damaged"),
            "{error}"
        );
        let error = chain(&crate::output::read_exr_layers(&path).unwrap_err());
        assert!(error.contains("declares 67108858x4 pixels"), "{error}");
    }

    #[test]
    fn missing_or_damaged_files_are_errors_naming_the_path() {
        let dir = test_dir("exr-bad-input");
        let missing = dir.join("missing.exr");
        let error = read_exr(&missing).unwrap_err();
        assert!(matches!(error, OutputError::Open { .. }), "{error:?}");
        assert!(error.to_string().contains("missing.exr"));

        let garbage = dir.join("garbage.exr");
        std::fs::write(&garbage, b"this is not an OpenEXR file at all").unwrap();
        let error = read_exr(&garbage).unwrap_err();
        assert!(matches!(error, OutputError::ExrDecode { .. }), "{error:?}");
        assert!(error.to_string().contains("garbage.exr"));

        // A valid file cut short after its header.
        let truncated = dir.join("truncated.exr");
        write_exr(&truncated, &test_image(16, 16), &Metadata::new()).unwrap();
        let bytes = std::fs::read(&truncated).unwrap();
        std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
        assert!(read_exr(&truncated).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unstorable_metadata_is_refused_naming_the_key() {
        let dir = test_dir("exr-bad-metadata");
        let path = dir.join("meta.exr");
        let image = test_image(2, 2);
        let cases = [
            (vec![("channels", "x")], "standard OpenEXR attribute"),
            (vec![("", "x")], "empty name"),
            (vec![("a\0b", "x")], "NUL"),
            (vec![("spp", "1"), ("spp", "2")], "more than once"),
        ];
        for (entries, reason) in cases {
            let metadata: Metadata = entries
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            let message = write_exr(&path, &image, &metadata).unwrap_err().to_string();
            assert!(
                message.contains("meta.exr") && message.contains(reason),
                "{message}"
            );
            assert!(!path.exists());
        }
        let long = "k".repeat(256);
        let error = write_exr(&path, &image, &vec![(long, String::new())]).unwrap_err();
        assert!(error.to_string().contains("255 bytes"), "{error}");
        // 255 bytes is allowed (OpenEXR's long-name limit).
        let longest = ("k".repeat(255), "v".to_owned());
        write_exr(&path, &image, &vec![longest.clone()]).unwrap();
        assert_eq!(read_exr(&path).unwrap().1, vec![longest]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn invalid_image_is_refused() {
        let dir = test_dir("exr-bad-image");
        let path = dir.join("bad.exr");
        let message = write_exr(&path, &Image::new(0, 4), &Metadata::new())
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("bad.exr") && message.contains("0x4"),
            "{message}"
        );
        assert!(!path.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
