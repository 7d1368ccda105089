//! Reading extension objects from their JSON: typed fields with defaults, and errors that name
//! the property path ("KHR_materials_ior.ior is not a number").

use glam::Vec3;
use gltf::json::Value;

/// A texture info object as bounce reads it, from core JSON or an extension.
#[derive(Clone, Debug)]
pub(crate) struct RawTextureInfo {
    pub index: usize,
    pub tex_coord: usize,
    /// normalTexture.scale (1 where the object has none).
    pub scale: f32,
    /// The KHR_texture_transform object, if the texture info has one.
    pub transform: Option<Value>,
}

impl RawTextureInfo {
    /// The KHR_texture_transform object among a core texture info's extension objects.
    pub(crate) fn transform_of(others: Option<&serde_json::Map<String, Value>>) -> Option<Value> {
        others.and_then(|o| o.get("KHR_texture_transform")).cloned()
    }
}

/// The members of one JSON object and its path, for errors.
pub(crate) struct Fields<'a> {
    object: &'a serde_json::Map<String, Value>,
    path: String,
}

impl<'a> Fields<'a> {
    /// `value` as an object; `path` names it in errors.
    pub(crate) fn of(value: &'a Value, path: &str) -> Result<Fields<'a>, String> {
        match value.as_object() {
            Some(object) => Ok(Fields {
                object,
                path: path.to_string(),
            }),
            None => Err(format!("{path} is not a JSON object")),
        }
    }

    fn member(&self, key: &str) -> String {
        format!("{}.{key}", self.path)
    }

    /// A finite number, or `default` when absent.
    pub(crate) fn number(&self, key: &str, default: f32) -> Result<f32, String> {
        match self.object.get(key) {
            None => Ok(default),
            Some(value) => finite(value, &self.member(key)),
        }
    }

    /// A non-negative integer, or `None` when absent.
    pub(crate) fn index(&self, key: &str) -> Result<Option<usize>, String> {
        match self.object.get(key) {
            None => Ok(None),
            Some(value) => value
                .as_u64()
                .and_then(|v| usize::try_from(v).ok())
                .map(Some)
                .ok_or_else(|| format!("{} is not a non-negative integer", self.member(key))),
        }
    }

    fn array<const N: usize>(&self, key: &str, default: [f32; N]) -> Result<[f32; N], String> {
        let Some(value) = self.object.get(key) else {
            return Ok(default);
        };
        let path = self.member(key);
        let items = value
            .as_array()
            .filter(|items| items.len() == N)
            .ok_or_else(|| format!("{path} is not an array of {N} numbers"))?;
        let mut out = [0.0; N];
        for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
            *slot = finite(item, &format!("{path}[{i}]"))?;
        }
        Ok(out)
    }

    pub(crate) fn vec2(&self, key: &str, default: [f32; 2]) -> Result<[f32; 2], String> {
        self.array(key, default)
    }

    pub(crate) fn vec3(&self, key: &str, default: Vec3) -> Result<Vec3, String> {
        self.array(key, default.to_array()).map(Vec3::from_array)
    }

    /// A texture info object (`index`, `texCoord`, `scale`, `extensions`), if present.
    pub(crate) fn texture(&self, key: &str) -> Result<Option<RawTextureInfo>, String> {
        let Some(value) = self.object.get(key) else {
            return Ok(None);
        };
        let fields = Fields::of(value, &self.member(key))?;
        let index = fields
            .index("index")?
            .ok_or_else(|| format!("{} has no index", fields.path))?;
        let transform = match fields.object.get("extensions") {
            Some(extensions) => Fields::of(extensions, &fields.member("extensions"))?
                .object
                .get("KHR_texture_transform")
                .cloned(),
            None => None,
        };
        Ok(Some(RawTextureInfo {
            index,
            tex_coord: fields.index("texCoord")?.unwrap_or(0),
            scale: fields.number("scale", 1.0)?,
            transform,
        }))
    }

    /// The path of this object followed by `key`, for messages.
    pub(crate) fn path_of(&self, key: &str) -> String {
        self.member(key)
    }
}

fn finite(value: &Value, path: &str) -> Result<f32, String> {
    let number = value
        .as_f64()
        .ok_or_else(|| format!("{path} is not a number"))?;
    // Narrowed to f32 as the renderer stores it; a value beyond f32 range is not finite.
    let narrowed = number as f32;
    if narrowed.is_finite() {
        Ok(narrowed)
    } else {
        Err(format!("{path} ({number:e}) is not finite"))
    }
}
