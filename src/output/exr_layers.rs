//! Multilayer OpenEXR: named layers of named `f32` channels (beauty, AOVs, sample counts) in one file.
//!
//! Layers use the single-part naming convention of OpenEXR's "Interpreting
//! OpenEXR Deep Pixels / Multi-View and Layers" notes (also what Blender's
//! multilayer files, OpenImageIO and tev read): every channel lives in one part,
//! and a channel of layer `albedo` is named `albedo.R`. The main image's channels
//! (`R`, `G`, `B`, `A`) carry no prefix, so a plain RGBA reader (our own
//! [`read_exr`](super::read_exr) included) still finds the beauty image.
//!
//! Writing is lossless (ZIP16, `f32`) and deterministic: channels are stored in
//! name order (the order OpenEXR requires) and header attributes sorted, so the
//! bytes do not depend on the order layers or channels were given in.

use std::cmp::Ordering;
use std::fs::File;
use std::io::{BufReader, Seek, SeekFrom};
use std::path::Path;

use exr::meta::attribute::AttributeValue;
use exr::meta::MetaData;
use exr::prelude::{
    read, AnyChannel, AnyChannels, Encoding, FlatSamples, ReadChannels, ReadLayers, WritableImage,
};

use super::exr_io::{
    check_plausible_size, decode_text, layer_attributes, too_large, write_exr_atomically,
    MAX_READ_PIXELS,
};
use super::{Metadata, OutputError};

/// The most samples (pixels × channels) a layered read accepts: 2^30, 4 GiB of
/// `f32`, the same budget as an RGBA image of [`MAX_READ_PIXELS`]. A damaged or
/// hostile header could otherwise ask for any allocation.
const MAX_READ_SAMPLES: u64 = 1 << 30;

/// OpenEXR's limit on a channel name (with the long-names flag).
const MAX_CHANNEL_NAME: usize = 255;

/// One EXR layer: `name` "" is the main image (channels R, G, B, A unprefixed);
/// others are written with channel names `"<name>.<channel>"` (e.g. "Albedo.R",
/// "N.X"), which tev, Blender and OpenImageIO read as layers. (The names bounce
/// gives its film's layers in files are aov_names.rs's.)
///
/// Each channel holds `width * height` values, rows top to bottom, pixels left to
/// right. Channel names must be non-empty and contain no `.` (the separator).
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    pub name: String,
    pub channels: Vec<(String, Vec<f32>)>,
}

impl Layer {
    /// The values of channel `name`, if the layer has it.
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels
            .iter()
            .find(|(channel, _)| channel == name)
            .map(|(_, values)| values.as_slice())
    }
}

/// The layout of a layered EXR file, read from its header alone.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrInfo {
    pub width: u32,
    pub height: u32,
    /// Layer names with their channel names, in the order [`read_exr_layers`] returns.
    pub layers: Vec<(String, Vec<String>)>,
    /// Custom string attributes, sorted by name.
    pub metadata: Metadata,
}

/// Writes `layers` as one single-part scan-line OpenEXR file of 32-bit float
/// channels, with `metadata` as string attributes of its header.
///
/// Refused (nothing is written): a zero size, no layers, a layer without
/// channels, two layers with one name, two channels with one name in a layer, a
/// channel name that is empty or contains `.` or NUL, a full channel name over
/// 255 bytes, a channel whose length is not `width * height`, and metadata that
/// [`write_exr`](super::write_exr) refuses.
pub fn write_exr_layers(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[Layer],
    metadata: &Metadata,
) -> Result<(), OutputError> {
    let channels = exr_channels(path, width, height, layers)?;
    let attributes = layer_attributes(path, metadata)?;
    let size = (width as usize, height as usize);
    // SMALL_LOSSLESS is ZIP16 scan lines in increasing line order (see write_exr).
    let layer = exr::prelude::Layer::new(
        size,
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let image = exr::prelude::Image::from_layer(layer);
    write_exr_atomically(path, |writer| image.write().to_buffered(writer))
}

/// Checks `layers` and turns them into EXR channels with full (prefixed) names.
fn exr_channels(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[Layer],
) -> Result<Vec<AnyChannel<FlatSamples>>, OutputError> {
    let invalid = |reason: String| OutputError::InvalidImage {
        path: path.to_path_buf(),
        reason,
    };
    if width == 0 || height == 0 {
        return Err(invalid(format!(
            "the image is {width}x{height}; both sides must be at least 1 pixel"
        )));
    }
    if layers.is_empty() {
        return Err(invalid("there are no layers to write".into()));
    }
    let pixels = u64::from(width) * u64::from(height);
    let mut channels = Vec::new();
    for (index, layer) in layers.iter().enumerate() {
        let label = describe_layer(&layer.name);
        if layers[..index].iter().any(|other| other.name == layer.name) {
            return Err(invalid(format!("{label} appears more than once")));
        }
        if layer.name.contains('\0') {
            return Err(invalid(format!("{label} has a NUL byte in its name")));
        }
        if layer.channels.is_empty() {
            return Err(invalid(format!("{label} has no channels")));
        }
        for (position, (name, values)) in layer.channels.iter().enumerate() {
            if name.is_empty() || name.contains('.') || name.contains('\0') {
                return Err(invalid(format!(
                    "{label} has a channel named {name:?}; channel names must be non-empty, without '.' or NUL"
                )));
            }
            if layer.channels[..position]
                .iter()
                .any(|(other, _)| other == name)
            {
                return Err(invalid(format!(
                    "{label} has more than one channel {name:?}"
                )));
            }
            let full = full_channel_name(&layer.name, name);
            if full.len() > MAX_CHANNEL_NAME {
                return Err(invalid(format!(
                    "channel name {full:?} is longer than {MAX_CHANNEL_NAME} bytes"
                )));
            }
            if values.len() as u64 != pixels {
                return Err(invalid(format!(
                    "channel {full:?} holds {} values but the image is {width}x{height} = {pixels} pixels",
                    values.len()
                )));
            }
            channels.push(AnyChannel::new(
                full.as_str(),
                FlatSamples::F32(values.clone()),
            ));
        }
    }
    Ok(channels)
}

/// `name.channel`, or `channel` alone for the main layer.
fn full_channel_name(layer: &str, channel: &str) -> String {
    if layer.is_empty() {
        channel.to_owned()
    } else {
        format!("{layer}.{channel}")
    }
}

fn describe_layer(name: &str) -> String {
    if name.is_empty() {
        "the main layer".to_owned()
    } else {
        format!("layer {name:?}")
    }
}

/// Splits a full channel name at its last `.` into layer and channel. A name
/// without a dot, or with nothing on one side of its last dot (".R", "x."),
/// belongs whole to the main layer; so distinct full names never collide.
fn split_channel_name(full: &str) -> (&str, &str) {
    match full.rsplit_once('.') {
        Some((layer, channel)) if !layer.is_empty() && !channel.is_empty() => (layer, channel),
        _ => ("", full),
    }
}

/// Reads every layer of an OpenEXR file as `f32` channels (16-bit float and
/// 32-bit integer samples are converted), with its custom string attributes
/// sorted by name.
///
/// Channels are grouped into layers by the prefix before their last `.`; names
/// without one go to layer "". Layers come sorted by name (so the main layer is
/// first), channels in the order R, G, B, A, then the others by name. Multi-part
/// files are read too when all parts have the same size: a part's channels are
/// prefixed with the part's name (a single part's name is ignored). Subsampled
/// and deep channels are refused.
pub fn read_exr_layers(path: &Path) -> Result<(u32, u32, Vec<Layer>, Metadata), OutputError> {
    let (mut reader, meta) = open_and_check(path)?;
    let info = exr_info(path, &meta)?;
    reader
        .seek(SeekFrom::Start(0))
        .map_err(|source| OutputError::Open {
            path: path.to_path_buf(),
            source,
        })?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|source| decode_error(path, source))?;

    let prefix_parts = image.layer_data.len() > 1;
    let pixels = info.width as usize * info.height as usize;
    let mut layers: Vec<Layer> = Vec::new();
    for part in image.layer_data {
        let part_name = part.attributes.layer_name.as_ref().map(decode_text);
        for channel in part.channel_data.list {
            let name = decode_text(&channel.name);
            let full = match (&part_name, prefix_parts) {
                (Some(part_name), true) => full_channel_name(part_name, &name),
                _ => name,
            };
            let values = samples_as_f32(channel.sample_data);
            if values.len() != pixels {
                return Err(decode_error_text(
                    path,
                    format!(
                        "channel {full:?} holds {} samples, not {pixels}",
                        values.len()
                    ),
                ));
            }
            let (layer_name, channel_name) = split_channel_name(&full);
            let position = layers.iter().position(|l| l.name == layer_name);
            let layer = match position {
                Some(position) => &mut layers[position],
                None => {
                    layers.push(Layer {
                        name: layer_name.to_owned(),
                        channels: Vec::new(),
                    });
                    let last = layers.len() - 1;
                    &mut layers[last]
                }
            };
            layer.channels.push((channel_name.to_owned(), values));
        }
    }
    layers.sort_by(|a, b| a.name.cmp(&b.name));
    for layer in &mut layers {
        layer.channels.sort_by(|(a, _), (b, _)| channel_order(a, b));
    }
    Ok((info.width, info.height, layers, info.metadata))
}

/// Reads the size, layer and channel names, and metadata of an OpenEXR file from
/// its header, without decoding pixels; the same checks as [`read_exr_layers`].
pub fn read_exr_info(path: &Path) -> Result<ExrInfo, OutputError> {
    let (_, meta) = open_and_check(path)?;
    exr_info(path, &meta)
}

fn open_and_check(path: &Path) -> Result<(BufReader<File>, MetaData), OutputError> {
    let file = File::open(path).map_err(|source| OutputError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = BufReader::new(file);
    let meta = MetaData::read_from_buffered(&mut reader, false)
        .map_err(|source| decode_error(path, source))?;
    let file_len = reader.get_ref().metadata().map_or(u64::MAX, |m| m.len());
    for header in &meta.headers {
        let size = (header.layer_size.width(), header.layer_size.height());
        let samples =
            (size.0 as u64 * size.1 as u64).saturating_mul(header.channels.list.len() as u64);
        check_plausible_size(path, file_len, size, samples)?;
    }
    Ok((reader, meta))
}

/// The layout of `meta`, after refusing what [`read_exr_layers`] cannot return:
/// deep parts, parts of different sizes, subsampled channels, and more samples
/// than [`MAX_READ_SAMPLES`].
fn exr_info(path: &Path, meta: &MetaData) -> Result<ExrInfo, OutputError> {
    let Some(first) = meta.headers.first() else {
        return Err(decode_error_text(path, "the file has no parts".into()));
    };
    let size = first.layer_size;
    let prefix_parts = meta.headers.len() > 1;
    let mut layers: Vec<(String, Vec<String>)> = Vec::new();
    let mut full_names: Vec<String> = Vec::new();
    let mut metadata = Metadata::new();
    for header in &meta.headers {
        if header.deep {
            return Err(decode_error_text(path, "deep data is not supported".into()));
        }
        if header.layer_size != size {
            return Err(decode_error_text(
                path,
                format!(
                    "its parts differ in size ({}x{} and {}x{})",
                    size.width(),
                    size.height(),
                    header.layer_size.width(),
                    header.layer_size.height()
                ),
            ));
        }
        let part_name = header.own_attributes.layer_name.as_ref().map(decode_text);
        for channel in &header.channels.list {
            let name = decode_text(&channel.name);
            let full = match (&part_name, prefix_parts) {
                (Some(part_name), true) => full_channel_name(part_name, &name),
                _ => name,
            };
            if channel.sampling.x() != 1 || channel.sampling.y() != 1 {
                return Err(decode_error_text(
                    path,
                    format!("channel {full:?} is subsampled, which is not supported"),
                ));
            }
            if full_names.contains(&full) {
                return Err(decode_error_text(
                    path,
                    format!("channel {full:?} appears in more than one part"),
                ));
            }
            let (layer_name, channel_name) = split_channel_name(&full);
            match layers.iter_mut().find(|(name, _)| name == layer_name) {
                Some((_, channels)) => channels.push(channel_name.to_owned()),
                None => layers.push((layer_name.to_owned(), vec![channel_name.to_owned()])),
            }
            full_names.push(full);
        }
        let attributes = header
            .shared_attributes
            .other
            .iter()
            .chain(header.own_attributes.other.iter());
        for (name, value) in attributes {
            if let AttributeValue::Text(text) = value {
                metadata.push((decode_text(name), decode_text(text)));
            }
        }
    }
    let (width, height) = (size.width(), size.height());
    let pixels = width as u64 * height as u64;
    if pixels > MAX_READ_PIXELS {
        return Err(too_large(path, width, height));
    }
    if pixels * full_names.len() as u64 > MAX_READ_SAMPLES {
        return Err(decode_error_text(
            path,
            format!(
                "{width}x{height} pixels of {} channels is more than the {MAX_READ_SAMPLES} samples this reader accepts",
                full_names.len()
            ),
        ));
    }
    let oversized = || too_large(path, width, height);
    let width = u32::try_from(width).map_err(|_| oversized())?;
    let height = u32::try_from(height).map_err(|_| oversized())?;
    layers.sort_by(|(a, _), (b, _)| a.cmp(b));
    for (_, channels) in &mut layers {
        channels.sort_by(|a, b| channel_order(a, b));
    }
    // Parts of a multi-part file share attributes such as the metadata; keep each once.
    metadata.sort();
    metadata.dedup();
    Ok(ExrInfo {
        width,
        height,
        layers,
        metadata,
    })
}

/// The canonical channel order: R, G, B, A first (in that order), then the rest by name.
fn channel_order(a: &str, b: &str) -> Ordering {
    let rank = |name: &str| match name {
        "R" => 0,
        "G" => 1,
        "B" => 2,
        "A" => 3,
        _ => 4,
    };
    (rank(a), a).cmp(&(rank(b), b))
}

fn samples_as_f32(samples: FlatSamples) -> Vec<f32> {
    match samples {
        FlatSamples::F32(values) => values,
        FlatSamples::F16(values) => values.into_iter().map(|v| v.to_f32()).collect(),
        // Integer channels (object ids and the like) are exact up to 2^24.
        FlatSamples::U32(values) => values.into_iter().map(|v| v as f32).collect(),
    }
}

fn decode_error(path: &Path, source: exr::error::Error) -> OutputError {
    OutputError::ExrDecode {
        path: path.to_path_buf(),
        source,
    }
}

fn decode_error_text(path: &Path, reason: String) -> OutputError {
    decode_error(path, exr::error::Error::NotSupported(reason.into()))
}

#[cfg(test)]
mod tests {
    use super::super::{read_exr, test_dir, write_exr, Image};
    use super::*;

    /// Values covering the f32 range: gradients, -0, a subnormal, infinities, a NaN
    /// with a payload. `seed` makes each channel different.
    fn values(count: usize, seed: u32) -> Vec<f32> {
        let mut values: Vec<f32> = (0..count)
            .map(|i| (i as f32 * 0.37 + seed as f32).sin() * (seed + 1) as f32)
            .collect();
        let specials = [
            -0.0,
            f32::from_bits(1),
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::from_bits(0x7fc0_1234 + seed),
        ];
        for (slot, special) in values.iter_mut().zip(specials) {
            *slot = special;
        }
        values
    }

    fn layer(name: &str, channels: &[&str], count: usize, seed: u32) -> Layer {
        Layer {
            name: name.to_owned(),
            channels: channels
                .iter()
                .enumerate()
                .map(|(i, c)| ((*c).to_owned(), values(count, seed * 10 + i as u32)))
                .collect(),
        }
    }

    /// A render's layers in the order `read_exr_layers` returns them.
    fn render_layers(width: u32, height: u32) -> Vec<Layer> {
        let n = (width * height) as usize;
        vec![
            layer("", &["R", "G", "B", "A"], n, 1),
            layer("albedo", &["R", "G", "B"], n, 2),
            layer("depth", &["Z"], n, 3),
            layer("normal", &["X", "Y", "Z"], n, 4),
            layer("samples", &["Y"], n, 5),
        ]
    }

    fn metadata() -> Metadata {
        vec![
            ("bounce:sample_range".into(), "0..32".into()),
            ("bounce:spp".into(), "32".into()),
            ("bounce:note".into(), "λ ≈ 550 nm".into()),
        ]
    }

    /// Layer and channel names with each value's bits (NaN compares equal to itself).
    type LayerBits = Vec<(String, Vec<(String, Vec<u32>)>)>;

    fn bits(layers: &[Layer]) -> LayerBits {
        layers
            .iter()
            .map(|l| {
                let channels = l
                    .channels
                    .iter()
                    .map(|(c, v)| (c.clone(), v.iter().map(|x| x.to_bits()).collect()))
                    .collect();
                (l.name.clone(), channels)
            })
            .collect()
    }

    #[test]
    fn round_trip_is_bit_exact_with_metadata_and_canonical_order() {
        let dir = test_dir("layers-round-trip");
        let path = dir.join("layers.exr");
        // 37 rows: two full 16-line ZIP blocks and a partial one.
        let layers = render_layers(23, 37);
        write_exr_layers(&path, 23, 37, &layers, &metadata()).unwrap();
        let (width, height, read_back, read_metadata) = read_exr_layers(&path).unwrap();
        assert_eq!((width, height), (23, 37));
        assert_eq!(bits(&read_back), bits(&layers));
        let mut sorted = metadata();
        sorted.sort();
        assert_eq!(read_metadata, sorted);

        let info = read_exr_info(&path).unwrap();
        assert_eq!((info.width, info.height), (23, 37));
        assert_eq!(info.metadata, sorted);
        let names: Vec<(String, Vec<String>)> = layers
            .iter()
            .map(|l| {
                (
                    l.name.clone(),
                    l.channels.iter().map(|c| c.0.clone()).collect(),
                )
            })
            .collect();
        assert_eq!(info.layers, names);
        let to_bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let green = read_back[1].channel("G").map(to_bits);
        assert_eq!(green, Some(to_bits(&layers[1].channels[1].1)));
        assert_eq!(read_back[1].channel("A"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bytes_do_not_depend_on_the_order_or_the_run() {
        let dir = test_dir("layers-deterministic");
        let layers = render_layers(40, 20);
        let first = dir.join("first.exr");
        write_exr_layers(&first, 40, 20, &layers, &metadata()).unwrap();
        let first_bytes = std::fs::read(&first).unwrap();
        let mut shuffled = layers.clone();
        shuffled.reverse();
        for layer in &mut shuffled {
            layer.channels.reverse();
        }
        let mut reversed_metadata = metadata();
        reversed_metadata.reverse();
        for (i, (layers, metadata)) in [
            (&layers, metadata()),
            (&shuffled, reversed_metadata.clone()),
            (&layers, reversed_metadata),
        ]
        .into_iter()
        .enumerate()
        {
            let other = dir.join(format!("again{i}.exr"));
            write_exr_layers(&other, 40, 20, layers, &metadata).unwrap();
            assert!(
                std::fs::read(&other).unwrap() == first_bytes,
                "write {i} differs"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn layered_file_uses_prefixed_names_and_read_exr_finds_the_main_image() {
        let dir = test_dir("layers-main");
        let path = dir.join("layers.exr");
        let layers = render_layers(5, 3);
        write_exr_layers(&path, 5, 3, &layers, &metadata()).unwrap();

        let meta = MetaData::read_from_file(&path, false).unwrap();
        assert_eq!(meta.headers.len(), 1, "one part");
        let names: Vec<String> = meta.headers[0]
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        let expected = [
            "A",
            "B",
            "G",
            "R",
            "albedo.B",
            "albedo.G",
            "albedo.R",
            "depth.Z",
            "normal.X",
            "normal.Y",
            "normal.Z",
            "samples.Y",
        ];
        assert_eq!(names, expected);

        let (image, read_metadata) = read_exr(&path).unwrap();
        assert_eq!((image.width, image.height), (5, 3));
        for (i, pixel) in image.pixels.iter().enumerate() {
            let expected: Vec<u32> = layers[0]
                .channels
                .iter()
                .map(|c| c.1[i].to_bits())
                .collect();
            assert_eq!(pixel.map(f32::to_bits).to_vec(), expected, "pixel {i}");
        }
        assert_eq!(read_metadata.len(), metadata().len());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn main_layer_alone_is_byte_identical_to_write_exr() {
        let dir = test_dir("layers-vs-rgba");
        let (width, height) = (9u32, 18u32);
        let main = layer("", &["R", "G", "B", "A"], (width * height) as usize, 7);
        let image = Image {
            width,
            height,
            pixels: (0..(width * height) as usize)
                .map(|i| std::array::from_fn(|c| main.channels[c].1[i]))
                .collect(),
        };
        let layered = dir.join("layered.exr");
        let plain = dir.join("plain.exr");
        write_exr_layers(&layered, width, height, &[main], &metadata()).unwrap();
        write_exr(&plain, &image, &metadata()).unwrap();
        assert!(std::fs::read(&layered).unwrap() == std::fs::read(&plain).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unstorable_layers_are_refused_and_nothing_is_written() {
        let dir = test_dir("layers-invalid");
        let path = dir.join("bad.exr");
        let good = layer("albedo", &["R"], 4, 1);
        let cases: Vec<(u32, Vec<Layer>, &str)> = vec![
            (0, vec![good.clone()], "0x2"),
            (2, vec![], "no layers"),
            (2, vec![layer("albedo", &[], 4, 1)], "has no channels"),
            (2, vec![good.clone(), good.clone()], "more than once"),
            (
                2,
                vec![layer("albedo", &["R", "R"], 4, 1)],
                "more than one channel",
            ),
            (2, vec![layer("albedo", &["a.b"], 4, 1)], "without '.'"),
            (2, vec![layer("albedo", &[""], 4, 1)], "non-empty"),
            (2, vec![layer("a\0b", &["R"], 4, 1)], "NUL"),
            (2, vec![layer(&"x".repeat(254), &["R"], 4, 1)], "255 bytes"),
            (2, vec![layer("albedo", &["R"], 3, 1)], "holds 3 values"),
        ];
        for (width, layers, reason) in cases {
            let error = write_exr_layers(&path, width, 2, &layers, &Metadata::new()).unwrap_err();
            let message = error.to_string();
            assert!(
                message.contains("bad.exr") && message.contains(reason),
                "{message}"
            );
            assert!(!path.exists());
        }
        let error = write_exr_layers(
            &path,
            2,
            2,
            std::slice::from_ref(&good),
            &vec![("channels".into(), "x".into())],
        )
        .unwrap_err();
        assert!(
            matches!(error, OutputError::InvalidMetadata { .. }),
            "{error:?}"
        );
        // The longest legal full name: 253 + '.' + 1 = 255 bytes.
        let longest = layer(&"x".repeat(253), &["R"], 4, 1);
        write_exr_layers(
            &path,
            2,
            2,
            std::slice::from_ref(&longest),
            &Metadata::new(),
        )
        .unwrap();
        assert_eq!(bits(&read_exr_layers(&path).unwrap().2), bits(&[longest]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn names_split_at_the_last_dot_with_both_sides_non_empty() {
        assert_eq!(split_channel_name("R"), ("", "R"));
        assert_eq!(split_channel_name("albedo.R"), ("albedo", "R"));
        assert_eq!(split_channel_name("view.left.R"), ("view.left", "R"));
        assert_eq!(split_channel_name(".R"), ("", ".R"));
        assert_eq!(split_channel_name("x."), ("", "x."));
        assert_eq!(split_channel_name("."), ("", "."));
    }

    #[test]
    fn reads_multi_part_half_float_files_from_other_writers() {
        use exr::prelude::{f16, Image as ExrImage, Layer as ExrLayer, LayerAttributes};
        let dir = test_dir("layers-foreign");
        let path = dir.join("parts.exr");
        let part = |name: &str, channels: Vec<AnyChannel<FlatSamples>>| {
            ExrLayer::new(
                (3, 2),
                LayerAttributes::named(name),
                Encoding::FAST_LOSSLESS,
                AnyChannels::sort(channels.into()),
            )
        };
        // Multiples of 1/4 below 2048 are exact in f16.
        let quarter = |i: usize, c: usize| (i * 4 + c) as f32 * 0.25;
        let half =
            |c: usize| FlatSamples::F16((0..6).map(|i| f16::from_f32(quarter(i, c))).collect());
        let beauty = part(
            "beauty",
            vec![AnyChannel::new("R", half(0)), AnyChannel::new("G", half(1))],
        );
        let ids = part(
            "id",
            vec![AnyChannel::new(
                "object",
                FlatSamples::U32(vec![0, 1, 2, 3, 4, 1 << 20]),
            )],
        );
        ExrImage::from_layers(
            exr::meta::header::ImageAttributes::with_size((3, 2)),
            vec![beauty, ids],
        )
        .write()
        .to_file(&path)
        .unwrap();
        let (width, height, layers, _) = read_exr_layers(&path).unwrap();
        assert_eq!((width, height), (3, 2));
        let expected = vec![
            Layer {
                name: "beauty".into(),
                channels: vec![
                    ("R".into(), (0..6).map(|i| quarter(i, 0)).collect()),
                    ("G".into(), (0..6).map(|i| quarter(i, 1)).collect()),
                ],
            },
            Layer {
                name: "id".into(),
                channels: vec![("object".into(), vec![0.0, 1.0, 2.0, 3.0, 4.0, 1048576.0])],
            },
        ];
        assert_eq!(layers, expected);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn damaged_files_are_errors_naming_the_path() {
        let dir = test_dir("layers-damaged");
        let missing = dir.join("missing.exr");
        let error = read_exr_layers(&missing).unwrap_err();
        assert!(matches!(error, OutputError::Open { .. }), "{error:?}");
        assert!(read_exr_info(&missing).is_err());

        let path = dir.join("cut.exr");
        write_exr_layers(&path, 16, 16, &render_layers(16, 16), &metadata()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        // Cut points in the magic number, the header, the offset table and the pixel data.
        for cut in [0, 3, 40, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let error = read_exr_layers(&path).unwrap_err();
            assert!(error.to_string().contains("cut.exr"), "cut {cut}: {error}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
