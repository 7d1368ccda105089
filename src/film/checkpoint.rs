//! Render checkpoints: the whole accumulation state of a render in one checksummed binary file, for bit-exact resume.
//!
//! # Format, version 1
//!
//! All integers are little-endian; offsets after the header depend on its length.
//!
//! | size | field |
//! |---|---|
//! | 12 | magic `b"BOUNCECKPT\0\0"` |
//! | 4 | format version, `u32` (1) |
//! | 8 | header length `H`, `u64` |
//! | `H` | header: UTF-8 `key=value\n` lines, in order (keys without `=`, neither side with a newline) |
//! | 4, 4 | width, height, `u32` |
//! | 4 | buffer count, `u32` |
//! | per buffer: 4 | name length `N`, `u32` (1 to 255) |
//! | `N` | name, UTF-8 |
//! | 8 | pixel count, `u64` (always width × height; stored so a mismatch is caught before the data) |
//! | 16 × pixels | the pixels, four `f32` each, as their raw bits (NaN payloads kept) |
//! | 8 | FNV-1a 64 of every byte before it, `u64` |
//!
//! FNV-1a (Fowler, Noll and Vo; see the IETF draft "The FNV Non-Cryptographic Hash
//! Algorithm") detects any change of a single byte: each step xors the byte in and
//! multiplies by an odd prime, both bijections of the state, so two inputs that
//! differ in one byte keep different states to the end. It guards against damage,
//! not against tampering.
//!
//! Reading checks every length against the bytes left in the file before it
//! allocates, so a damaged length cannot ask for an absurd allocation, and refuses a
//! file with anything after the checksum.

use std::fs::File;
use std::io::{self, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use crate::output::{atomic_write, OutputError};

/// The first bytes of every checkpoint file.
const MAGIC: [u8; 12] = *b"BOUNCECKPT\0\0";
/// The format version this module writes and reads.
const FORMAT_VERSION: u32 = 1;
/// The longest buffer name, in bytes.
const MAX_BUFFER_NAME: usize = 255;
/// Pixels converted per chunk when writing or reading buffer data: 64 KiB of bytes,
/// so a 1920×1080 buffer takes a few hundred large writes, not millions of small ones.
const CHUNK_PIXELS: usize = 4096;
/// Bytes per stored pixel: four `f32`.
const PIXEL_BYTES: usize = 16;

/// The accumulation state of a render, enough to resume it bit-exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Ordered key/value pairs (settings, fingerprints, sample counts). Keys are
    /// non-empty, unique, and contain no `=`; neither keys nor values contain a
    /// newline (`\n` or `\r`).
    pub header: Vec<(String, String)>,
    pub width: u32,
    pub height: u32,
    /// Named per-pixel buffers (e.g. "film", "moments", "albedo", "normal"), each
    /// `width * height` long, rows top to bottom; names are 1 to 255 bytes and unique.
    pub buffers: Vec<(String, Vec<[f32; 4]>)>,
}

impl Checkpoint {
    /// The value of header entry `key`.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The buffer called `name`.
    pub fn buffer(&self, name: &str) -> Option<&[[f32; 4]]> {
        self.buffers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, pixels)| pixels.as_slice())
    }
}

/// Why a checkpoint could not be written or read. Each message names the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The checkpoint cannot be stored as given (bad header entry, buffer name or size).
    #[error("cannot write checkpoint {path}: {reason}")]
    Invalid { path: PathBuf, reason: String },

    /// Creating, writing or renaming the file failed; the previous file is intact.
    #[error(transparent)]
    Write(#[from] OutputError),

    /// The file could not be opened or read.
    #[error("cannot read checkpoint {path}")]
    Read {
        path: PathBuf,
        #[source]
        source: io::Error,
    },

    /// The file does not start with the checkpoint magic number.
    #[error("{path}: not a bounce checkpoint")]
    NotACheckpoint { path: PathBuf },

    /// The file is a checkpoint of a format version this build does not read.
    #[error("{path}: checkpoint format version {version} is not supported (this build reads version {FORMAT_VERSION})")]
    UnsupportedVersion { path: PathBuf, version: u32 },

    /// The file ends before the data it describes.
    #[error("{path}: the checkpoint is truncated: {what} needs {needed} bytes at offset {offset}, but the file is {len} bytes long")]
    Truncated {
        path: PathBuf,
        what: String,
        offset: u64,
        needed: u64,
        len: u64,
    },

    /// The stored checksum does not match the contents.
    #[error("{path}: the checkpoint is damaged: its checksum is {stored:016x} but its contents hash to {computed:016x}")]
    ChecksumMismatch {
        path: PathBuf,
        stored: u64,
        computed: u64,
    },

    /// The contents are inconsistent (a malformed header, a buffer of the wrong size...).
    #[error("{path}: the checkpoint is damaged: {reason}")]
    Corrupt { path: PathBuf, reason: String },
}

/// FNV-1a 64 of `bytes`, for fingerprinting the scene file and its external
/// buffers; print it as 16 hex digits (`{:016x}`).
pub fn fingerprint_bytes(bytes: &[u8]) -> u64 {
    let mut hash = Fnv1a::new();
    hash.update(bytes);
    hash.finish()
}

/// The 64-bit FNV-1a hash (offset basis and prime from the FNV specification).
#[derive(Clone, Copy)]
struct Fnv1a(u64);

impl Fnv1a {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn new() -> Fnv1a {
        Fnv1a(Self::OFFSET_BASIS)
    }

    fn update(&mut self, bytes: &[u8]) {
        let mut hash = self.0;
        for &byte in bytes {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(Self::PRIME);
        }
        self.0 = hash;
    }

    fn finish(self) -> u64 {
        self.0
    }
}

/// Writes `checkpoint` to `path` atomically (through a temporary file renamed into
/// place), so an interrupted write leaves the previous checkpoint intact.
pub fn write_checkpoint(path: &Path, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
    validate(path, checkpoint)?;
    atomic_write(path, |writer| {
        encode(checkpoint, writer).map_err(|source| OutputError::Write {
            path: path.to_path_buf(),
            source,
        })
    })?;
    Ok(())
}

/// Refuses what the format cannot store or what would not read back the same.
fn validate(path: &Path, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
    let invalid = |reason: String| CheckpointError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    let (width, height) = (checkpoint.width, checkpoint.height);
    if width == 0 || height == 0 {
        return Err(invalid(format!(
            "the image is {width}x{height}; both sides must be at least 1 pixel"
        )));
    }
    for (index, (key, value)) in checkpoint.header.iter().enumerate() {
        if key.is_empty() {
            return Err(invalid("a header key is empty".into()));
        }
        if key.contains('=') {
            return Err(invalid(format!("header key {key:?} contains '='")));
        }
        if key.contains(['\n', '\r']) || value.contains(['\n', '\r']) {
            return Err(invalid(format!("header entry {key:?} contains a newline")));
        }
        if checkpoint.header[..index].iter().any(|(k, _)| k == key) {
            return Err(invalid(format!(
                "header key {key:?} appears more than once"
            )));
        }
    }
    if u32::try_from(checkpoint.buffers.len()).is_err() {
        return Err(invalid("there are more than 2^32 buffers".into()));
    }
    let pixels = u64::from(width) * u64::from(height);
    for (index, (name, data)) in checkpoint.buffers.iter().enumerate() {
        if name.is_empty() || name.len() > MAX_BUFFER_NAME {
            return Err(invalid(format!(
                "buffer name {name:?} must be 1 to {MAX_BUFFER_NAME} bytes"
            )));
        }
        if checkpoint.buffers[..index].iter().any(|(n, _)| n == name) {
            return Err(invalid(format!("buffer {name:?} appears more than once")));
        }
        if data.len() as u64 != pixels {
            return Err(invalid(format!(
                "buffer {name:?} holds {} pixels but the image is {width}x{height} = {pixels}",
                data.len()
            )));
        }
    }
    Ok(())
}

/// The header block: one `key=value\n` line per entry.
fn header_text(header: &[(String, String)]) -> String {
    header
        .iter()
        .map(|(key, value)| format!("{key}={value}\n"))
        .collect()
}

/// Writes a validated checkpoint and its checksum in one buffered pass.
fn encode(checkpoint: &Checkpoint, out: &mut impl Write) -> io::Result<()> {
    let mut out = HashingWriter {
        inner: out,
        hash: Fnv1a::new(),
    };
    let header = header_text(&checkpoint.header);
    out.write_all(&MAGIC)?;
    out.write_all(&FORMAT_VERSION.to_le_bytes())?;
    out.write_all(&(header.len() as u64).to_le_bytes())?;
    out.write_all(header.as_bytes())?;
    out.write_all(&checkpoint.width.to_le_bytes())?;
    out.write_all(&checkpoint.height.to_le_bytes())?;
    // `validate` checked that the count fits in a u32.
    out.write_all(&(checkpoint.buffers.len() as u32).to_le_bytes())?;
    let mut bytes = Vec::with_capacity(CHUNK_PIXELS * PIXEL_BYTES);
    for (name, data) in &checkpoint.buffers {
        out.write_all(&(name.len() as u32).to_le_bytes())?;
        out.write_all(name.as_bytes())?;
        out.write_all(&(data.len() as u64).to_le_bytes())?;
        for chunk in data.chunks(CHUNK_PIXELS) {
            bytes.clear();
            for value in chunk.iter().flatten() {
                bytes.extend_from_slice(&value.to_le_bytes());
            }
            out.write_all(&bytes)?;
        }
    }
    let checksum = out.hash.finish();
    out.inner.write_all(&checksum.to_le_bytes())
}

/// Forwards writes and hashes what it forwards.
struct HashingWriter<'a, W: Write> {
    inner: &'a mut W,
    hash: Fnv1a,
}

impl<W: Write> Write for HashingWriter<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let written = self.inner.write(buf)?;
        self.hash.update(&buf[..written]);
        Ok(written)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Reads and verifies the checkpoint at `path`.
pub fn read_checkpoint(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let read_error = |source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(read_error)?;
    let len = file.metadata().map_err(read_error)?.len();
    decode(path, BufReader::new(file), len)
}

/// Parses a checkpoint of `len` bytes from `reader`.
fn decode(path: &Path, reader: impl Read, len: u64) -> Result<Checkpoint, CheckpointError> {
    let mut source = Source {
        path,
        reader,
        hash: Fnv1a::new(),
        offset: 0,
        len,
    };
    let corrupt = |reason: String| CheckpointError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };

    // A file too short for the magic number is truncated if what it has matches.
    let available = len.min(MAGIC.len() as u64) as usize;
    let mut magic = [0u8; MAGIC.len()];
    source.read_exact(&mut magic[..available], "the magic number")?;
    if magic[..available] != MAGIC[..available] {
        return Err(CheckpointError::NotACheckpoint {
            path: path.to_path_buf(),
        });
    }
    if available < MAGIC.len() {
        return Err(CheckpointError::Truncated {
            path: path.to_path_buf(),
            what: "the magic number".into(),
            offset: 0,
            needed: MAGIC.len() as u64,
            len,
        });
    }
    let version = source.u32("the format version")?;
    if version != FORMAT_VERSION {
        return Err(CheckpointError::UnsupportedVersion {
            path: path.to_path_buf(),
            version,
        });
    }

    let header_len = source.u64("the header length")?;
    let header_bytes = source.bytes(header_len, "the header")?;
    let header_text = String::from_utf8(header_bytes)
        .map_err(|_| corrupt("the header is not valid UTF-8".into()))?;
    let header = parse_header(&header_text).map_err(corrupt)?;

    let width = source.u32("the width")?;
    let height = source.u32("the height")?;
    if width == 0 || height == 0 {
        return Err(corrupt(format!("the image is {width}x{height}")));
    }
    let pixels = u64::from(width) * u64::from(height);
    let count = source.u32("the buffer count")?;
    // Each buffer takes at least its name, its pixel count and its pixels.
    let smallest_buffer = pixels
        .saturating_mul(PIXEL_BYTES as u64)
        .saturating_add(4 + 1 + 8);
    if u64::from(count).saturating_mul(smallest_buffer) > source.remaining() {
        return Err(source.truncated(
            format!("{count} buffers of {width}x{height} pixels"),
            u64::from(count).saturating_mul(smallest_buffer),
        ));
    }

    let mut buffers: Vec<(String, Vec<[f32; 4]>)> = Vec::new();
    for index in 0..count {
        let name_len = source.u32("a buffer name length")?;
        if name_len == 0 || name_len as usize > MAX_BUFFER_NAME {
            return Err(corrupt(format!(
                "buffer {index} has a name of {name_len} bytes (1 to {MAX_BUFFER_NAME} allowed)"
            )));
        }
        let name = String::from_utf8(source.bytes(u64::from(name_len), "a buffer name")?)
            .map_err(|_| corrupt(format!("the name of buffer {index} is not valid UTF-8")))?;
        if buffers.iter().any(|(n, _)| *n == name) {
            return Err(corrupt(format!("buffer {name:?} appears more than once")));
        }
        let stored = source.u64("a buffer's pixel count")?;
        if stored != pixels {
            return Err(corrupt(format!(
                "buffer {name:?} holds {stored} pixels but the image is {width}x{height} = {pixels}"
            )));
        }
        let data = source.pixels(pixels, &name)?;
        buffers.push((name, data));
    }

    let computed = source.hash.finish();
    let mut trailer = [0u8; 8];
    source.read_exact(&mut trailer, "the checksum")?;
    let stored = u64::from_le_bytes(trailer);
    if stored != computed {
        return Err(CheckpointError::ChecksumMismatch {
            path: path.to_path_buf(),
            stored,
            computed,
        });
    }
    if source.remaining() != 0 {
        return Err(corrupt(format!(
            "{} unexpected bytes follow the checksum",
            source.remaining()
        )));
    }
    Ok(Checkpoint {
        header,
        width,
        height,
        buffers,
    })
}

/// The entries of a header block; the error is the reason it is malformed.
fn parse_header(text: &str) -> Result<Vec<(String, String)>, String> {
    if text.is_empty() {
        return Ok(Vec::new());
    }
    let Some(body) = text.strip_suffix('\n') else {
        return Err("the header does not end with a newline".into());
    };
    let mut header: Vec<(String, String)> = Vec::new();
    for (number, line) in body.split('\n').enumerate() {
        let Some((key, value)) = line.split_once('=') else {
            return Err(format!("header line {} has no '='", number + 1));
        };
        if key.is_empty() || key.contains('\r') || value.contains('\r') {
            return Err(format!("header line {} is malformed", number + 1));
        }
        if header.iter().any(|(k, _)| k == key) {
            return Err(format!("header key {key:?} appears more than once"));
        }
        header.push((key.to_owned(), value.to_owned()));
    }
    Ok(header)
}

/// The file being decoded: hashes what it reads and checks lengths against what is left.
struct Source<'p, R: Read> {
    path: &'p Path,
    reader: R,
    hash: Fnv1a,
    offset: u64,
    len: u64,
}

impl<R: Read> Source<'_, R> {
    fn remaining(&self) -> u64 {
        self.len.saturating_sub(self.offset)
    }

    fn truncated(&self, what: String, needed: u64) -> CheckpointError {
        CheckpointError::Truncated {
            path: self.path.to_path_buf(),
            what,
            offset: self.offset,
            needed,
            len: self.len,
        }
    }

    fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), CheckpointError> {
        let needed = buf.len() as u64;
        if needed > self.remaining() {
            return Err(self.truncated(what.to_owned(), needed));
        }
        match self.reader.read_exact(buf) {
            Ok(()) => {}
            // The file shrank after its length was taken.
            Err(error) if error.kind() == io::ErrorKind::UnexpectedEof => {
                return Err(self.truncated(what.to_owned(), needed))
            }
            Err(source) => {
                return Err(CheckpointError::Read {
                    path: self.path.to_path_buf(),
                    source,
                })
            }
        }
        self.hash.update(buf);
        self.offset += needed;
        Ok(())
    }

    fn u32(&mut self, what: &str) -> Result<u32, CheckpointError> {
        let mut bytes = [0u8; 4];
        self.read_exact(&mut bytes, what)?;
        Ok(u32::from_le_bytes(bytes))
    }

    fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        let mut bytes = [0u8; 8];
        self.read_exact(&mut bytes, what)?;
        Ok(u64::from_le_bytes(bytes))
    }

    /// `count` bytes, after checking that the file holds them.
    fn bytes(&mut self, count: u64, what: &str) -> Result<Vec<u8>, CheckpointError> {
        if count > self.remaining() {
            return Err(self.truncated(what.to_owned(), count));
        }
        // Bounded by the file's length, checked just above.
        let mut bytes = vec![0u8; count as usize];
        self.read_exact(&mut bytes, what)?;
        Ok(bytes)
    }

    /// `count` pixels of buffer `name`, read and converted in chunks.
    fn pixels(&mut self, count: u64, name: &str) -> Result<Vec<[f32; 4]>, CheckpointError> {
        let what = format!("the pixels of buffer {name:?}");
        let needed = count.saturating_mul(PIXEL_BYTES as u64);
        if needed > self.remaining() {
            return Err(self.truncated(what, needed));
        }
        // Bounded by the file's length, checked just above.
        let count = count as usize;
        let mut pixels = Vec::with_capacity(count);
        let mut bytes = vec![0u8; CHUNK_PIXELS * PIXEL_BYTES];
        while pixels.len() < count {
            let chunk = (count - pixels.len()).min(CHUNK_PIXELS);
            let chunk_bytes = &mut bytes[..chunk * PIXEL_BYTES];
            self.read_exact(chunk_bytes, &what)?;
            pixels.extend(chunk_bytes.chunks_exact(PIXEL_BYTES).map(|pixel| {
                std::array::from_fn(|c| {
                    let at = c * 4;
                    f32::from_le_bytes([pixel[at], pixel[at + 1], pixel[at + 2], pixel[at + 3]])
                })
            }));
        }
        Ok(pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::harness::temp_dir as test_dir;

    /// A checkpoint whose buffers hold gradients and the awkward f32 values:
    /// -0, a subnormal, infinities and NaNs with payloads (quiet and signalling).
    fn sample(width: u32, height: u32, seed: u32) -> Checkpoint {
        let pixels = (width * height) as usize;
        let buffer = |b: u32| -> Vec<[f32; 4]> {
            let mut data: Vec<[f32; 4]> = (0..pixels)
                .map(|i| std::array::from_fn(|c| (i * 4 + c) as f32 * 0.1 + (b + seed) as f32))
                .collect();
            data[0] = [-0.0, f32::from_bits(1), f32::INFINITY, f32::NEG_INFINITY];
            data[1] = [
                f32::from_bits(0x7fc0_1234 + b),
                f32::from_bits(0x7f80_0001),
                f32::from_bits(0xffc0_0042),
                f32::MAX,
            ];
            data
        };
        Checkpoint {
            header: vec![
                ("bounce:version".into(), "0.1.0".into()),
                (
                    "scene".into(),
                    format!("{:016x}", fingerprint_bytes(b"scene")),
                ),
                ("settings".into(), "spp=64 seed=7 a=b=c".into()),
                ("note".into(), "λ ≈ 550 nm".into()),
                ("empty".into(), String::new()),
                ("samples".into(), seed.to_string()),
            ],
            width,
            height,
            buffers: vec![
                ("film".into(), buffer(0)),
                ("moments".into(), buffer(1)),
                ("albedo".into(), buffer(2)),
            ],
        }
    }

    fn bits(checkpoint: &Checkpoint) -> Vec<(String, Vec<[u32; 4]>)> {
        checkpoint
            .buffers
            .iter()
            .map(|(n, d)| (n.clone(), d.iter().map(|p| p.map(f32::to_bits)).collect()))
            .collect()
    }

    fn assert_same(a: &Checkpoint, b: &Checkpoint) {
        assert_eq!(a.header, b.header);
        assert_eq!((a.width, a.height), (b.width, b.height));
        assert_eq!(bits(a), bits(b));
    }

    fn encoded(checkpoint: &Checkpoint) -> Vec<u8> {
        let mut bytes = Vec::new();
        encode(checkpoint, &mut bytes).unwrap();
        bytes
    }

    /// Replaces the trailer with the checksum of the (patched) contents, so a test
    /// reaches the check it means to exercise rather than the checksum.
    fn reseal(bytes: &mut [u8]) {
        let body = bytes.len() - 8;
        let checksum = fingerprint_bytes(&bytes[..body]);
        bytes[body..].copy_from_slice(&checksum.to_le_bytes());
    }

    fn decode_bytes(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        decode(Path::new("mem.ckpt"), bytes, bytes.len() as u64)
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        // From the FNV reference test suite (64-bit FNV-1a).
        assert_eq!(fingerprint_bytes(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fingerprint_bytes(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fingerprint_bytes(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let dir = test_dir("round-trip");
        let path = dir.join("render.ckpt");
        let checkpoint = sample(7, 5, 3);
        write_checkpoint(&path, &checkpoint).unwrap();
        let read = read_checkpoint(&path).unwrap();
        assert_same(&read, &checkpoint);
        assert_eq!(read.get("settings"), Some("spp=64 seed=7 a=b=c"));
        assert_eq!(read.get("empty"), Some(""));
        assert_eq!(read.get("missing"), None);
        assert_eq!(read.buffer("moments").map(<[_]>::len), Some(35));
        assert!(read.buffer("normal").is_none());
        // The layout the file header documents: magic, version, header, then the
        // size fields, 3 buffers of 35 pixels and the trailer.
        let bytes = std::fs::read(&path).unwrap();
        let header = header_text(&checkpoint.header).len();
        let names = "film".len() + "moments".len() + "albedo".len();
        let expected = 12 + 4 + 8 + header + 12 + 3 * (4 + 8 + 35 * 16) + names + 8;
        assert_eq!(bytes.len(), expected);
        assert_eq!(&bytes[..12], b"BOUNCECKPT\0\0");
        assert_eq!(bytes[12..16], 1u32.to_le_bytes());

        // No header and no buffers is a valid (if useless) checkpoint too.
        let bare = Checkpoint {
            header: Vec::new(),
            width: 1,
            height: 1,
            buffers: Vec::new(),
        };
        write_checkpoint(&path, &bare).unwrap();
        assert_eq!(read_checkpoint(&path).unwrap(), bare);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn every_truncation_point_is_refused_as_truncated() {
        let bytes = encoded(&sample(3, 2, 1));
        for cut in 0..bytes.len() {
            match decode_bytes(&bytes[..cut]) {
                Err(CheckpointError::Truncated { .. }) => {}
                other => panic!("cut at {cut} of {}: {other:?}", bytes.len()),
            }
        }
        assert!(decode_bytes(&bytes).is_ok());
    }

    #[test]
    fn a_changed_byte_anywhere_is_refused() {
        let bytes = encoded(&sample(3, 2, 1));
        for position in 0..bytes.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut damaged = bytes.clone();
                damaged[position] ^= flip;
                assert!(
                    decode_bytes(&damaged).is_err(),
                    "byte {position} ^ {flip:#x} was accepted"
                );
            }
        }
        // A flip in the pixel data (past the header) reaches the checksum itself.
        let mut damaged = bytes.clone();
        let last_pixel_byte = bytes.len() - 9;
        damaged[last_pixel_byte] ^= 0x10;
        let message = decode_bytes(&damaged).unwrap_err().to_string();
        assert!(
            message.contains("mem.ckpt") && message.contains("checksum"),
            "{message}"
        );
    }

    #[test]
    fn foreign_and_inconsistent_files_are_refused_with_the_cause() {
        let message = decode_bytes(b"P6\n3 2\n255\nrest of an image")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("mem.ckpt") && message.contains("not a bounce checkpoint"),
            "{message}"
        );
        assert!(matches!(
            decode_bytes(b"BOUNCE"),
            Err(CheckpointError::Truncated { .. })
        ));

        let good = encoded(&sample(3, 2, 1));
        let mut future = good.clone();
        future[12..16].copy_from_slice(&2u32.to_le_bytes());
        reseal(&mut future);
        let message = decode_bytes(&future).unwrap_err().to_string();
        assert!(message.contains("version 2"), "{message}");

        // The film buffer's pixel count, 8 bytes before its data.
        let header = header_text(&sample(3, 2, 1).header).len();
        let count_at = 12 + 4 + 8 + header + 12 + 4 + "film".len();
        let mut short = good.clone();
        short[count_at..count_at + 8].copy_from_slice(&5u64.to_le_bytes());
        reseal(&mut short);
        let message = decode_bytes(&short).unwrap_err().to_string();
        assert!(
            message.contains("\"film\" holds 5 pixels") && message.contains("3x2 = 6"),
            "{message}"
        );

        // Absurd lengths are refused from the file size, before any allocation.
        let mut huge_header = good.clone();
        huge_header[16..24].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
        reseal(&mut huge_header);
        assert!(matches!(
            decode_bytes(&huge_header),
            Err(CheckpointError::Truncated { .. })
        ));
        let size_at = 12 + 4 + 8 + header;
        let mut huge_image = good.clone();
        huge_image[size_at..size_at + 8].copy_from_slice(&[0xff; 8]);
        reseal(&mut huge_image);
        let message = decode_bytes(&huge_image).unwrap_err().to_string();
        assert!(message.contains("4294967295x4294967295"), "{message}");

        let mut trailing = good.clone();
        trailing.extend_from_slice(b"junk");
        let message = decode_bytes(&trailing).unwrap_err().to_string();
        assert!(message.contains("4 unexpected bytes"), "{message}");
    }

    #[test]
    fn malformed_headers_are_refused() {
        assert_eq!(
            parse_header("a=1\nb=x=y\nc=\n").unwrap(),
            [("a", "1"), ("b", "x=y"), ("c", "")].map(|(k, v)| (k.to_owned(), v.to_owned()))
        );
        assert!(parse_header("").unwrap().is_empty());
        for bad in [
            "a=1",
            "a=1\n\n",
            "novalue\n",
            "=v\n",
            "a=1\na=2\n",
            "a=1\r\n",
        ] {
            assert!(parse_header(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn unstorable_checkpoints_are_refused_and_nothing_is_written() {
        let dir = test_dir("invalid");
        let path = dir.join("bad.ckpt");
        let base = sample(2, 2, 0);
        let mut cases: Vec<(Checkpoint, &str)> = Vec::new();
        let mut c = base.clone();
        c.width = 0;
        c.buffers.clear();
        cases.push((c, "0x2"));
        for (key, value, reason) in [
            ("", "v", "empty"),
            ("a=b", "v", "'='"),
            ("a\nb", "v", "newline"),
            ("k", "line\nbreak", "newline"),
            ("scene", "again", "more than once"),
        ] {
            let mut c = base.clone();
            c.header.push((key.into(), value.into()));
            cases.push((c, reason));
        }
        let mut c = base.clone();
        c.buffers.push(("film".into(), vec![[0.0; 4]; 4]));
        cases.push((c, "more than once"));
        let mut c = base.clone();
        c.buffers.push((String::new(), vec![[0.0; 4]; 4]));
        cases.push((c, "1 to 255 bytes"));
        let mut c = base.clone();
        c.buffers.push(("n".repeat(256), vec![[0.0; 4]; 4]));
        cases.push((c, "1 to 255 bytes"));
        let mut c = base.clone();
        c.buffers[1].1.pop();
        cases.push((c, "\"moments\" holds 3 pixels"));
        for (checkpoint, reason) in cases {
            let message = write_checkpoint(&path, &checkpoint)
                .unwrap_err()
                .to_string();
            assert!(
                message.contains("bad.ckpt") && message.contains(reason),
                "{message}"
            );
            assert!(!path.exists());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A writer that fails after `left` bytes, like a full disk or a dying process.
    struct FailAfter<'a, W: Write> {
        inner: &'a mut W,
        left: usize,
    }

    impl<W: Write> Write for FailAfter<'_, W> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.left == 0 {
                return Err(io::Error::other("simulated failure"));
            }
            let n = buf.len().min(self.left);
            self.left -= n;
            self.inner.write(&buf[..n])
        }

        fn flush(&mut self) -> io::Result<()> {
            self.inner.flush()
        }
    }

    #[test]
    fn a_write_failing_part_way_leaves_the_previous_checkpoint() {
        let dir = test_dir("fail");
        let path = dir.join("render.ckpt");
        let previous = sample(4, 4, 1);
        write_checkpoint(&path, &previous).unwrap();
        let next = sample(4, 4, 2);
        let total = encoded(&next).len();
        for left in [0, 10, total / 2, total - 1] {
            let result = atomic_write(&path, |writer| {
                let mut failing = FailAfter {
                    inner: writer,
                    left,
                };
                encode(&next, &mut failing).map_err(|source| OutputError::Write {
                    path: path.clone(),
                    source,
                })
            });
            assert!(result.is_err(), "failing after {left} bytes");
            assert_same(&read_checkpoint(&path).unwrap(), &previous);
        }
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["render.ckpt"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Where the killed child of the next test writes (set only for that child).
    const KILL_TARGET_VAR: &str = "BOUNCE_CHECKPOINT_KILL_TARGET";

    /// The checkpoint the child writes: big enough (64 MiB) that the write is
    /// still in progress when the parent sees its temporary file appear.
    fn kill_test_checkpoint() -> Checkpoint {
        let mut checkpoint = sample(1024, 1024, 9);
        checkpoint
            .buffers
            .push(("normal".into(), vec![[0.5; 4]; 1024 * 1024]));
        checkpoint
    }

    /// Run only as the child process of `a_killed_write_leaves_the_previous_checkpoint`.
    #[test]
    #[ignore = "runs as the child process of a_killed_write_leaves_the_previous_checkpoint"]
    fn kill_test_child_writer() {
        if let Some(target) = std::env::var_os(KILL_TARGET_VAR) {
            write_checkpoint(Path::new(&target), &kill_test_checkpoint()).unwrap();
        }
    }

    #[test]
    fn a_killed_write_leaves_the_previous_checkpoint() {
        let dir = test_dir("kill");
        let path = dir.join("render.ckpt");
        let previous = sample(8, 8, 1);
        write_checkpoint(&path, &previous).unwrap();

        // This test binary again, running only the child writer (test names omit the crate).
        let module = module_path!();
        let module = module.split_once("::").map_or(module, |(_, rest)| rest);
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                &format!("{module}::kill_test_child_writer"),
                "--exact",
                "--ignored",
                "--test-threads=1",
            ])
            .env(KILL_TARGET_VAR, &path)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let temp_files = || -> Vec<PathBuf> {
            std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "tmp"))
                .collect()
        };
        let started = std::time::Instant::now();
        // Wait until the child has begun writing data into its temporary file.
        while temp_files()
            .iter()
            .all(|t| std::fs::metadata(t).map_or(0, |m| m.len()) == 0)
        {
            if child.try_wait().unwrap().is_some() || started.elapsed().as_secs() > 60 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        child.kill().unwrap(); // SIGKILL on Unix: no destructor or cleanup runs.
        child.wait().unwrap();

        let read = read_checkpoint(&path).unwrap();
        let leftovers = temp_files();
        if leftovers.is_empty() {
            // The child finished before the kill: the new file must be complete.
            assert_same(&read, &kill_test_checkpoint());
        } else {
            // Killed mid-write: the old file is untouched beside the abandoned temp file.
            println!("killed mid-write after {:?}", started.elapsed());
            assert_same(&read, &previous);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
