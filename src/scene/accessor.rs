//! A bounds-checked glTF accessor reader: every byte it touches is checked against the
//! buffer view and the buffer first, so a malformed file gives an error, never a panic.
//!
//! Rules implemented from the glTF 2.0 specification: §3.6.2 (accessors, sparse accessors,
//! data alignment), §3.6.1 (buffer views, byteStride 4..=252, multiple of 4), §3.7.2.1
//! (allowed attribute and index types), §3.11 (normalised integer decoding), and
//! KHR_mesh_quantization (extra integer types for POSITION, NORMAL, TANGENT and TEXCOORD_n).

use super::budget::HostBudget;
use glam::{Mat4, Vec2, Vec3, Vec4};
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;

/// glTF 2.0 §3.6.1: bounds on `bufferView.byteStride`.
const MIN_STRIDE: u64 = 4;
const MAX_STRIDE: u64 = 252;
/// Elements of an accessor without a buffer view are materialised as zeros; this caps the
/// allocation a tiny file could otherwise request.
pub(crate) const MAX_VIEWLESS_COUNT: u64 = 1 << 24;

/// What an accessor is read for; decides the allowed types and layout rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    Position,
    Normal,
    Tangent,
    /// TEXCOORD_n; the set number only names it in errors.
    Texcoord(u8),
    Color,
    Indices,
    /// EXT_mesh_gpu_instancing's per-instance TRANSLATION, ROTATION and SCALE.
    InstanceTranslation,
    InstanceRotation,
    InstanceScale,
    /// JOINTS_n and WEIGHTS_n of a skinned primitive (glTF 2.0 §3.7.3.3).
    Joints(u8),
    Weights(u8),
    /// A skin's inverseBindMatrices (MAT4).
    InverseBindMatrices,
    /// A morph target's POSITION, NORMAL and TANGENT displacements (glTF 2.0 §3.7.2.2).
    TargetPosition,
    TargetNormal,
    TargetTangent,
    /// An animation sampler's input (key times) and its outputs by target path (§3.11).
    AnimationInput,
    AnimationVec3,
    AnimationRotation,
    AnimationWeights,
}

impl Role {
    fn name(self) -> &'static str {
        match self {
            Role::Position => "POSITION",
            Role::Normal => "NORMAL",
            Role::Tangent => "TANGENT",
            Role::Texcoord(0) => "TEXCOORD_0",
            Role::Texcoord(1) => "TEXCOORD_1",
            Role::Texcoord(_) => "TEXCOORD_n",
            Role::Color => "COLOR_0",
            Role::Indices => "indices",
            Role::InstanceTranslation => "TRANSLATION",
            Role::InstanceRotation => "ROTATION",
            Role::InstanceScale => "SCALE",
            Role::Joints(0) => "JOINTS_0",
            Role::Joints(1) => "JOINTS_1",
            Role::Joints(_) => "JOINTS_n",
            Role::Weights(0) => "WEIGHTS_0",
            Role::Weights(1) => "WEIGHTS_1",
            Role::Weights(_) => "WEIGHTS_n",
            Role::InverseBindMatrices => "inverseBindMatrices",
            Role::TargetPosition => "morph target POSITION",
            Role::TargetNormal => "morph target NORMAL",
            Role::TargetTangent => "morph target TANGENT",
            Role::AnimationInput => "animation sampler input",
            Role::AnimationVec3 => "translation or scale output",
            Role::AnimationRotation => "rotation output",
            Role::AnimationWeights => "weights output",
        }
    }

    /// The accessor types the role allows (glTF 2.0 §3.7.2.1).
    fn types(self) -> &'static [Type] {
        match self {
            Role::Position | Role::Normal => &[Type::Vec3],
            Role::InstanceTranslation | Role::InstanceScale => &[Type::Vec3],
            Role::Tangent | Role::InstanceRotation => &[Type::Vec4],
            Role::Texcoord(_) => &[Type::Vec2],
            Role::Color => &[Type::Vec3, Type::Vec4],
            Role::Indices | Role::AnimationInput | Role::AnimationWeights => &[Type::Scalar],
            Role::Joints(_) | Role::Weights(_) | Role::AnimationRotation => &[Type::Vec4],
            Role::InverseBindMatrices => &[Type::Mat4],
            Role::TargetPosition | Role::TargetNormal | Role::TargetTangent => &[Type::Vec3],
            Role::AnimationVec3 => &[Type::Vec3],
        }
    }

    /// Whether the core specification allows this component type.
    fn core_allows(self, component: ComponentType, normalized: bool) -> bool {
        use ComponentType::*;
        match self {
            Role::Indices => matches!(component, U8 | U16 | U32) && !normalized,
            Role::Position | Role::Normal | Role::Tangent => component == F32 && !normalized,
            // EXT_mesh_gpu_instancing: floats, and normalised signed integers for rotations.
            Role::InstanceTranslation | Role::InstanceScale => component == F32 && !normalized,
            Role::InstanceRotation => {
                component == F32 && !normalized || matches!(component, I8 | I16) && normalized
            }
            Role::Texcoord(_) | Role::Color | Role::Weights(_) => {
                component == F32 && !normalized || matches!(component, U8 | U16) && normalized
            }
            Role::Joints(_) => matches!(component, U8 | U16) && !normalized,
            Role::InverseBindMatrices
            | Role::TargetPosition
            | Role::TargetNormal
            | Role::TargetTangent
            | Role::AnimationInput
            | Role::AnimationVec3 => component == F32 && !normalized,
            Role::AnimationRotation | Role::AnimationWeights => {
                component == F32 && !normalized
                    || matches!(component, I8 | U8 | I16 | U16) && normalized
            }
        }
    }

    /// Whether KHR_mesh_quantization adds this component type.
    fn quantization_allows(self, component: ComponentType, normalized: bool) -> bool {
        use ComponentType::*;
        match self {
            Role::Indices | Role::Color | Role::InstanceRotation => false,
            Role::Joints(_) | Role::Weights(_) | Role::InverseBindMatrices => false,
            Role::AnimationInput | Role::AnimationVec3 => false,
            Role::AnimationRotation | Role::AnimationWeights => false,
            // Morph displacements: signed bytes and shorts, normalised or not for positions.
            Role::TargetPosition => matches!(component, I8 | I16),
            Role::TargetNormal | Role::TargetTangent => matches!(component, I8 | I16) && normalized,
            // EXT_mesh_gpu_instancing allows what KHR_mesh_quantization allows for POSITION.
            Role::InstanceTranslation | Role::InstanceScale => {
                matches!(component, I8 | U8 | I16 | U16)
            }
            Role::Position => matches!(component, I8 | U8 | I16 | U16),
            Role::Normal | Role::Tangent => matches!(component, I8 | I16) && normalized,
            // Signed types either way; unsigned ones unnormalised (normalised ones are core).
            Role::Texcoord(_) => matches!(component, I8 | I16 | U8 | U16),
        }
    }
}

/// An accessor that cannot be read, with the accessor's index and what it was read for.
#[derive(Debug, thiserror::Error)]
#[error("accessor {accessor} ({role}) {fault}")]
pub struct AccessorError {
    pub accessor: usize,
    pub role: &'static str,
    pub fault: AccessorFault,
}

/// The specific problem with an accessor.
#[derive(Debug, thiserror::Error)]
pub enum AccessorFault {
    #[error("does not exist")]
    Missing,
    #[error("has an invalid componentType or type")]
    InvalidEnum,
    #[error("has type {found}, expected {expected}")]
    WrongType {
        found: &'static str,
        expected: &'static str,
    },
    #[error("has componentType {found}{normalized}, which {role} cannot use{hint}", normalized = if *.normalized { " (normalized)" } else { "" })]
    WrongComponentType {
        found: &'static str,
        normalized: bool,
        role: &'static str,
        hint: &'static str,
    },
    #[error("has count 0 (glTF requires at least 1)")]
    Empty,
    #[error("has byteOffset {0} but no bufferView")]
    OffsetWithoutView(u64),
    #[error("has {count} elements without a buffer view, more than bounce materialises ({MAX_VIEWLESS_COUNT})")]
    TooLarge { count: u64 },
    #[error("{0}")]
    OverBudget(String),
    #[error("refers to buffer view {0}, which does not exist")]
    MissingView(usize),
    #[error("uses buffer view {view}, which refers to buffer {buffer}, which does not exist")]
    MissingBuffer { view: usize, buffer: usize },
    #[error("uses buffer {buffer}, which could not be loaded: {cause}")]
    BufferUnavailable { buffer: usize, cause: String },
    #[error("has {what} {offset}, not a multiple of its component size {align}")]
    Misaligned {
        what: &'static str,
        offset: u64,
        align: u64,
    },
    #[error("uses buffer view {view} with byteStride {stride}; it must be a multiple of 4 in {min}..={MAX_STRIDE}")]
    BadStride { view: usize, stride: u64, min: u64 },
    #[error("uses buffer view {view} with a byteStride, which only vertex attributes may have")]
    StrideNotAllowed { view: usize },
    #[error("reads bytes {start}..{end} but buffer view {view} has {length}")]
    PastView {
        start: u64,
        end: u64,
        view: usize,
        length: u64,
    },
    #[error("uses buffer view {view}, which covers bytes {start}..{end} but buffer {buffer} has {length}")]
    PastBuffer {
        view: usize,
        start: u64,
        end: u64,
        buffer: usize,
        length: u64,
    },
    #[error("sparse count {sparse} is not in 1..={count}")]
    SparseCount { sparse: u64, count: u64 },
    #[error("sparse index {index} at position {position} is not below the count {count}")]
    SparseIndexRange {
        index: u32,
        position: usize,
        count: u64,
    },
    #[error("sparse indices are not strictly increasing at position {position}")]
    SparseIndexOrder { position: usize },
    #[error("sparse {part}: {fault}")]
    Sparse {
        part: &'static str,
        fault: Box<AccessorFault>,
    },
}

/// Decodes one component from its little-endian bytes.
type Decode<T> = fn(&[u8]) -> T;

/// How one element is stored.
#[derive(Clone, Copy, Debug)]
struct Layout {
    component: ComponentType,
    normalized: bool,
    components: usize,
}

impl Layout {
    fn component_size(self) -> u64 {
        match self.component {
            ComponentType::I8 | ComponentType::U8 => 1,
            ComponentType::I16 | ComponentType::U16 => 2,
            ComponentType::U32 | ComponentType::F32 => 4,
        }
    }
    fn element_size(self) -> u64 {
        self.component_size() * self.components as u64
    }
}

fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}

fn kind_components(t: Type) -> usize {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

fn type_name(t: Type) -> &'static str {
    match t {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

/// Reads accessors of one document against its loaded buffers.
pub(crate) struct AccessorReader<'a> {
    root: &'a json::Root,
    buffers: &'a [Result<Vec<u8>, String>],
    /// Whether KHR_mesh_quantization is declared, allowing integer positions and normals.
    quantization: bool,
    /// What accessors without a buffer view (all zeros, so free in the file) may allocate.
    budget: Option<&'a HostBudget>,
}

impl<'a> AccessorReader<'a> {
    pub(crate) fn new(
        root: &'a json::Root,
        buffers: &'a [Result<Vec<u8>, String>],
        quantization: bool,
    ) -> Self {
        Self {
            root,
            buffers,
            quantization,
            budget: None,
        }
    }

    /// Charges the elements of accessors without a buffer view to `budget`.
    pub(crate) fn with_budget(self, budget: &'a HostBudget) -> Self {
        Self {
            budget: Some(budget),
            ..self
        }
    }

    /// Reads a POSITION or NORMAL accessor (VEC3).
    pub(crate) fn vec3(&self, index: usize, role: Role) -> Result<Vec<Vec3>, AccessorError> {
        let flat = self.read::<f32, 3>(index, role, decode_f32_fn)?;
        Ok(flat.into_iter().map(Vec3::from_array).collect())
    }

    /// Reads a TEXCOORD_n accessor (VEC2).
    pub(crate) fn vec2(&self, index: usize, role: Role) -> Result<Vec<Vec2>, AccessorError> {
        let flat = self.read::<f32, 2>(index, role, decode_f32_fn)?;
        Ok(flat.into_iter().map(Vec2::from_array).collect())
    }

    /// Reads a TANGENT accessor (VEC4: xyz direction, w handedness).
    pub(crate) fn vec4(&self, index: usize, role: Role) -> Result<Vec<Vec4>, AccessorError> {
        let flat = self.read::<f32, 4>(index, role, decode_f32_fn)?;
        Ok(flat.into_iter().map(Vec4::from_array).collect())
    }

    /// Reads a COLOR_0 accessor, VEC3 (alpha 1) or VEC4, as linear RGBA.
    pub(crate) fn color(&self, index: usize) -> Result<Vec<Vec4>, AccessorError> {
        let is_vec3 = self
            .root
            .accessors
            .get(index)
            .is_some_and(|a| a.type_ == Checked::Valid(Type::Vec3));
        if is_vec3 {
            let flat = self.read::<f32, 3>(index, Role::Color, decode_f32_fn)?;
            Ok(flat
                .into_iter()
                .map(|c| Vec3::from_array(c).extend(1.0))
                .collect())
        } else {
            self.vec4(index, Role::Color)
        }
    }

    /// Reads a SCALAR float accessor (animation key times and morph weights).
    pub(crate) fn scalars(&self, index: usize, role: Role) -> Result<Vec<f32>, AccessorError> {
        let flat = self.read::<f32, 1>(index, role, decode_f32_fn)?;
        Ok(flat.into_iter().map(|[x]| x).collect())
    }

    /// Reads a MAT4 float accessor (column-major, as glTF stores it).
    pub(crate) fn mat4(&self, index: usize, role: Role) -> Result<Vec<Mat4>, AccessorError> {
        let flat = self.read::<f32, 16>(index, role, decode_f32_fn)?;
        Ok(flat.iter().map(Mat4::from_cols_array).collect())
    }

    /// Reads a JOINTS_n accessor (VEC4 of UNSIGNED_BYTE/SHORT joint indices).
    pub(crate) fn joints(&self, index: usize, set: u8) -> Result<Vec<[u32; 4]>, AccessorError> {
        self.read::<u32, 4>(index, Role::Joints(set), decode_u32_fn)
    }

    /// Reads an index accessor (SCALAR of UNSIGNED_BYTE/SHORT/INT).
    pub(crate) fn indices(&self, index: usize) -> Result<Vec<u32>, AccessorError> {
        let flat = self.read::<u32, 1>(index, Role::Indices, decode_u32_fn)?;
        Ok(flat.into_iter().map(|[i]| i).collect())
    }

    fn read<T: Copy + Default, const N: usize>(
        &self,
        index: usize,
        role: Role,
        decoder: fn(Layout) -> Decode<T>,
    ) -> Result<Vec<[T; N]>, AccessorError> {
        self.read_faulty(index, role, decoder)
            .map_err(|fault| AccessorError {
                accessor: index,
                role: role.name(),
                fault,
            })
    }

    fn read_faulty<T: Copy + Default, const N: usize>(
        &self,
        index: usize,
        role: Role,
        decoder: fn(Layout) -> Decode<T>,
    ) -> Result<Vec<[T; N]>, AccessorFault> {
        let accessor = self
            .root
            .accessors
            .get(index)
            .ok_or(AccessorFault::Missing)?;
        let layout = self.layout(accessor, role, N)?;
        let count = accessor.count.0;
        if count == 0 {
            return Err(AccessorFault::Empty);
        }
        let decode = decoder(layout);
        let mut out = match accessor.buffer_view {
            Some(view) => {
                let offset = accessor.byte_offset.map_or(0, |o| o.0);
                let region = self.region(view.value(), offset, count, layout, role)?;
                gather::<T, N>(region.bytes, region.stride, count as usize, layout, decode)
            }
            None => {
                if let Some(offset) = accessor.byte_offset {
                    return Err(AccessorFault::OffsetWithoutView(offset.0));
                }
                if count > MAX_VIEWLESS_COUNT {
                    return Err(AccessorFault::TooLarge { count });
                }
                if let Some(budget) = self.budget {
                    let bytes = count * (N * std::mem::size_of::<T>()) as u64;
                    budget.charge(bytes).map_err(|why| {
                        AccessorFault::OverBudget(format!(
                            "has {count} elements without a buffer view, which {why}"
                        ))
                    })?;
                }
                // glTF 2.0 §3.6.2.3: without a buffer view the elements are zeros.
                vec![[T::default(); N]; count as usize]
            }
        };
        if let Some(sparse) = &accessor.sparse {
            self.apply_sparse(sparse, count, layout, decode, &mut out)?;
        }
        Ok(out)
    }

    /// Checks the accessor's declared types against what `role` allows (§3.7.2.1, KHR_mesh_quantization).
    fn layout(
        &self,
        accessor: &json::Accessor,
        role: Role,
        components: usize,
    ) -> Result<Layout, AccessorFault> {
        let (Checked::Valid(component), Checked::Valid(kind)) =
            (&accessor.component_type, &accessor.type_)
        else {
            return Err(AccessorFault::InvalidEnum);
        };
        let component = component.0;
        let allowed = role.types();
        if !allowed.contains(kind) || kind_components(*kind) != components {
            return Err(AccessorFault::WrongType {
                found: type_name(*kind),
                expected: match allowed {
                    [Type::Vec3, Type::Vec4] => "VEC3 or VEC4",
                    [one, ..] => type_name(*one),
                    [] => "none",
                },
            });
        }
        let normalized = accessor.normalized;
        let core_ok = role.core_allows(component, normalized);
        let quantized_ok = role.quantization_allows(component, normalized);
        if !(core_ok || (quantized_ok && self.quantization)) {
            let hint = if quantized_ok {
                " without KHR_mesh_quantization"
            } else {
                ""
            };
            return Err(AccessorFault::WrongComponentType {
                found: component_name(component),
                normalized,
                role: role.name(),
                hint,
            });
        }
        Ok(Layout {
            component,
            normalized,
            components,
        })
    }

    /// The bytes of `count` elements starting `offset` bytes into buffer view `view`,
    /// after every layout rule and bound is checked.
    fn region(
        &self,
        view_index: usize,
        offset: u64,
        count: u64,
        layout: Layout,
        role: Role,
    ) -> Result<Region<'a>, AccessorFault> {
        let view = self
            .root
            .buffer_views
            .get(view_index)
            .ok_or(AccessorFault::MissingView(view_index))?;
        let buffer_index = view.buffer.value();
        let buffer = self
            .buffers
            .get(buffer_index)
            .ok_or(AccessorFault::MissingBuffer {
                view: view_index,
                buffer: buffer_index,
            })?
            .as_ref()
            .map_err(|cause| AccessorFault::BufferUnavailable {
                buffer: buffer_index,
                cause: cause.clone(),
            })?;
        let view_offset = view.byte_offset.map_or(0, |o| o.0);
        let view_length = view.byte_length.0;
        let view_end = view_offset.saturating_add(view_length);
        if view_end > buffer.len() as u64 {
            return Err(AccessorFault::PastBuffer {
                view: view_index,
                start: view_offset,
                end: view_end,
                buffer: buffer_index,
                length: buffer.len() as u64,
            });
        }

        let align = layout.component_size();
        if offset % align != 0 {
            return Err(AccessorFault::Misaligned {
                what: "byteOffset",
                offset,
                align,
            });
        }
        let total = offset.saturating_add(view_offset);
        if total % align != 0 {
            return Err(AccessorFault::Misaligned {
                what: "byteOffset + bufferView.byteOffset",
                offset: total,
                align,
            });
        }

        let element = layout.element_size();
        let stride = match view.byte_stride.map(|s| s.0 as u64) {
            None => element,
            Some(_) if role == Role::Indices => {
                return Err(AccessorFault::StrideNotAllowed { view: view_index })
            }
            Some(stride) => {
                let min = element.max(MIN_STRIDE);
                if stride < min || stride > MAX_STRIDE || stride % 4 != 0 {
                    return Err(AccessorFault::BadStride {
                        view: view_index,
                        stride,
                        min,
                    });
                }
                stride
            }
        };

        let end = stride
            .saturating_mul(count - 1)
            .saturating_add(element)
            .saturating_add(offset);
        if end > view_length {
            return Err(AccessorFault::PastView {
                start: offset,
                end,
                view: view_index,
                length: view_length,
            });
        }
        // Both bounds were checked above, so the slice exists; `get` keeps that explicit.
        let bytes = buffer
            .get((total as usize)..(view_offset as usize + end as usize))
            .ok_or(AccessorFault::PastView {
                start: offset,
                end,
                view: view_index,
                length: view_length,
            })?;
        Ok(Region {
            bytes,
            stride: stride as usize,
        })
    }

    /// glTF 2.0 §3.6.2.3: sparse storage replaces `sparse.count` elements, whose strictly
    /// increasing indices and tightly packed values live in their own buffer views.
    fn apply_sparse<T: Copy + Default, const N: usize>(
        &self,
        sparse: &json::accessor::sparse::Sparse,
        count: u64,
        layout: Layout,
        decode: fn(&[u8]) -> T,
        out: &mut [[T; N]],
    ) -> Result<(), AccessorFault> {
        let n = sparse.count.0;
        if n == 0 || n > count {
            return Err(AccessorFault::SparseCount { sparse: n, count });
        }
        let within = |part: &'static str| {
            move |fault| AccessorFault::Sparse {
                part,
                fault: Box::new(fault),
            }
        };
        let Checked::Valid(index_type) = &sparse.indices.component_type else {
            return Err(within("indices")(AccessorFault::InvalidEnum));
        };
        let index_layout = Layout {
            component: index_type.0,
            normalized: false,
            components: 1,
        };
        if !matches!(
            index_layout.component,
            ComponentType::U8 | ComponentType::U16 | ComponentType::U32
        ) {
            return Err(within("indices")(AccessorFault::WrongComponentType {
                found: component_name(index_layout.component),
                normalized: false,
                role: "sparse indices",
                hint: "",
            }));
        }
        let indices = self
            .region(
                sparse.indices.buffer_view.value(),
                sparse.indices.byte_offset.0,
                n,
                index_layout,
                Role::Indices,
            )
            .map_err(within("indices"))?;
        let indices = gather::<u32, 1>(
            indices.bytes,
            indices.stride,
            n as usize,
            index_layout,
            decode_u32_fn(index_layout),
        );
        // Sparse values are tightly packed like index data: no byteStride.
        let values = self
            .region(
                sparse.values.buffer_view.value(),
                sparse.values.byte_offset.0,
                n,
                layout,
                Role::Indices,
            )
            .map_err(within("values"))?;
        let values = gather::<T, N>(values.bytes, values.stride, n as usize, layout, decode);

        let mut previous: Option<u32> = None;
        for (position, ([index], value)) in indices.into_iter().zip(values).enumerate() {
            if previous.is_some_and(|p| index <= p) {
                return Err(AccessorFault::SparseIndexOrder { position });
            }
            previous = Some(index);
            let slot = out
                .get_mut(index as usize)
                .ok_or(AccessorFault::SparseIndexRange {
                    index,
                    position,
                    count,
                })?;
            *slot = value;
        }
        Ok(())
    }
}

/// A checked byte range holding `count` elements `stride` bytes apart.
struct Region<'a> {
    bytes: &'a [u8],
    stride: usize,
}

/// Decodes `count` elements; `bytes` was sized by [`AccessorReader::region`] to hold them all,
/// so the `get` below never fails (a short region would yield zeros, not a panic).
fn gather<T: Copy + Default, const N: usize>(
    bytes: &[u8],
    stride: usize,
    count: usize,
    layout: Layout,
    decode: fn(&[u8]) -> T,
) -> Vec<[T; N]> {
    let size = layout.component_size() as usize;
    let element = size * N;
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let mut value = [T::default(); N];
        if let Some(bytes) = bytes.get(i * stride..i * stride + element) {
            for (slot, component) in value.iter_mut().zip(bytes.chunks_exact(size)) {
                *slot = decode(component);
            }
        }
        out.push(value);
    }
    out
}

fn le2(b: &[u8]) -> [u8; 2] {
    match *b {
        [x, y, ..] => [x, y],
        _ => [0; 2],
    }
}

fn le4(b: &[u8]) -> [u8; 4] {
    match *b {
        [x, y, z, w, ..] => [x, y, z, w],
        _ => [0; 4],
    }
}

/// The float decoder for a layout: glTF 2.0 §3.11 gives the normalised-integer equations
/// (signed: max(c / (2^(b-1) - 1), -1); unsigned: c / (2^b - 1)); unnormalised integers
/// (KHR_mesh_quantization) convert by value.
fn decode_f32_fn(layout: Layout) -> fn(&[u8]) -> f32 {
    use ComponentType::*;
    match (layout.component, layout.normalized) {
        (F32, _) => |b| f32::from_le_bytes(le4(b)),
        (I8, true) => |b| (f32::from(b.first().copied().unwrap_or(0) as i8) / 127.0).max(-1.0),
        (U8, true) => |b| f32::from(b.first().copied().unwrap_or(0)) / 255.0,
        (I16, true) => |b| (f32::from(i16::from_le_bytes(le2(b))) / 32767.0).max(-1.0),
        (U16, true) => |b| f32::from(u16::from_le_bytes(le2(b))) / 65535.0,
        (I8, false) => |b| f32::from(b.first().copied().unwrap_or(0) as i8),
        (U8, false) => |b| f32::from(b.first().copied().unwrap_or(0)),
        (I16, false) => |b| f32::from(i16::from_le_bytes(le2(b))),
        (U16, false) => |b| f32::from(u16::from_le_bytes(le2(b))),
        // Not reachable through `layout()`, which rejects UNSIGNED_INT for float data.
        (U32, _) => |b| u32::from_le_bytes(le4(b)) as f32,
    }
}

/// The unsigned integer decoder for index data.
fn decode_u32_fn(layout: Layout) -> fn(&[u8]) -> u32 {
    match layout.component {
        ComponentType::U8 | ComponentType::I8 => |b| u32::from(b.first().copied().unwrap_or(0)),
        ComponentType::U16 | ComponentType::I16 => |b| u32::from(u16::from_le_bytes(le2(b))),
        ComponentType::U32 | ComponentType::F32 => |b| u32::from_le_bytes(le4(b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A document with one buffer holding `bytes` and the given views and accessors.
    fn doc(
        views: &str,
        accessors: &str,
        bytes: &[u8],
    ) -> (json::Root, Vec<Result<Vec<u8>, String>>) {
        let text = format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{}}}],
                "bufferViews":{views},"accessors":{accessors}}}"#,
            bytes.len()
        );
        (
            json::deserialize::from_str(&text).unwrap(),
            vec![Ok(bytes.to_vec())],
        )
    }

    fn fault(r: Result<impl std::fmt::Debug, AccessorError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn normalized_integers_decode_by_the_spec_equations() {
        // i8 -128 clamps to -1, 127 gives 1; i16 -32767 gives -1; u16 65535 gives 1.
        let mut bytes = vec![0x80u8, 0x7f, 0x00, 0x00];
        bytes.extend([0x01u8, 0x80, 0xff, 0x7f, 0x00, 0x00, 0x00, 0x00]);
        bytes.extend([0xffu8, 0xff, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00]);
        let (root, buffers) = doc(
            r#"[{"buffer":0,"byteOffset":0,"byteLength":4},
                {"buffer":0,"byteOffset":4,"byteLength":8},
                {"buffer":0,"byteOffset":12,"byteLength":8}]"#,
            r#"[{"bufferView":0,"componentType":5120,"normalized":true,"count":1,"type":"VEC3"},
                {"bufferView":1,"componentType":5122,"normalized":true,"count":1,"type":"VEC3"},
                {"bufferView":2,"componentType":5123,"normalized":true,"count":1,"type":"VEC3"},
                {"bufferView":2,"componentType":5123,"count":1,"type":"VEC3"}]"#,
            &bytes,
        );
        let r = AccessorReader::new(&root, &buffers, true);
        assert_eq!(
            r.vec3(0, Role::Normal).unwrap(),
            [Vec3::new(-1.0, 1.0, 0.0)]
        );
        assert_eq!(
            r.vec3(1, Role::Normal).unwrap(),
            [Vec3::new(-1.0, 1.0, 0.0)]
        );
        assert_eq!(
            r.vec3(2, Role::Position).unwrap(),
            [Vec3::new(1.0, 0.0, 32768.0 / 65535.0)]
        );
        // Unnormalised quantized positions convert by value.
        assert_eq!(
            r.vec3(3, Role::Position).unwrap(),
            [Vec3::new(65535.0, 0.0, 32768.0)]
        );
        // Normals must be normalised signed integers.
        assert!(fault(r.vec3(3, Role::Normal)).contains("NORMAL cannot use"));
        let strict = AccessorReader::new(&root, &buffers, false);
        assert!(fault(strict.vec3(2, Role::Position)).contains("without KHR_mesh_quantization"));
    }

    #[test]
    fn texcoords_colours_and_tangents_in_every_allowed_encoding() {
        // u8 (255, 0), u16 (65535, 0), i8 (-127, 127), i16 (32767, -32767), then floats.
        let mut bytes = vec![255u8, 0, 0, 0];
        bytes.extend([0xffu8, 0xff, 0x00, 0x00]);
        bytes.extend([0x81u8, 0x7f, 0x00, 0x00]);
        bytes.extend([0xffu8, 0x7f, 0x01, 0x80]);
        bytes.extend(
            [0.25f32, 0.5, 0.75, 1.0]
                .iter()
                .flat_map(|f| f.to_le_bytes()),
        );
        let (root, buffers) = doc(
            r#"[{"buffer":0,"byteOffset":0,"byteLength":4},
                {"buffer":0,"byteOffset":4,"byteLength":4},
                {"buffer":0,"byteOffset":8,"byteLength":4},
                {"buffer":0,"byteOffset":12,"byteLength":4},
                {"buffer":0,"byteOffset":16,"byteLength":16}]"#,
            r#"[{"bufferView":0,"componentType":5121,"normalized":true,"count":1,"type":"VEC2"},
                {"bufferView":1,"componentType":5123,"normalized":true,"count":1,"type":"VEC2"},
                {"bufferView":2,"componentType":5120,"normalized":true,"count":1,"type":"VEC2"},
                {"bufferView":3,"componentType":5122,"normalized":true,"count":1,"type":"VEC2"},
                {"bufferView":2,"componentType":5120,"count":1,"type":"VEC2"},
                {"bufferView":4,"componentType":5126,"count":1,"type":"VEC4"},
                {"bufferView":4,"componentType":5126,"count":1,"type":"VEC3"},
                {"bufferView":3,"componentType":5123,"normalized":true,"count":1,"type":"VEC2"},
                {"bufferView":0,"componentType":5121,"normalized":true,"count":1,"type":"VEC4"},
                {"bufferView":3,"componentType":5122,"normalized":true,"count":1,"type":"VEC4"},
                {"bufferView":4,"componentType":5126,"count":1,"type":"VEC2"}]"#,
            &bytes,
        );
        let r = AccessorReader::new(&root, &buffers, true);
        let uv = |i| r.vec2(i, Role::Texcoord(0)).map(|v| v[0]);
        // Core: normalised unsigned bytes and shorts.
        assert_eq!(uv(0).unwrap(), Vec2::new(1.0, 0.0));
        assert_eq!(uv(1).unwrap(), Vec2::new(1.0, 0.0));
        // KHR_mesh_quantization: signed normalised, and unnormalised integers by value.
        assert_eq!(uv(2).unwrap(), Vec2::new(-1.0, 1.0));
        assert_eq!(uv(3).unwrap(), Vec2::new(1.0, -1.0));
        assert_eq!(uv(4).unwrap(), Vec2::new(-127.0, 127.0));
        let strict = AccessorReader::new(&root, &buffers, false);
        assert!(fault(strict.vec2(2, Role::Texcoord(1)))
            .contains("TEXCOORD_1) has componentType BYTE (normalized), which TEXCOORD_1 cannot use without KHR_mesh_quantization"));
        // Colours: VEC4 floats, VEC3 floats (alpha 1), normalised u8 VEC4.
        assert_eq!(r.color(5).unwrap(), [Vec4::new(0.25, 0.5, 0.75, 1.0)]);
        assert_eq!(r.color(6).unwrap(), [Vec4::new(0.25, 0.5, 0.75, 1.0)]);
        assert!(fault(r.color(7)).contains("type VEC2, expected VEC3 or VEC4"));
        assert!(fault(r.color(2)).contains("type VEC2"));
        // Tangents: VEC4 float, or normalised i16 with KHR_mesh_quantization (not u8).
        assert_eq!(
            r.vec4(5, Role::Tangent).unwrap(),
            [Vec4::new(0.25, 0.5, 0.75, 1.0)]
        );
        assert!(fault(r.vec4(8, Role::Tangent)).contains("which TANGENT cannot use"));
        assert!(
            r.vec4(9, Role::Tangent).is_err(),
            "4 bytes cannot hold an i16 VEC4"
        );
        assert!(fault(r.vec4(10, Role::Tangent)).contains("type VEC2, expected VEC4"));
    }

    #[test]
    fn strides_offsets_and_bounds() {
        let bytes = vec![0u8; 64];
        let (root, buffers) = doc(
            r#"[{"buffer":0,"byteLength":64,"byteStride":8},
                {"buffer":0,"byteLength":64,"byteStride":14},
                {"buffer":0,"byteLength":64,"byteStride":16},
                {"buffer":0,"byteOffset":60,"byteLength":8}]"#,
            r#"[{"bufferView":0,"componentType":5126,"count":2,"type":"VEC3"},
                {"bufferView":1,"componentType":5126,"count":2,"type":"VEC3"},
                {"bufferView":2,"componentType":5126,"count":4,"type":"VEC3","byteOffset":2},
                {"bufferView":2,"componentType":5126,"count":4,"type":"VEC3","byteOffset":4},
                {"bufferView":2,"componentType":5126,"count":4,"type":"VEC3","byteOffset":8},
                {"bufferView":2,"componentType":5125,"count":4,"type":"SCALAR"},
                {"bufferView":3,"componentType":5121,"count":1,"type":"SCALAR"},
                {"componentType":5126,"count":2,"type":"VEC3","byteOffset":4},
                {"componentType":5126,"count":2,"type":"VEC3"},
                {"bufferView":9,"componentType":5126,"count":2,"type":"VEC3"},
                {"bufferView":2,"componentType":5126,"count":0,"type":"VEC3"},
                {"bufferView":2,"componentType":5126,"count":1,"type":"VEC2"}]"#,
            &bytes,
        );
        let r = AccessorReader::new(&root, &buffers, false);
        // A stride below the 12-byte element, or not a multiple of 4.
        assert!(fault(r.vec3(0, Role::Position)).contains("byteStride 8"));
        assert!(fault(r.vec3(1, Role::Position)).contains("byteStride 14"));
        assert!(fault(r.vec3(2, Role::Position)).contains("not a multiple of its component size 4"));
        // Stride 16, offset 4: the last element ends at 4 + 3*16 + 12 = 64, exactly the view.
        assert_eq!(r.vec3(3, Role::Position).unwrap().len(), 4);
        assert!(
            fault(r.vec3(4, Role::Position)).contains("reads bytes 8..68 but buffer view 2 has 64")
        );
        assert!(fault(r.indices(5)).contains("only vertex attributes may have"));
        assert!(fault(r.indices(6)).contains("covers bytes 60..68 but buffer 0 has 64"));
        assert!(fault(r.vec3(7, Role::Position)).contains("byteOffset 4 but no bufferView"));
        // Without a buffer view the elements are zeros.
        assert_eq!(r.vec3(8, Role::Position).unwrap(), [Vec3::ZERO; 2]);
        assert!(fault(r.vec3(9, Role::Position)).contains("buffer view 9, which does not exist"));
        assert!(fault(r.vec3(10, Role::Position)).contains("count 0"));
        assert!(fault(r.vec3(11, Role::Position)).contains("type VEC2, expected VEC3"));
        assert!(fault(r.vec3(12, Role::Position)).contains("accessor 12 (POSITION) does not exist"));
    }

    #[test]
    fn sparse_indices_must_increase_and_stay_in_range() {
        // Sparse indices (u8) at 0..4, values (VEC3 float) at 4..28.
        let mut bytes = vec![2u8, 1, 0, 0];
        bytes.extend(
            [7.0f32, 7.0, 7.0, 9.0, 9.0, 9.0]
                .iter()
                .flat_map(|f| f.to_le_bytes()),
        );
        let sparse = |indices_offset: u32, count: u32| {
            format!(
                r#"{{"componentType":5126,"count":3,"type":"VEC3","sparse":{{"count":{count},
                    "indices":{{"bufferView":0,"byteOffset":{indices_offset},"componentType":5121}},
                    "values":{{"bufferView":1}}}}}}"#
            )
        };
        let accessors = format!(
            "[{},{},{},{}]",
            sparse(1, 2),
            sparse(0, 2),
            sparse(0, 1),
            sparse(0, 4)
        );
        let (root, buffers) = doc(
            r#"[{"buffer":0,"byteLength":4},{"buffer":0,"byteOffset":4,"byteLength":24}]"#,
            &accessors,
            &bytes,
        );
        let r = AccessorReader::new(&root, &buffers, false);
        // Indices [1, 0]: not increasing.
        assert!(fault(r.vec3(0, Role::Position)).contains("not strictly increasing at position 1"));
        // Indices [2, 1]: also not increasing.
        assert!(fault(r.vec3(1, Role::Position)).contains("not strictly increasing"));
        // Index [2] alone: element 2 replaced, the rest zeros.
        assert_eq!(
            r.vec3(2, Role::Position).unwrap(),
            [Vec3::ZERO, Vec3::ZERO, Vec3::splat(7.0)]
        );
        assert!(fault(r.vec3(3, Role::Position)).contains("sparse count 4 is not in 1..=3"));
    }

    #[test]
    fn sparse_index_beyond_count_is_refused() {
        let mut bytes = vec![5u8, 0, 0, 0];
        bytes.extend([1.0f32; 3].iter().flat_map(|f| f.to_le_bytes()));
        let (root, buffers) = doc(
            r#"[{"buffer":0,"byteLength":4},{"buffer":0,"byteOffset":4,"byteLength":12}]"#,
            r#"[{"componentType":5126,"count":3,"type":"VEC3","sparse":{"count":1,
                "indices":{"bufferView":0,"componentType":5121},"values":{"bufferView":1}}}]"#,
            &bytes,
        );
        let r = AccessorReader::new(&root, &buffers, false);
        assert!(fault(r.vec3(0, Role::Position))
            .contains("sparse index 5 at position 0 is not below the count 3"));
    }

    #[test]
    fn unavailable_buffer_is_reported_when_read() {
        let (root, _) = doc(
            r#"[{"buffer":0,"byteLength":12}]"#,
            r#"[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}]"#,
            &[0; 12],
        );
        let buffers = vec![Err("cannot read 'gone.bin'".to_string())];
        let r = AccessorReader::new(&root, &buffers, false);
        assert!(fault(r.vec3(0, Role::Position))
            .contains("buffer 0, which could not be loaded: cannot read 'gone.bin'"));
    }
}
