//! The two packets of the tev image viewer's TCP protocol that bounce sends: create an image
//! with named channels, and update a rectangle of it.
//!
//! A packet is its total length in bytes (u32, counting these four bytes), a type byte, and
//! the fields: booleans as one byte, strings NUL-terminated, integers and floats
//! little-endian. An update carries, per channel, the offset of its first value and the
//! stride between pixels in a block of `f32`s, so interleaved RGB goes as it is.

/// Packet type: create an image (replacing one of that name).
pub const CREATE_IMAGE: u8 = 4;
/// Packet type: update a rectangle, with per-channel offsets and strides.
pub const UPDATE_IMAGE_V3: u8 = 6;

/// A packet being written; [`Packet::finish`] fills in its length.
struct Packet(Vec<u8>);

impl Packet {
    fn new(kind: u8, capacity: usize) -> Packet {
        let mut bytes = Vec::with_capacity(capacity + 5);
        bytes.extend_from_slice(&[0; 4]);
        bytes.push(kind);
        Packet(bytes)
    }
    fn bool(mut self, v: bool) -> Packet {
        self.0.push(u8::from(v));
        self
    }
    fn string(mut self, s: &str) -> Packet {
        // A NUL would end the string early; names come from file names and never hold one.
        self.0.extend(s.bytes().filter(|b| *b != 0));
        self.0.push(0);
        self
    }
    fn i32(mut self, v: i32) -> Packet {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn i64(mut self, v: i64) -> Packet {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn finish(mut self) -> Vec<u8> {
        let length = u32::try_from(self.0.len()).expect("packets are split below 4 GiB");
        self.0[..4].copy_from_slice(&length.to_le_bytes());
        self.0
    }
}

/// Creates image `name` of `width`×`height` pixels with `channels`, and shows it.
pub fn create_image(name: &str, width: u32, height: u32, channels: &[&str]) -> Vec<u8> {
    let mut packet = Packet::new(CREATE_IMAGE, 64)
        .bool(true)
        .string(name)
        .i32(width as i32)
        .i32(height as i32)
        .i32(channels.len() as i32);
    for channel in channels {
        packet = packet.string(channel);
    }
    packet.finish()
}

/// Updates the rectangle at (`x`, `y`) of `width`×`height` pixels of image `name`:
/// `values` holds the pixels in row order, each with one value per channel in `channels`.
pub fn update_image(
    name: &str,
    channels: &[&str],
    (x, y): (u32, u32),
    (width, height): (u32, u32),
    values: &[f32],
) -> Vec<u8> {
    let n = channels.len();
    assert_eq!(values.len(), width as usize * height as usize * n);
    let mut packet = Packet::new(UPDATE_IMAGE_V3, 64 + values.len() * 4)
        .bool(false)
        .string(name)
        .i32(n as i32);
    for channel in channels {
        packet = packet.string(channel);
    }
    packet = packet
        .i32(x as i32)
        .i32(y as i32)
        .i32(width as i32)
        .i32(height as i32);
    for c in 0..n {
        packet = packet.i64(c as i64);
    }
    for _ in 0..n {
        packet = packet.i64(n as i64);
    }
    for v in values {
        packet.0.extend_from_slice(&v.to_le_bytes());
    }
    packet.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_create_packet_is_laid_out_as_tev_reads_it() {
        let bytes = create_image("a", 3, 2, &["R", "G"]);
        let mut expect = vec![0u8; 4];
        expect.extend([CREATE_IMAGE, 1, b'a', 0]);
        expect.extend(3i32.to_le_bytes());
        expect.extend(2i32.to_le_bytes());
        expect.extend(2i32.to_le_bytes());
        expect.extend([b'R', 0, b'G', 0]);
        let length = (expect.len() as u32).to_le_bytes();
        expect[..4].copy_from_slice(&length);
        assert_eq!(bytes, expect);
    }

    #[test]
    fn an_update_packet_carries_interleaved_values_with_offsets_and_strides() {
        let values = [1.0f32, 2.0, 3.0, 4.0];
        let bytes = update_image("img", &["R", "G"], (5, 6), (2, 1), &values);
        let mut expect = vec![0u8; 4];
        expect.extend([UPDATE_IMAGE_V3, 0]);
        expect.extend(b"img\0");
        expect.extend(2i32.to_le_bytes());
        expect.extend(b"R\0G\0");
        for v in [5i32, 6, 2, 1] {
            expect.extend(v.to_le_bytes());
        }
        for v in [0i64, 1, 2, 2] {
            expect.extend(v.to_le_bytes());
        }
        for v in values {
            expect.extend(v.to_le_bytes());
        }
        let length = (expect.len() as u32).to_le_bytes();
        expect[..4].copy_from_slice(&length);
        assert_eq!(bytes, expect);
    }
}
