//! glTF 2.0 import into a flat, world-space scene: triangles and their vertex attributes,
//! materials, textures, mesh instances, cameras, punctual lights; posed by an animation,
//! skinned and morphed where the file says so.
//!
//! The scene is plain `Vec`s of plain values with `u32` indices, ready to upload as storage
//! buffers. Pure CPU: this module knows glTF, not Vulkan.

mod accessor;
mod animation;
mod attributes;
mod budget;
mod camera;
mod container;
mod deform;
mod document;
mod draco;
mod environment_map;
mod error;
mod instancing;
mod light;
mod load;
mod material;
mod meshopt;
mod primitive;
mod tangents;
pub mod texture;
mod transform;
mod uri;
pub mod variants;

#[cfg(test)]
mod tests;

use glam::{Mat4, Vec3};

pub use accessor::{AccessorError, AccessorFault};
pub use animation::{AnimationChoice, AnimationSummary};
pub use attributes::{TriangleAttributes, DEFAULT_COLOR, DEFAULT_TANGENT, DEFAULT_TEXCOORD};
pub use document::is_supported as extension_supported;
pub use environment_map::{EnvironmentError, EnvironmentMap, EnvironmentSettings, MAX_ENV_TEXELS};
pub use error::SceneError;
pub use instancing::{Instancing, AUTO_MIN_COPIED_TRIANGLES, GPU_INSTANCING};
pub use load::{load, load_variant, load_with_options, LoadOptions};
pub use material::dispersion::{channel_iors, CHANNEL_WAVELENGTHS};
pub use material::{AlphaMode, Material, TextureRef, TextureSlot, TEXTURE_SLOTS};
pub use texture::{Filter, MipMaps, Sampler, Texture, TextureImage, Wrap};

/// The position of what `choice` names among `names`: a name first, else an index from 0
/// (`--variant`, `--animation`).
pub(crate) fn named_or_numbered(names: &[String], choice: &str) -> Option<usize> {
    names.iter().position(|n| n == choice).or_else(|| {
        choice
            .trim()
            .parse::<usize>()
            .ok()
            .filter(|&i| i < names.len())
    })
}

/// Everything the renderer needs from a glTF file: triangles flattened into world space, and
/// meshes kept once in their own space with the instances that place them (see
/// [`Instancing`]).
#[derive(Clone, Debug)]
pub struct Scene {
    /// Per triangle: world space, or its shared mesh's space for the triangles of
    /// `shared_meshes`; front face counter-clockwise (winding fixed for mirroring transforms
    /// of flattened triangles; an instance's mirroring is the renderer's to undo).
    pub positions: Vec<[Vec3; 3]>,
    /// Per triangle, unit shading normals in the same space as its positions (the face normal
    /// where the primitive has no NORMAL).
    pub normals: Vec<[Vec3; 3]>,
    /// Per triangle, an index into `materials`.
    pub triangle_materials: Vec<u32>,
    /// Per triangle: UV sets, vertex colours and tangents, where the scene has them.
    pub attributes: TriangleAttributes,
    /// The glTF materials in order, then one default material for primitives without one.
    pub materials: Vec<Material>,
    /// The textures materials use (their references index this).
    pub textures: Vec<Texture>,
    /// The decoded images of `textures`.
    pub images: Vec<TextureImage>,
    /// The document's extensionsUsed, as declared.
    pub extensions_used: Vec<String>,
    /// The names of its `KHR_materials_variants`, in document order.
    pub material_variants: Vec<String>,
    /// The name of the variant loaded (`load_variant`), however it was chosen.
    pub chosen_variant: Option<String>,
    /// Its animations, in document order.
    pub animations: Vec<AnimationSummary>,
    /// The animation posed (`LoadOptions::animation`) by name, and the time.
    pub chosen_animation: Option<(String, f32)>,
    /// One per (node, primitive) placement flattened into world space, and one per primitive
    /// of each shared mesh (in its own space), in traversal order.
    pub meshes: Vec<MeshInstance>,
    /// Meshes kept once: each a run of triangles in the mesh's own space.
    pub shared_meshes: Vec<SharedMesh>,
    /// Placements of shared meshes, in traversal order.
    pub instances: Vec<Instance>,
    /// Perspective and orthographic cameras in node traversal order.
    pub cameras: Vec<CameraInstance>,
    /// KHR_lights_punctual lights in node traversal order: one entry per node that references a
    /// light, so a light shared by two nodes appears twice.
    pub lights: Vec<PunctualLight>,
    /// World bounds of all triangles, instances' included.
    pub bounds: Bounds,
    /// Things that were ignored or skipped, for the user to see.
    pub warnings: Vec<String>,
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

/// A contiguous run of triangles from one primitive placed by one node.
#[derive(Clone, Debug)]
pub struct MeshInstance {
    pub name: String,
    pub first_triangle: u32,
    pub triangle_count: u32,
}

/// A glTF mesh kept once: triangles `first_triangle ..` in the mesh's own space.
#[derive(Clone, Debug)]
pub struct SharedMesh {
    pub name: String,
    pub first_triangle: u32,
    pub triangle_count: u32,
}

/// One placement of a shared mesh.
#[derive(Clone, Debug)]
pub struct Instance {
    /// The placing node's name (with the instance number for `EXT_mesh_gpu_instancing`).
    pub name: String,
    /// An index into `Scene::shared_meshes`.
    pub mesh: u32,
    /// Mesh space to world space; invertible.
    pub world_from_mesh: Mat4,
}

/// A camera placed in the world.
#[derive(Clone, Debug)]
pub struct CameraInstance {
    /// The camera's name, else its node's name, else "camera N" (N = index in `Scene::cameras`).
    pub name: String,
    /// The node's world matrix; the camera looks down -Z with +Y up. It may contain scale:
    /// the renderer orthonormalises it.
    pub world_from_camera: Mat4,
    pub projection: Projection,
    /// Width over height: the perspective camera's `aspectRatio`, or xmag / ymag.
    pub aspect_ratio: Option<f32>,
    pub znear: f32,
}

/// How a camera maps the image onto rays (glTF 2.0 §3.10).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Rays from the camera's position; the vertical field of view in radians.
    Perspective { yfov: f32 },
    /// Parallel rays along the view direction from a rectangle of half extents (xmag, ymag)
    /// in world units. The image keeps ymag; its width follows the image's aspect ratio.
    Orthographic { xmag: f32, ymag: f32 },
}

/// The kind of a KHR_lights_punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Emits equally in all directions from `position`.
    Point,
    /// Emits in a cone around `direction`: full intensity within `inner_cone`, falling to zero
    /// at `outer_cone` (radians from the axis, 0 <= inner < outer <= pi/2).
    Spot { inner_cone: f32, outer_cone: f32 },
    /// Emits along `direction` from infinitely far away; `position` is unused.
    Directional,
}

/// A KHR_lights_punctual light placed in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    /// The light's name, else its node's name, else "light N" (N = index in `Scene::lights`).
    pub name: String,
    pub kind: LightKind,
    /// World space: the node's world translation (unused for directional lights).
    pub position: Vec3,
    /// World space, unit: the direction the light travels (the node's -Z, transformed and
    /// normalised). For point lights it is unused, and -Z where the node collapses that axis.
    pub direction: Vec3,
    /// Linear RGB, each component >= 0.
    pub color: Vec3,
    /// >= 0: candela (lm/sr) for point and spot lights, lux (lm/m^2) for directional ones.
    pub intensity: f32,
    /// Distance beyond which the light may be treated as zero; `None` = infinite (always
    /// `None` for directional lights).
    pub range: Option<f32>,
}

impl Scene {
    /// The number of triangles rendered: flattened ones once, shared meshes' once per instance.
    pub fn placed_triangle_count(&self) -> u64 {
        let shared: u64 = self
            .shared_meshes
            .iter()
            .map(|m| u64::from(m.triangle_count))
            .sum();
        let placed: u64 = self
            .instances
            .iter()
            .map(|i| u64::from(self.shared_meshes[i.mesh as usize].triangle_count))
            .sum();
        self.positions.len() as u64 - shared + placed
    }

    /// The triangles copied into world space (those of no shared mesh), in order.
    pub fn flattened_triangles(&self) -> Vec<u32> {
        let mut shared = vec![false; self.positions.len()];
        for m in &self.shared_meshes {
            let range = m.first_triangle as usize..(m.first_triangle + m.triangle_count) as usize;
            shared[range].fill(true);
        }
        (0..self.positions.len() as u32)
            .filter(|&i| !shared[i as usize])
            .collect()
    }

    /// The total size of all decoded texels, in bytes.
    pub fn texel_bytes(&self) -> u64 {
        self.images.iter().map(TextureImage::byte_size).sum()
    }

    /// The number of triangles whose material emits light.
    pub fn emissive_triangle_count(&self) -> usize {
        self.triangle_materials
            .iter()
            .filter(|&&m| {
                self.materials
                    .get(m as usize)
                    .is_some_and(|m| m.emission != Vec3::ZERO)
            })
            .count()
    }
}
