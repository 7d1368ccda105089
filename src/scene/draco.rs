//! `KHR_draco_mesh_compression`: primitives whose triangles and attributes are stored as one
//! Draco bitstream, decoded by a pure-Rust Draco decoder (the `draco-core` crate) before any
//! accessor reads them.
//!
//! A compressed primitive's extension object names the buffer view holding the bitstream and,
//! for each attribute it compresses, the Draco attribute's unique id. The primitive's own
//! accessors keep their type, count and component type, but need no data. Each decoded
//! attribute, and the decoded triangle list, becomes a buffer, a buffer view and an accessor of
//! its own, written in the component type the original accessor declares, and the primitive is
//! pointed at them; the rest of the loader then reads them as it reads any accessor. The
//! original accessors are left as they were, for any other primitive that uses them.

use draco_core::{DataType, DecodeLimits, DecoderBuffer, Mesh, MeshDecoder, PointAttribute};
use gltf::json;
use gltf::json::accessor::{ComponentType, GenericComponentType, Type};
use gltf::json::validation::{Checked, USize64};

use super::budget::HostBudget;
use super::container;

pub(crate) const EXTENSION: &str = "KHR_draco_mesh_compression";

/// The extension object of one primitive, checked.
#[derive(Debug, PartialEq)]
struct Compressed {
    view: usize,
    /// glTF attribute name to Draco attribute unique id.
    attributes: Vec<(String, u32)>,
}

fn parse(object: &json::Value) -> Result<Compressed, String> {
    let view = object
        .get("bufferView")
        .ok_or("has no bufferView")?
        .as_u64()
        .and_then(|v| usize::try_from(v).ok())
        .ok_or("bufferView is not a non-negative integer")?;
    let map = object
        .get("attributes")
        .ok_or("has no attributes")?
        .as_object()
        .ok_or("attributes is not an object")?;
    let attributes = map
        .iter()
        .map(|(name, id)| {
            id.as_u64()
                .and_then(|id| u32::try_from(id).ok())
                .map(|id| (name.clone(), id))
                .ok_or_else(|| format!("attribute {name}'s id is not a 32-bit unsigned integer"))
        })
        .collect::<Result<_, _>>()?;
    Ok(Compressed { view, attributes })
}

/// Decodes a Draco mesh bitstream, allowing it at most `max_bytes` of attribute values, and
/// as many points and triangles as that allows (a point's position alone takes 12 bytes, a
/// triangle's indices 12), so that no count in the stream can ask for more than the budget.
fn decode_mesh(bytes: &[u8], max_bytes: u64) -> Result<Mesh, String> {
    let mut limits = DecodeLimits::default().with_max_decoded_bytes(max_bytes);
    limits.max_points = limits.max_points.min(max_bytes / 12);
    limits.max_faces = limits.max_faces.min(max_bytes / 12);
    let mut buffer = DecoderBuffer::new(bytes).with_limits(limits);
    let mut mesh = Mesh::new();
    MeshDecoder::new()
        .decode(&mut buffer, &mut mesh)
        .map_err(|e| format!("its Draco data does not decode ({e})"))?;
    Ok(mesh)
}

/// The largest value of an integer component type (what normalisation divides by).
fn integer_max(data: DataType) -> Option<f32> {
    match data {
        DataType::Int8 => Some(127.0),
        DataType::Uint8 => Some(255.0),
        DataType::Int16 => Some(32767.0),
        DataType::Uint16 => Some(65535.0),
        DataType::Int32 => Some(2147483647.0),
        DataType::Uint32 => Some(4294967295.0),
        _ => None,
    }
}

/// `values` as their meaning: normalised integers of a Draco attribute divided out (glTF 2.0
/// §3.11), everything else as it is.
fn meaning(attribute: &PointAttribute, mut values: Vec<f32>) -> Vec<f32> {
    if attribute.normalized() {
        if let Some(max) = integer_max(attribute.data_type()) {
            values.iter_mut().for_each(|v| *v = (*v / max).max(-1.0));
        }
    }
    values
}

/// A Draco attribute's values for an accessor of `component` type that is `normalized` or
/// not, and whether [`encode`] must scale them to normalised integers. Integers stored in
/// Draco go to an integer accessor as they are, whatever either side says of normalisation:
/// encoders (glTF-Transform among them) store a normalised `COLOR_0` or quantised `TEXCOORD_0`
/// as plain integers without Draco's normalised flag, and the accessor gives them meaning.
fn accessor_values(
    attribute: &PointAttribute,
    values: Vec<f32>,
    component: ComponentType,
    normalized: bool,
) -> (Vec<f32>, bool) {
    let stored_integers = integer_max(attribute.data_type()).is_some();
    match (stored_integers, component) {
        (true, ComponentType::F32) => (meaning(attribute, values), false),
        (true, _) => (values, false),
        (false, _) => (values, normalized),
    }
}

/// `values` encoded as components of `component`, little-endian, each element padded to
/// `stride` bytes; `scale` takes values in [0, 1] or [-1, 1] to normalised integers.
fn encode(
    values: &[f32],
    components: usize,
    component: ComponentType,
    scale: bool,
    stride: usize,
) -> Vec<u8> {
    let integer = |v: f32, min: f32, max: f32| -> f32 {
        let v = if scale { v * max } else { v };
        v.round().clamp(min, max)
    };
    let mut bytes = Vec::with_capacity(values.len() / components.max(1) * stride);
    for element in values.chunks_exact(components) {
        let start = bytes.len();
        for &v in element {
            match component {
                ComponentType::F32 => bytes.extend(v.to_le_bytes()),
                ComponentType::I8 => bytes.push(integer(v, -128.0, 127.0) as i8 as u8),
                ComponentType::U8 => bytes.push(integer(v, 0.0, 255.0) as u8),
                ComponentType::I16 => {
                    bytes.extend((integer(v, -32768.0, 32767.0) as i16).to_le_bytes())
                }
                ComponentType::U16 => bytes.extend((integer(v, 0.0, 65535.0) as u16).to_le_bytes()),
                ComponentType::U32 => {
                    bytes.extend((integer(v, 0.0, 4294967295.0) as u32).to_le_bytes())
                }
            }
        }
        bytes.resize(start + stride, 0);
    }
    bytes
}

/// What the decoded data of one primitive adds to the document.
struct Added {
    parts: Vec<Part>,
}

/// One decoded attribute, or the triangle list.
struct Part {
    /// The primitive's attribute it replaces; `None` for the indices.
    slot: Option<Slot>,
    /// The view's bytes and byteStride (vertex attributes only), and the accessor reading it.
    bytes: Vec<u8>,
    stride: Option<usize>,
    accessor: json::Accessor,
}

/// An attribute's key in a primitive's `attributes`.
type Slot = Checked<json::mesh::Semantic>;

impl Added {
    /// Appends a buffer, a view and an accessor per part; returns each part's slot with the
    /// index of its accessor.
    fn append(
        self,
        root: &mut json::Root,
        buffers: &mut Vec<Result<Vec<u8>, String>>,
    ) -> Vec<(Option<Slot>, json::Index<json::Accessor>)> {
        let mut indices = Vec::new();
        for Part {
            slot,
            bytes,
            stride,
            mut accessor,
        } in self.parts
        {
            let length = bytes.len() as u64;
            let buffer = container::append_buffer(root, buffers, bytes);
            let view = json::Index::new(root.buffer_views.len() as u32);
            root.buffer_views.push(json::buffer::View {
                buffer,
                byte_length: USize64(length),
                byte_offset: None,
                byte_stride: stride.map(json::buffer::Stride),
                name: None,
                target: None,
                extensions: None,
                extras: Default::default(),
            });
            accessor.buffer_view = Some(view);
            accessor.byte_offset = None;
            indices.push((slot, json::Index::new(root.accessors.len() as u32)));
            root.accessors.push(accessor);
        }
        indices
    }
}

/// The decoded `mesh` as accessors of the types the primitive's own accessors declare: one per
/// compressed attribute (in `c.attributes` order), then the triangle list's indices.
fn convert(
    root: &json::Root,
    primitive: &json::mesh::Primitive,
    c: &Compressed,
    mesh: &Mesh,
    budget: &HostBudget,
) -> Result<Added, String> {
    let points = mesh.num_points();
    let mut parts = Vec::new();
    for (name, id) in &c.attributes {
        let semantic = primitive.attributes.iter().find(|(s, _)| match s {
            Checked::Valid(s) => s.to_string() == *name,
            Checked::Invalid => false,
        });
        let Some((slot, accessor_index)) = semantic else {
            return Err(format!(
                "compresses attribute {name}, which the primitive does not have"
            ));
        };
        let index = accessor_index.value();
        let original = root
            .accessors
            .get(index)
            .ok_or_else(|| format!("{name}'s accessor {index} does not exist"))?;
        let (Checked::Valid(GenericComponentType(component)), Checked::Valid(kind)) =
            (original.component_type, original.type_)
        else {
            return Err(format!("{name}'s accessor {index} has an invalid type"));
        };
        if original.count.0 != points as u64 {
            return Err(format!(
                "{name}'s accessor {index} has count {}, but the Draco data decodes {points} points",
                original.count.0
            ));
        }
        let attribute = mesh
            .attribute_by_unique_id(*id)
            .ok_or_else(|| format!("{name}'s Draco attribute {id} is not in the data"))?;
        let components = kind.multiplicity();
        if usize::from(attribute.num_components()) != components {
            return Err(format!(
                "{name}'s Draco attribute {id} has {} components, but its accessor {index} \
                 has {components}",
                attribute.num_components()
            ));
        }
        let element = components * component.size();
        let stride = element.next_multiple_of(4);
        budget
            .charge((points * stride) as u64)
            .map_err(|why| format!("{name} decodes to {} bytes, which {why}", points * stride))?;
        let (values, scale) = accessor_values(
            attribute,
            attribute.read_f32s(points, components),
            component,
            original.normalized,
        );
        let bytes = encode(&values, components, component, scale, stride);
        let mut accessor = original.clone();
        accessor.sparse = None;
        parts.push(Part {
            slot: Some(slot.clone()),
            bytes,
            stride: (stride != element).then_some(stride),
            accessor,
        });
    }
    let faces = mesh.faces();
    if let Some(declared) = primitive.indices.as_ref() {
        let count = root.accessors.get(declared.value()).map(|a| a.count.0);
        if count != Some(faces.len() as u64 * 3) {
            return Err(format!(
                "its indices accessor {} has count {}, but the Draco data decodes {} triangles \
                 ({} indices)",
                declared.value(),
                count.map_or("none".into(), |c| c.to_string()),
                faces.len(),
                faces.len() * 3
            ));
        }
    }
    budget
        .charge(faces.len() as u64 * 12)
        .map_err(|why| format!("its triangles take {} bytes, which {why}", faces.len() * 12))?;
    let mut bytes = Vec::with_capacity(faces.len() * 12);
    for corner in faces.iter().flatten() {
        if corner.0 as usize >= points {
            return Err(format!(
                "a decoded triangle names point {}, past the {points} decoded",
                corner.0
            ));
        }
        bytes.extend(corner.0.to_le_bytes());
    }
    let indices = json::Accessor {
        buffer_view: None,
        byte_offset: None,
        count: USize64(faces.len() as u64 * 3),
        component_type: Checked::Valid(GenericComponentType(ComponentType::U32)),
        extensions: None,
        extras: Default::default(),
        type_: Checked::Valid(Type::Scalar),
        min: None,
        max: None,
        name: None,
        normalized: false,
        sparse: None,
    };
    parts.push(Part {
        slot: None,
        bytes,
        stride: None,
        accessor: indices,
    });
    Ok(Added { parts })
}

/// Decodes every Draco-compressed primitive of `root` into accessors of its own (their data
/// appended to `root.buffers` and `buffers`) and points the primitive at them, as a triangle
/// list. What the decoded data takes is charged to `budget` first. Errors name the primitive.
pub(crate) fn decompress(
    root: &mut json::Root,
    buffers: &mut Vec<Result<Vec<u8>, String>>,
    budget: &HostBudget,
) -> Result<(), (String, String)> {
    for m in 0..root.meshes.len() {
        for p in 0..root.meshes[m].primitives.len() {
            let primitive = &root.meshes[m].primitives[p];
            let Some(object) = primitive
                .extensions
                .as_ref()
                .and_then(|e| e.others.get(EXTENSION))
            else {
                continue;
            };
            let name = format!("mesh {m} primitive {p}");
            let fail = |cause: String| (name.clone(), format!("{EXTENSION}: {cause}"));
            let c = parse(object).map_err(fail)?;
            if let Checked::Valid(mode) = primitive.mode {
                use json::mesh::Mode;
                if !matches!(mode, Mode::Triangles | Mode::TriangleStrip) {
                    return Err(fail(format!(
                        "the primitive's mode is {mode:?}; Draco data is triangles"
                    )));
                }
            }
            let bytes = container::view_bytes(root, buffers, c.view).map_err(fail)?;
            let mesh = decode_mesh(bytes, budget.remaining()).map_err(fail)?;
            let added = convert(root, primitive, &c, &mesh, budget).map_err(fail)?;
            let new = added.append(root, buffers);
            let primitive = &mut root.meshes[m].primitives[p];
            for (slot, index) in new {
                match slot {
                    Some(slot) => {
                        primitive.attributes.insert(slot, index);
                    }
                    None => primitive.indices = Some(index),
                }
            }
            primitive.mode = Checked::Valid(json::mesh::Mode::Triangles);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn extension_objects_are_checked() {
        let good = json!({"bufferView": 3, "attributes": {"POSITION": 0, "NORMAL": 1}});
        let c = parse(&good).unwrap();
        assert_eq!(c.view, 3);
        assert_eq!(
            c.attributes,
            vec![("NORMAL".to_string(), 1), ("POSITION".to_string(), 0)]
        );
        for (object, expected) in [
            (json!({"attributes": {}}), "has no bufferView"),
            (
                json!({"bufferView": -1, "attributes": {}}),
                "bufferView is not",
            ),
            (json!({"bufferView": 0}), "has no attributes"),
            (json!({"bufferView": 0, "attributes": []}), "not an object"),
            (
                json!({"bufferView": 0, "attributes": {"POSITION": "a"}}),
                "POSITION's id is not",
            ),
        ] {
            let error = parse(&object).unwrap_err();
            assert!(error.contains(expected), "{error}");
        }
    }

    #[test]
    fn corrupt_data_is_an_error() {
        for bytes in [&b""[..], b"DRACO\x02\x02\x01\x01\x00\x00", &[0xff; 64]] {
            let error = decode_mesh(bytes, 1 << 20).unwrap_err();
            assert!(error.contains("does not decode"), "{error}");
        }
    }

    #[test]
    fn values_are_written_in_the_accessors_component_type() {
        // Normalised: scaled by the type's maximum and rounded; padded to 4-byte elements.
        let bytes = encode(&[0.0, 0.5, 1.0], 3, ComponentType::U8, true, 4);
        assert_eq!(bytes, [0, 128, 255, 0]);
        let bytes = encode(&[-1.0, 1.0], 2, ComponentType::I16, true, 4);
        assert_eq!(bytes, [0x01, 0x80, 0xff, 0x7f]);
        // Integers (joints) as they are; floats bit for bit.
        let bytes = encode(&[3.0, 70000.0], 2, ComponentType::U16, false, 4);
        assert_eq!(bytes, [3, 0, 0xff, 0xff]);
        let bytes = encode(&[0.1], 1, ComponentType::F32, false, 4);
        assert_eq!(bytes, 0.1f32.to_le_bytes());
    }
}
