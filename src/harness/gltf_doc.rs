//! Writes small glTF files for tests, the loader's unit tests and the suite alike: binary data
//! with its buffer views and typed accessors, and the document around it, stored as a .gltf
//! with a data URI, a .gltf with an external .bin, or a .glb.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::{json, Value};

pub const UNSIGNED_BYTE: u32 = 5121;
pub const UNSIGNED_SHORT: u32 = 5123;
pub const UNSIGNED_INT: u32 = 5125;
pub const FLOAT: u32 = 5126;

/// The binary payload and the JSON arrays that describe it.
#[derive(Default)]
pub struct Doc {
    pub bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Doc {
    /// Appends `bytes` (4-byte aligned) as a new buffer view; returns its index.
    pub fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let stride = stride.map_or(String::new(), |s| format!(r#","byteStride":{s}"#));
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}{stride}}}"#,
            bytes.len()
        ));
        self.views.len() - 1
    }

    /// Adds an accessor given as raw JSON; returns its index.
    pub fn accessor(&mut self, json: String) -> usize {
        self.accessors.push(json);
        self.accessors.len() - 1
    }

    /// A tightly packed FLOAT VEC3 accessor.
    pub fn vec3(&mut self, data: &[Vec3]) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, None);
        self.accessor(format!(
            r#"{{"bufferView":{view},"componentType":{FLOAT},"count":{},"type":"VEC3"}}"#,
            data.len()
        ))
    }

    /// A SCALAR index accessor of the given component type.
    pub fn indices(&mut self, data: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            UNSIGNED_BYTE => data.iter().map(|&i| i as u8).collect(),
            UNSIGNED_SHORT => data
                .iter()
                .flat_map(|&i| (i as u16).to_le_bytes())
                .collect(),
            _ => data.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes, None);
        self.accessor(format!(
            r#"{{"bufferView":{view},"componentType":{component},"count":{},"type":"SCALAR"}}"#,
            data.len()
        ))
    }

    /// A tightly packed FLOAT accessor of N components per element (SCALAR, VEC2, VEC3 or
    /// VEC4); with `bounds`, its per-component min and max (glTF requires them on POSITION).
    pub fn floats<const N: usize>(&mut self, data: &[[f32; N]], bounds: bool) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let view = self.view(&bytes, None);
        let mut accessor = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len(),
            "type": element_type(N),
        });
        if bounds {
            let fold = |pick: fn(f32, f32) -> f32, start: f32| -> Vec<f32> {
                (0..N)
                    .map(|i| data.iter().map(|v| v[i]).fold(start, pick))
                    .collect()
            };
            accessor["min"] = json!(fold(f32::min, f32::INFINITY));
            accessor["max"] = json!(fold(f32::max, f32::NEG_INFINITY));
        }
        self.accessor(accessor.to_string())
    }

    /// A normalized UNSIGNED_BYTE accessor of N components per element (colours).
    pub fn unorm8<const N: usize>(&mut self, data: &[[u8; N]]) -> usize {
        let bytes: Vec<u8> = data.iter().flatten().copied().collect();
        let view = self.view(&bytes, None);
        self.accessor(
            json!({
                "bufferView": view,
                "componentType": UNSIGNED_BYTE,
                "normalized": true,
                "count": data.len(),
                "type": element_type(N),
            })
            .to_string(),
        )
    }

    /// The whole document; `rest` holds the other top-level members (meshes, nodes, scenes...).
    pub fn json(&self, buffer_uri: Option<&str>, rest: &str) -> String {
        let uri = buffer_uri.map_or(String::new(), |u| format!(r#","uri":"{u}""#));
        let rest = if rest.is_empty() {
            String::new()
        } else {
            format!(",{rest}")
        };
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{}{uri}}}],"bufferViews":[{}],"accessors":[{}]{rest}}}"#,
            self.bin.len(),
            self.views.join(","),
            self.accessors.join(",")
        )
    }

    /// [`Doc::json`] as a JSON value, with the members of the object `rest` added.
    pub fn document(&self, buffer_uri: Option<&str>, rest: &Value) -> Value {
        let mut document: Value =
            serde_json::from_str(&self.json(buffer_uri, "")).expect("the document is JSON");
        if let (Some(target), Some(members)) = (document.as_object_mut(), rest.as_object()) {
            target.extend(members.clone());
        }
        document
    }
}

/// The glTF accessor type of N components.
fn element_type(n: usize) -> &'static str {
    match n {
        1 => "SCALAR",
        2 => "VEC2",
        3 => "VEC3",
        4 => "VEC4",
        _ => panic!("no glTF accessor type has {n} components"),
    }
}

/// How the document and its binary data are stored.
#[derive(Clone, Copy, Debug)]
pub enum Container {
    DataUri,
    ExternalBin,
    Glb,
}

pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write test file");
    path
}

/// [`write`] with the other top-level members given as a JSON object.
pub fn write_value(
    dir: &Path,
    name: &str,
    doc: &Doc,
    rest: &Value,
    container: Container,
) -> PathBuf {
    let members = rest.to_string();
    let inner = members
        .strip_prefix('{')
        .and_then(|m| m.strip_suffix('}'))
        .expect("`rest` is a JSON object");
    write(dir, name, doc, inner, container)
}

/// Writes `doc` with the top-level members `rest` into `dir` as `name` (+ extension).
pub fn write(dir: &Path, name: &str, doc: &Doc, rest: &str, container: Container) -> PathBuf {
    match container {
        Container::DataUri => {
            let uri = format!("data:application/octet-stream;base64,{}", base64(&doc.bin));
            write_file(
                dir,
                &format!("{name}.gltf"),
                doc.json(Some(&uri), rest).as_bytes(),
            )
        }
        Container::ExternalBin => {
            // A space in the name checks that the URI is percent-decoded.
            write_file(dir, &format!("{name} data.bin"), &doc.bin);
            let uri = format!("{name}%20data.bin");
            write_file(
                dir,
                &format!("{name}.gltf"),
                doc.json(Some(&uri), rest).as_bytes(),
            )
        }
        Container::Glb => write_file(
            dir,
            &format!("{name}.glb"),
            &glb(&doc.json(None, rest), &doc.bin),
        ),
    }
}

/// glTF 2.0 §4.4: header, JSON chunk padded with spaces, BIN chunk padded with zeros.
pub fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut json = json.as_bytes().to_vec();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Standard base64 with padding (RFC 4648 §4).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
