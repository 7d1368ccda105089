//! Puts the attributes of a written single-part OpenEXR header into name order, so equal input gives equal bytes.
//!
//! The `exr` crate keeps custom attributes in a `HashMap` with a randomly seeded
//! hasher, so their order in the file changes from run to run. OpenEXR files are
//! valid with attributes in any order; the reference library (OpenEXR's `Header`,
//! a `std::map` keyed by name) writes them sorted by name, and so do we after the
//! fact. Reordering does not change the header's length, so the chunk offset table
//! that follows it stays correct.
//!
//! Layout (OpenEXR file layout, "Header"): magic number 20000630 and a 4-byte
//! version field, then attributes `name\0 type\0 size:i32le value[size]`, ended by
//! a single `\0`.

use std::io::{self, BufReader, Read, Seek, SeekFrom, Write};

/// The OpenEXR magic number, little endian.
const MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
/// Version-field flag of multi-part files, whose headers this module does not handle.
const MULTIPART_FLAG: u32 = 0x1000;
/// Attribute and type names are at most 255 bytes (with the long-names flag).
const MAX_NAME: usize = 255;

/// Rewrites the header of the OpenEXR file in `file` with its attributes sorted by name.
pub(super) fn sort_header_attributes<F: Read + Write + Seek>(file: &mut F) -> io::Result<()> {
    file.seek(SeekFrom::Start(0))?;
    let attributes = {
        let mut reader = BufReader::new(&mut *file);
        let mut prefix = [0u8; 8];
        reader.read_exact(&mut prefix)?;
        if prefix[..4] != MAGIC {
            return Err(invalid("not an OpenEXR file (bad magic number)"));
        }
        let version = u32::from_le_bytes([prefix[4], prefix[5], prefix[6], prefix[7]]);
        if version & MULTIPART_FLAG != 0 {
            return Err(invalid("multi-part OpenEXR headers are not reordered"));
        }
        read_attributes(&mut reader)?
    };
    let mut sorted = attributes;
    sorted.sort_by(|a, b| a.name.cmp(&b.name));
    file.seek(SeekFrom::Start(8))?;
    for attribute in &sorted {
        file.write_all(&attribute.bytes)?;
    }
    file.seek(SeekFrom::End(0))?;
    Ok(())
}

/// One attribute: its name, and its complete encoding (name, type, size, value).
struct RawAttribute {
    name: Vec<u8>,
    bytes: Vec<u8>,
}

fn read_attributes<R: Read>(reader: &mut R) -> io::Result<Vec<RawAttribute>> {
    let mut attributes = Vec::new();
    loop {
        let name = read_name(reader)?;
        if name.is_empty() {
            return Ok(attributes);
        }
        let kind = read_name(reader)?;
        let mut size = [0u8; 4];
        reader.read_exact(&mut size)?;
        let len = usize::try_from(i32::from_le_bytes(size))
            .map_err(|_| invalid("negative attribute size"))?;
        let mut bytes = Vec::with_capacity(name.len() + kind.len() + 6);
        bytes.extend_from_slice(&name);
        bytes.push(0);
        bytes.extend_from_slice(&kind);
        bytes.push(0);
        bytes.extend_from_slice(&size);
        // `take` grows the buffer as data arrives, so a damaged size cannot force a huge allocation.
        let read = reader.by_ref().take(len as u64).read_to_end(&mut bytes)?;
        if read != len {
            return Err(io::Error::from(io::ErrorKind::UnexpectedEof));
        }
        attributes.push(RawAttribute { name, bytes });
    }
}

/// A null-terminated name, without the terminator; empty at the end of the header.
fn read_name(reader: &mut impl Read) -> io::Result<Vec<u8>> {
    let mut name = Vec::new();
    loop {
        let mut byte = [0u8; 1];
        reader.read_exact(&mut byte)?;
        if byte[0] == 0 {
            return Ok(name);
        }
        if name.len() == MAX_NAME {
            return Err(invalid("attribute name longer than 255 bytes"));
        }
        name.push(byte[0]);
    }
}

fn invalid(message: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn attribute(name: &str, kind: &str, value: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(name.as_bytes());
        out.push(0);
        out.extend_from_slice(kind.as_bytes());
        out.push(0);
        out.extend_from_slice(&(value.len() as i32).to_le_bytes());
        out.extend_from_slice(value);
        out
    }

    #[test]
    fn sorts_attributes_and_keeps_everything_else() {
        let mut file = MAGIC.to_vec();
        file.extend_from_slice(&2u32.to_le_bytes());
        file.extend(attribute("zeta", "string", b"last"));
        file.extend(attribute("channels", "chlist", &[1, 2, 3]));
        file.extend(attribute("alpha", "string", b""));
        file.push(0);
        let tail = [9u8, 8, 7, 6, 5];
        file.extend_from_slice(&tail);

        let mut expected = MAGIC.to_vec();
        expected.extend_from_slice(&2u32.to_le_bytes());
        expected.extend(attribute("alpha", "string", b""));
        expected.extend(attribute("channels", "chlist", &[1, 2, 3]));
        expected.extend(attribute("zeta", "string", b"last"));
        expected.push(0);
        expected.extend_from_slice(&tail);

        let mut cursor = Cursor::new(file);
        sort_header_attributes(&mut cursor).unwrap();
        assert_eq!(cursor.into_inner(), expected);
    }

    #[test]
    fn refuses_damaged_headers_without_panicking() {
        let mut not_exr = Cursor::new(b"PNG\x89 and so on".to_vec());
        assert!(sort_header_attributes(&mut not_exr).is_err());

        let mut truncated = MAGIC.to_vec();
        truncated.extend_from_slice(&2u32.to_le_bytes());
        truncated.extend_from_slice(b"name\0string\0\x10\0\0\0abc");
        assert!(sort_header_attributes(&mut Cursor::new(truncated)).is_err());

        let mut negative = MAGIC.to_vec();
        negative.extend_from_slice(&2u32.to_le_bytes());
        negative.extend_from_slice(b"name\0string\0\xff\xff\xff\xff");
        assert!(sort_header_attributes(&mut Cursor::new(negative)).is_err());

        let mut multipart = MAGIC.to_vec();
        multipart.extend_from_slice(&(2 | MULTIPART_FLAG).to_le_bytes());
        assert!(sort_header_attributes(&mut Cursor::new(multipart)).is_err());
    }
}
