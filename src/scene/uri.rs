//! URI handling for glTF buffers: data URIs (base64) and relative file references (percent-decoded).
//!
//! glTF 2.0 §3.3 ("URIs"): a URI is either a data URI (RFC 2397) or a relative reference
//! (RFC 3986 §4.2) resolved against the glTF file; reserved characters are percent-encoded.

/// Where a buffer's bytes come from.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum UriTarget {
    /// Bytes embedded in the URI itself.
    Data(Vec<u8>),
    /// A path relative to the glTF file's directory (already percent-decoded).
    Relative(String),
}

/// Classifies and decodes `uri`; the error says what is wrong with it.
pub(crate) fn parse(uri: &str) -> Result<UriTarget, String> {
    if has_prefix_ignore_case(uri, "data:") {
        return decode_data_uri(uri).map(UriTarget::Data);
    }
    if let Some(scheme) = scheme(uri) {
        return Err(format!(
            "URI scheme '{scheme}:' is not supported (only relative paths and data URIs)"
        ));
    }
    // A query or fragment has no meaning for a local file (RFC 3986 §3.4, §3.5).
    let path = uri.split(['?', '#']).next().unwrap_or_default();
    if path.is_empty() {
        return Err("empty URI".to_string());
    }
    percent_decode(path).map(UriTarget::Relative)
}

fn has_prefix_ignore_case(s: &str, prefix: &str) -> bool {
    s.get(..prefix.len())
        .is_some_and(|head| head.eq_ignore_ascii_case(prefix))
}

/// The scheme of an absolute URI (RFC 3986 §3.1: ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":"),
/// or `None` for a relative reference.
fn scheme(uri: &str) -> Option<&str> {
    let (head, _) = uri.split_once(':')?;
    let mut chars = head.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic());
    let rest_ok = chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    (first_ok && rest_ok).then_some(head)
}

/// RFC 2397: `data:[<mediatype>][;base64],<data>`; without `;base64` the payload is
/// percent-encoded bytes.
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, String> {
    let Some((header, payload)) = uri.split_once(',') else {
        return Err("data URI has no ',' before its payload".to_string());
    };
    if header.to_ascii_lowercase().ends_with(";base64") {
        decode_base64(payload)
    } else {
        percent_decode_bytes(payload)
    }
}

/// Standard base64 (RFC 4648 §4), padding optional.
pub(crate) fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let trimmed = text.trim_end_matches('=');
    if text.len() - trimmed.len() > 2 {
        return Err("base64 payload has more than two '=' padding characters".to_string());
    }
    if trimmed.len() % 4 == 1 {
        return Err(format!(
            "base64 payload has {} symbols, which no byte string encodes to",
            trimmed.len()
        ));
    }
    let mut out = Vec::with_capacity(trimmed.len() / 4 * 3 + 2);
    let mut acc: u32 = 0;
    let mut bits = 0u32;
    for (position, symbol) in trimmed.bytes().enumerate() {
        let value = match symbol {
            b'A'..=b'Z' => symbol - b'A',
            b'a'..=b'z' => symbol - b'a' + 26,
            b'0'..=b'9' => symbol - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => {
                return Err(format!(
                    "base64 payload has an invalid character {:?} at position {position}",
                    char::from(symbol)
                ))
            }
        };
        acc = (acc << 6) | u32::from(value);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            // Truncation keeps the 8 bits just completed; the rest stay in `acc`.
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// RFC 3986 §2.1 percent-decoding; the result must be UTF-8 to become a path.
pub(crate) fn percent_decode(text: &str) -> Result<String, String> {
    let out = percent_decode_bytes(text)?;
    String::from_utf8(out).map_err(|_| format!("'{text}' does not decode to UTF-8"))
}

fn percent_decode_bytes(text: &str) -> Result<Vec<u8>, String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&byte) = bytes.get(i) {
        if byte == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(decoded) => out.push(decoded),
                None => return Err(format!("malformed percent escape at byte {i} of '{text}'")),
            }
            i += 3;
        } else {
            out.push(byte);
            i += 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_known_vectors() {
        // RFC 4648 §10 test vectors.
        for (plain, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(
                decode_base64(encoded).unwrap(),
                plain.as_bytes(),
                "{encoded}"
            );
        }
        assert_eq!(decode_base64("+/8=").unwrap(), [0xfb, 0xff]);
    }

    #[test]
    fn base64_rejects_garbage() {
        assert!(decode_base64("Zm9v!A==")
            .unwrap_err()
            .contains("invalid character"));
        assert!(decode_base64("Z").is_err());
        assert!(decode_base64("Zg===").is_err());
    }

    #[test]
    fn relative_uris_are_percent_decoded() {
        assert_eq!(
            parse("my%20model%2Fbits.bin").unwrap(),
            UriTarget::Relative("my model/bits.bin".into())
        );
        assert_eq!(
            parse("../a.bin?x=1").unwrap(),
            UriTarget::Relative("../a.bin".into())
        );
        assert!(parse("bad%2").is_err());
        assert!(parse("bad%zz").is_err());
        assert!(parse("%FF").unwrap_err().contains("UTF-8"));
    }

    #[test]
    fn data_and_foreign_schemes() {
        assert_eq!(
            parse("data:application/octet-stream;base64,Zm9v").unwrap(),
            UriTarget::Data(b"foo".to_vec())
        );
        assert_eq!(
            parse("data:application/gltf-buffer,a%00b").unwrap(),
            UriTarget::Data(vec![b'a', 0, b'b'])
        );
        assert!(parse("data:nocomma").is_err());
        assert!(parse("https://example.com/a.bin")
            .unwrap_err()
            .contains("https"));
        assert!(parse("").is_err());
    }
}
