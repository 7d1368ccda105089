//! Writes a textured test scene: a square in the z = 0 plane, corners (±1, ±1), facing a
//! camera on the +z axis at distance 3 (yfov 0.5, so it fills the view), with affine UV sets,
//! optional COLOR_0 and one textured material; the image is stored as an external file, in a
//! buffer view or as a data URI, encoded as PNG or JPEG.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use bounce::harness::gltf_doc::{base64, write_value, Container, Doc, UNSIGNED_SHORT};
use serde_json::{json, Value};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    External,
    BufferView,
    DataUri,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Png,
    Jpeg,
}

/// An RGBA8 image, rows from the top.
#[derive(Clone, Debug)]
pub struct Texels {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
}

impl Texels {
    /// A checkerboard-like pattern where every texel differs: distinct r by column, g by row.
    pub fn distinct(width: u32, height: u32) -> Texels {
        let mut texels = Vec::new();
        for y in 0..height {
            for x in 0..width {
                let r = (40 + 200 * x / width.max(1)) as u8;
                let g = (30 + 210 * y / height.max(1)) as u8;
                let b = if (x + y) % 2 == 0 { 230 } else { 20 };
                texels.push([r, g, b, 255 - (x * 7 + y * 3) as u8 % 64]);
            }
        }
        Texels {
            width,
            height,
            texels,
        }
    }

    pub fn encode(&self, encoding: Encoding) -> Vec<u8> {
        let raw: Vec<u8> = self.texels.iter().flatten().copied().collect();
        let image = image::RgbaImage::from_raw(self.width, self.height, raw).unwrap();
        let mut out = Cursor::new(Vec::new());
        match encoding {
            Encoding::Png => image.write_to(&mut out, image::ImageFormat::Png).unwrap(),
            // JPEG has no alpha channel.
            Encoding::Jpeg => image::DynamicImage::ImageRgba8(image)
                .to_rgb8()
                .write_to(&mut out, image::ImageFormat::Jpeg)
                .unwrap(),
        }
        out.into_inner()
    }

    /// What a decoder makes of `bytes` (JPEG is lossy: the reference is its decoded image).
    pub fn decode(bytes: &[u8]) -> Texels {
        let image = image::load_from_memory(bytes).unwrap().to_rgba8();
        Texels {
            width: image.width(),
            height: image.height(),
            texels: image.pixels().map(|p| p.0).collect(),
        }
    }
}

/// A textured square. UVs and colours are given at corners (-1,-1), (1,-1), (-1,1); the
/// fourth corner completes the parallelogram, so both are affine over the square.
#[derive(Clone, Debug)]
pub struct Plane {
    pub image: Texels,
    pub encoding: Encoding,
    pub storage: Storage,
    /// The glTF sampler object.
    pub sampler: Value,
    pub uv0: [[f32; 2]; 3],
    pub uv1: Option<[[f32; 2]; 3]>,
    pub colors: Option<[[u8; 4]; 3]>,
    /// TANGENT, the same at every corner.
    pub tangent: Option<[f32; 4]>,
    /// Members merged into the square's node (e.g. a scale).
    pub node: Value,
    /// Members merged into the baseColorTexture info (texCoord, extensions).
    pub texture_info: Value,
    pub base_color_factor: [f32; 4],
    /// Members merged into the material (other textures, extensions).
    pub material: Value,
    pub extensions_used: Vec<&'static str>,
    pub extensions_required: Vec<&'static str>,
}

impl Plane {
    pub fn new(image: Texels) -> Plane {
        Plane {
            image,
            encoding: Encoding::Png,
            storage: Storage::External,
            sampler: json!({}),
            uv0: [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]],
            uv1: None,
            colors: None,
            tangent: None,
            node: json!({}),
            texture_info: json!({}),
            base_color_factor: [1.0; 4],
            material: json!({}),
            extensions_used: Vec::new(),
            extensions_required: Vec::new(),
        }
    }

    /// An attribute given at three corners, at point (x, y) of the square.
    fn affine<const N: usize>(corners: [[f64; N]; 3], x: f64, y: f64) -> [f64; N] {
        let (s, t) = ((x + 1.0) / 2.0, (y + 1.0) / 2.0);
        std::array::from_fn(|i| {
            corners[0][i]
                + (corners[1][i] - corners[0][i]) * s
                + (corners[2][i] - corners[0][i]) * t
        })
    }

    /// The UV set `set` at (x, y).
    pub fn uv_at(&self, set: u32, x: f64, y: f64) -> [f64; 2] {
        let corners = if set == 1 {
            self.uv1.unwrap()
        } else {
            self.uv0
        };
        Self::affine(corners.map(|c| c.map(f64::from)), x, y)
    }

    /// COLOR_0 at (x, y), linear RGBA (white without colours).
    pub fn color_at(&self, x: f64, y: f64) -> [f64; 4] {
        match self.colors {
            Some(c) => Self::affine(c.map(|c| c.map(|v| f64::from(v) / 255.0)), x, y),
            None => [1.0; 4],
        }
    }

    fn fourth<T: Copy, const N: usize>(c: [[T; N]; 3], add: fn(T, T, T) -> T) -> [[T; N]; 4] {
        [
            c[0],
            c[1],
            std::array::from_fn(|i| add(c[1][i], c[2][i], c[0][i])),
            c[2],
        ]
    }

    /// Writes `name`.gltf (and its files) into `dir`; returns its path.
    pub fn write(&self, dir: &Path, name: &str) -> PathBuf {
        let mut doc = Doc::default();
        let mut attributes = serde_json::Map::new();
        let corners = [
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
        ];
        attributes.insert("POSITION".into(), json!(doc.floats(&corners, true)));
        attributes.insert(
            "NORMAL".into(),
            json!(doc.floats(&[[0.0, 0.0, 1.0]; 4], false)),
        );
        let sets = [Some(self.uv0), self.uv1];
        for (set, uv) in sets.iter().enumerate() {
            let Some(uv) = uv else { continue };
            let uv = Self::fourth(*uv, |b, c, a| b + c - a);
            attributes.insert(format!("TEXCOORD_{set}"), json!(doc.floats(&uv, false)));
        }
        if let Some(colors) = self.colors {
            // The caller keeps the fourth corner in range; intermediate sums may wrap.
            let c = Self::fourth(colors, |b, c, a| b.wrapping_add(c).wrapping_sub(a));
            attributes.insert("COLOR_0".into(), json!(doc.unorm8(&c)));
        }
        if let Some(t) = self.tangent {
            attributes.insert("TANGENT".into(), json!(doc.floats(&[t; 4], false)));
        }
        let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);

        let encoded = self.image.encode(self.encoding);
        let (mime, extension) = match self.encoding {
            Encoding::Png => ("image/png", "png"),
            Encoding::Jpeg => ("image/jpeg", "jpg"),
        };
        let image = match self.storage {
            Storage::External => {
                let file = format!("{name} texture.{extension}");
                std::fs::write(dir.join(&file), &encoded).unwrap();
                json!({"uri": file.replace(' ', "%20")})
            }
            Storage::BufferView => {
                json!({"bufferView": doc.view(&encoded, None), "mimeType": mime})
            }
            Storage::DataUri => json!({"uri": format!("data:{mime};base64,{}", base64(&encoded))}),
        };

        let mut info = json!({"index": 0});
        merge(&mut info, &self.texture_info);
        let mut material = json!({
            "pbrMetallicRoughness": {"baseColorFactor": self.base_color_factor,
                                     "baseColorTexture": info}
        });
        merge(&mut material, &self.material);
        let mut node = json!({"mesh": 0});
        merge(&mut node, &self.node);
        let rest = json!({
            "extensionsUsed": self.extensions_used,
            "extensionsRequired": self.extensions_required,
            "scene": 0,
            "scenes": [{"nodes": [0, 1]}],
            "nodes": [node, {"camera": 0, "translation": [0.0, 0.0, 3.0]}],
            "cameras": [{"type": "perspective",
                         "perspective": {"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.01}}],
            "meshes": [{"primitives": [{"attributes": attributes, "indices": indices, "material": 0}]}],
            "materials": [material],
            "textures": [{"source": 0, "sampler": 0}],
            "samplers": [self.sampler],
            "images": [image]
        });
        write_value(dir, name, &doc, &rest, Container::ExternalBin)
    }
}

/// Adds the members of `extra` to the object `target` (recursively for objects).
pub fn merge(target: &mut Value, extra: &Value) {
    if let (Some(t), Some(e)) = (target.as_object_mut(), extra.as_object()) {
        for (k, v) in e {
            match t.get_mut(k) {
                Some(existing) if existing.is_object() && v.is_object() => merge(existing, v),
                _ => {
                    t.insert(k.clone(), v.clone());
                }
            }
        }
    }
}
