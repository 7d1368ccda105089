//! Writes small glTF files for tests: binary data, buffer views and accessors, wrapped as a
//! .gltf with a data URI, a .gltf with an external .bin, or a .glb.

use std::path::{Path, PathBuf};

use glam::Vec3;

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
}

/// How the document and its binary data are stored.
#[derive(Clone, Copy, Debug)]
pub enum Container {
    DataUri,
    ExternalBin,
    Glb,
}

/// A fresh, empty directory for one test.
/// The error and its causes, outermost first (what `{:#}` and the CLI print, joined).
pub fn chain(error: &dyn std::error::Error) -> Vec<String> {
    let mut texts = vec![error.to_string()];
    let mut cause = error.source();
    while let Some(c) = cause {
        texts.push(c.to_string());
        cause = c.source();
    }
    texts
}

/// The one-line message of an error with its causes, as the CLI prints it.
pub fn message(error: &dyn std::error::Error) -> String {
    chain(error).join(": ")
}

pub use crate::harness::temp_dir;

pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write test file");
    path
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

/// A unit cube centred on the origin: 24 vertices (4 per face, with the face normal) and
/// 12 counter-clockwise triangles seen from outside.
pub fn cube() -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    // (normal, u, v) with u × v = normal, so (v1 - v0) × (v2 - v0) points outwards.
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ];
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut indices = Vec::new();
    for (n, u, v) in faces {
        let base = positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            positions.push(0.5 * (n + su * u + sv * v));
            normals.push(n);
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (positions, normals, indices)
}

/// A document holding the cube with normals and indices of `component` (or none);
/// returns the primitive's JSON attributes+indices members.
pub fn cube_doc(doc: &mut Doc, component: Option<u32>) -> String {
    let (positions, normals, indices) = cube();
    let (positions, normals) = match component {
        Some(_) => (positions, normals),
        None => (
            indices.iter().map(|&i| positions[i as usize]).collect(),
            indices.iter().map(|&i| normals[i as usize]).collect(),
        ),
    };
    let p = doc.vec3(&positions);
    let n = doc.vec3(&normals);
    let indices = match component {
        Some(c) => format!(r#","indices":{}"#, doc.indices(&indices, c)),
        None => String::new(),
    };
    format!(r#""attributes":{{"POSITION":{p},"NORMAL":{n}}}{indices}"#)
}
