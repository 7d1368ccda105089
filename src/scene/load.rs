//! `load`: a glTF file to a flat world-space [`Scene`] (document checks, node traversal, instancing).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Vec3, Vec4};
use gltf::json;

use super::accessor::AccessorReader;
use super::animation::{self, AnimationChoice, Pose};
use super::attributes::{self, DEFAULT_COLOR, DEFAULT_TANGENT, DEFAULT_TEXCOORD};
use super::budget::HostBudget;
use super::camera;
use super::container;
use super::deform::{self, Deformation};
use super::document;
use super::draco;
use super::error::{label, SceneError};
use super::instancing::{self, Instancing};
use super::light;
use super::material::{self, Material, TextureSlot};
use super::meshopt;
use super::primitive::{self, LocalGeometry, Outcome, PrimitiveError};
use super::tangents;
use super::texture;
use super::transform;
use super::uri;
use super::variants;
use super::{Bounds, Instance, MeshInstance, Scene, SharedMesh, TriangleAttributes};

/// Node chains deeper than this are treated as malformed rather than walked.
const MAX_DEPTH: usize = 1024;
/// Instancing can multiply triangles; this bounds the memory a small file can demand
/// (about 76 bytes per triangle in the flat arrays).
const MAX_TRIANGLES: usize = 1 << 25;

/// Loads a `.gltf` (external or data-URI buffers) or `.glb` file into a flat scene.
/// Host memory the flat scene holds per triangle, at least (corner positions and normals,
/// material, texture coordinates): what an instanced mesh costs each time it is placed.
const SCENE_BYTES_PER_TRIANGLE: u64 = 128;

/// The size of what the scene is read from: the file, the buffers it names by URI (a GLB's
/// own chunk is in the file) and the image files it names.
fn input_bytes(
    path: &Path,
    file_bytes: usize,
    root: &json::Root,
    buffers: &[Result<Vec<u8>, String>],
) -> u64 {
    let external = |uri: &Option<String>| uri.as_deref().is_some_and(|u| !u.starts_with("data:"));
    let buffer_bytes: u64 = root
        .buffers
        .iter()
        .zip(buffers)
        .filter(|(b, _)| external(&b.uri))
        .filter_map(|(_, loaded)| loaded.as_ref().ok())
        .map(|b| b.len() as u64)
        .sum();
    let dir = path.parent().unwrap_or(Path::new(""));
    let image_bytes: u64 = root
        .images
        .iter()
        .filter(|i| external(&i.uri))
        .filter_map(|i| match uri::parse(i.uri.as_deref()?) {
            Ok(uri::UriTarget::Relative(relative)) => std::fs::metadata(dir.join(relative)).ok(),
            _ => None,
        })
        .map(|m| m.len())
        .sum();
    file_bytes as u64 + buffer_bytes + image_bytes
}

/// Loads the glTF scene at `path`, each primitive with its own material.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_with_options(path, &LoadOptions::default())
}

/// [`load`], with the materials of the `KHR_materials_variants` variant named (or numbered)
/// `variant` where it gives a primitive one; an unknown variant is an error listing them.
pub fn load_variant(path: &Path, variant: Option<&str>) -> Result<Scene, SceneError> {
    load_with_options(
        path,
        &LoadOptions {
            variant: variant.map(str::to_string),
            ..LoadOptions::default()
        },
    )
}

/// How a file is loaded.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// The `KHR_materials_variants` variant, by name or number (see [`load_variant`]).
    pub variant: Option<String>,
    /// Which meshes placed more than once are kept once (see [`Instancing`]).
    pub instancing: Instancing,
    /// The animation to pose the scene in, and when; `None` draws the nodes' own TRS.
    pub animation: Option<AnimationChoice>,
}

/// [`load`] with `options`.
pub fn load_with_options(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
    load_with(path, NoScene::Error, options)
}

/// What to do with a document that has no scene.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum NoScene {
    /// glTF 2.0 §3.5.1: nothing is rendered, so there is nothing to load.
    Error,
    /// Walk every root node instead: lets the corpus tests exercise the geometry path on
    /// files that only test accessors or meshes.
    #[cfg(test)]
    AllRoots,
}

pub(crate) fn load_with(
    path: &Path,
    no_scene: NoScene,
    options: &LoadOptions,
) -> Result<Scene, SceneError> {
    let variant = options.variant.as_deref();
    let file = path.to_path_buf();
    let bytes = std::fs::read(path).map_err(|source| SceneError::Read {
        file: file.clone(),
        source,
    })?;
    let container = container::split(path, &bytes)?;
    let mut warnings = Vec::new();
    if container.trailing_bytes > 0 {
        warnings.push(format!(
            "ignoring {} bytes after the GLB's declared length",
            container.trailing_bytes
        ));
    }
    let mut root = document::parse(&file, container.json, &mut warnings)?;
    let material_variants = variants::names(&root);
    let variant = variant
        .map(|choice| variants::find(&material_variants, choice))
        .transpose()
        .map_err(|cause| SceneError::Object {
            file: file.clone(),
            object: variants::EXTENSION.into(),
            cause,
        })?;
    let mut buffers = container::load_buffers(path, &root, container.bin);
    let budget = HostBudget::for_input(input_bytes(path, bytes.len(), &root, &buffers));
    meshopt::decompress(&mut root, &mut buffers, &budget)
        .and_then(|()| draco::decompress(&mut root, &mut buffers, &budget))
        .map_err(|(object, cause)| SceneError::Object {
            file: file.clone(),
            object,
            cause,
        })?;
    let quantization = root
        .extensions_used
        .iter()
        .chain(&root.extensions_required)
        .any(|e| e == "KHR_mesh_quantization");
    let reader = AccessorReader::new(&root, &buffers, quantization).with_budget(&budget);
    let animations = animation::summaries(&root);
    let (pose, chosen_animation) = match &options.animation {
        None => (Pose::default(), None),
        Some(choice) => {
            let posed = animation::find(&animations, choice.animation.as_deref()).and_then(|i| {
                let pose = animation::evaluate(&root, &reader, i, choice.time)
                    .map_err(|cause| format!("{}: {cause}", animations[i].name))?;
                Ok((pose, Some((animations[i].name.clone(), choice.time))))
            });
            posed.map_err(|cause| SceneError::Object {
                file: file.clone(),
                object: "animations".into(),
                cause,
            })?
        }
    };
    let mut materials = material::convert_all(&file, &root, &mut warnings)?;
    let (textures, images) = texture::resolve_all(
        &file,
        &root,
        &buffers,
        &budget,
        &mut materials,
        &mut warnings,
    )?;
    let mut builder = Builder {
        file,
        budget: &budget,
        root: &root,
        reader,
        default_material: (materials.len() - 1) as u32,
        cache: HashMap::new(),
        skipped_primitives: 0,
        no_scene,
        variant,
        instancing: options.instancing,
        placements: instancing::placements_per_mesh(&root),
        shared: HashMap::new(),
        shared_bounds: Vec::new(),
        pose,
        worlds: transform::NodeWorlds::new(&root, MAX_DEPTH),
        scene: Scene {
            positions: Vec::new(),
            normals: Vec::new(),
            triangle_materials: Vec::new(),
            attributes: TriangleAttributes::default(),
            materials,
            textures,
            images,
            extensions_used: root.extensions_used.clone(),
            chosen_variant: variant.map(|i| material_variants[i].clone()),
            material_variants,
            animations,
            chosen_animation,
            meshes: Vec::new(),
            shared_meshes: Vec::new(),
            instances: Vec::new(),
            cameras: Vec::new(),
            lights: Vec::new(),
            bounds: Bounds {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
            },
            warnings,
        },
    };
    builder.walk_scene()?;
    builder.finish()
}

/// Node state during the depth-first walk.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Visit {
    Unseen,
    OnPath,
    Done,
}

struct Frame {
    node: usize,
    world: Mat4,
    next_child: usize,
}

struct Builder<'a> {
    file: PathBuf,
    /// What the triangles emitted may allocate (see `budget`).
    budget: &'a HostBudget,
    root: &'a json::Root,
    reader: AccessorReader<'a>,
    default_material: u32,
    /// Local geometry per (mesh, primitive), read once however often it is instanced;
    /// `None` marks a skipped primitive.
    cache: HashMap<(usize, usize), Option<LocalGeometry>>,
    skipped_primitives: usize,
    no_scene: NoScene,
    /// The material variant rendered, if any.
    variant: Option<usize>,
    instancing: Instancing,
    /// Per glTF mesh, how many times the document places it.
    placements: Vec<u64>,
    /// Per glTF mesh met so far: its index in `Scene::shared_meshes`, or `None` when it is
    /// flattened at each placement.
    shared: HashMap<usize, Option<u32>>,
    /// Per shared mesh, the bounds of its triangles in its own space.
    shared_bounds: Vec<crate::bvh::Aabb>,
    /// What the chosen animation sets at the chosen time (empty without one).
    pose: Pose,
    /// World transforms of the nodes skins use as joints, under `pose`.
    worlds: transform::NodeWorlds,
    scene: Scene,
}

impl Builder<'_> {
    fn object_error(&self, object: String, cause: String) -> SceneError {
        SceneError::Object {
            file: self.file.clone(),
            object,
            cause,
        }
    }

    /// Primitive `object`'s fault as the scene's error: an accessor's keeps its source.
    fn primitive_error(&self, object: String, e: PrimitiveError) -> SceneError {
        match e {
            PrimitiveError::Accessor(source) => SceneError::Accessor {
                file: self.file.clone(),
                object,
                source: Box::new(source),
            },
            PrimitiveError::Data(cause) => self.object_error(object, cause),
        }
    }

    /// Walks the default scene (else scene 0) depth first, children in order, with an
    /// explicit stack so that deep hierarchies cannot overflow the call stack.
    fn walk_scene(&mut self) -> Result<(), SceneError> {
        let root = self.root;
        let scene_index = root.scene.map_or(0, |s| s.value());
        let starts: Vec<usize> = match (root.scenes.get(scene_index), self.no_scene) {
            (Some(scene), _) => scene.nodes.iter().map(|n| n.value()).collect(),
            (None, NoScene::Error) => {
                return Err(SceneError::NoScene {
                    file: self.file.clone(),
                })
            }
            #[cfg(test)]
            (None, NoScene::AllRoots) => {
                let mut is_child = vec![false; root.nodes.len()];
                for child in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                    if let Some(flag) = is_child.get_mut(child.value()) {
                        *flag = true;
                    }
                }
                (0..root.nodes.len())
                    .filter(|&i| is_child.get(i) == Some(&false))
                    .collect()
            }
        };
        let mut visit = vec![Visit::Unseen; root.nodes.len()];
        let mut stack: Vec<Frame> = Vec::new();
        for start in starts {
            self.enter(start, Mat4::IDENTITY, &mut visit, &mut stack)?;
            while let Some(top) = stack.last_mut() {
                let children = root
                    .nodes
                    .get(top.node)
                    .and_then(|n| n.children.as_deref())
                    .unwrap_or_default();
                match children.get(top.next_child) {
                    Some(child) => {
                        top.next_child += 1;
                        let world = top.world;
                        self.enter(child.value(), world, &mut visit, &mut stack)?;
                    }
                    None => {
                        if let Some(slot) = visit.get_mut(top.node) {
                            *slot = Visit::Done;
                        }
                        stack.pop();
                    }
                }
            }
        }
        Ok(())
    }

    /// Visits one node: checks it is new, computes its world matrix, emits its meshes,
    /// camera and light, and pushes it so its children are walked next.
    fn enter(
        &mut self,
        index: usize,
        parent: Mat4,
        visit: &mut [Visit],
        stack: &mut Vec<Frame>,
    ) -> Result<(), SceneError> {
        let root = self.root;
        let Some(node) = root.nodes.get(index) else {
            return Err(self.object_error(format!("node {index}"), "does not exist".into()));
        };
        let name = label("node", index, node.name.as_deref());
        match visit.get(index) {
            Some(Visit::OnPath) => {
                return Err(self.object_error(
                    name,
                    "is its own ancestor (the node hierarchy has a cycle)".into(),
                ))
            }
            Some(Visit::Done) => {
                return Err(self.object_error(
                    name,
                    "is reached twice (glTF nodes may have only one parent)".into(),
                ))
            }
            _ => {}
        }
        if stack.len() >= MAX_DEPTH {
            return Err(
                self.object_error(name, format!("is nested more than {MAX_DEPTH} levels deep"))
            );
        }
        if let Some(slot) = visit.get_mut(index) {
            *slot = Visit::OnPath;
        }
        let local = transform::local_transform(node, index, &self.pose)
            .map_err(|cause| self.object_error(name.clone(), cause))?;
        let world = parent * local;
        if !world.is_finite() {
            return Err(self.object_error(name, "world transform is not finite".into()));
        }
        if let Some(mesh) = node.mesh {
            let deformation = self
                .deformation(index, node)
                .map_err(|cause| self.object_error(name.clone(), cause))?;
            // glTF 2.0 §3.7.3.1: a skin places its vertices in world space by itself; the
            // skinned node's transform is not applied.
            let world = if deformation.joints.is_some() {
                Mat4::IDENTITY
            } else {
                world
            };
            let placements = instancing::gpu_instances(&self.reader, node)
                .map_err(|cause| self.object_error(name.clone(), cause))?;
            match placements {
                None => self.instance_mesh(mesh.value(), node, &name, world, &deformation)?,
                Some(locals) => {
                    for (i, local) in locals.iter().enumerate() {
                        let label = format!("{name} instance {i}");
                        let placed = world * *local;
                        self.instance_mesh(mesh.value(), node, &label, placed, &deformation)?;
                    }
                }
            }
        }
        if let Some(cam) = node.camera {
            let ordinal = self.scene.cameras.len();
            match camera::convert(root, cam.value(), node.name.as_deref(), world, ordinal) {
                Ok(c) => self.scene.cameras.push(c),
                Err(cause) => return Err(self.object_error(name, cause)),
            }
        }
        if let Some(light_index) = light::referenced(node) {
            let ordinal = self.scene.lights.len();
            match light::convert(root, light_index, node.name.as_deref(), world, ordinal) {
                Ok((light, warning)) => {
                    if let Some(why) = warning {
                        self.scene.warnings.push(format!("{name}: {why}"));
                    }
                    self.scene.lights.push(light);
                }
                Err(cause) => return Err(self.object_error(name, cause)),
            }
        }
        stack.push(Frame {
            node: index,
            world,
            next_child: 0,
        });
        Ok(())
    }

    /// How node `index` deforms its mesh: its skin's joint matrices, and its morph weights
    /// (the pose's, else the node's, else the mesh's; glTF 2.0 §3.7.2.2).
    fn deformation(&mut self, index: usize, node: &json::Node) -> Result<Deformation, String> {
        let root = self.root;
        let mesh = node.mesh.and_then(|m| root.meshes.get(m.value()));
        let weights = self
            .pose
            .weights
            .get(&index)
            .cloned()
            .or_else(|| node.weights.clone())
            .or_else(|| mesh.and_then(|m| m.weights.clone()))
            .unwrap_or_default();
        let joints = match node.skin {
            None => None,
            Some(skin) => {
                let Some(skin_object) = root.skins.get(skin.value()) else {
                    return Err(format!("skin {} does not exist", skin.value()));
                };
                let joint_worlds = skin_object
                    .joints
                    .iter()
                    .map(|j| self.worlds.world(root, &self.pose, j.value()))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|cause| format!("skin {}: {cause}", skin.value()))?;
                let matrices = deform::joint_matrices(&self.reader, skin_object, &joint_worlds)
                    .map_err(|cause| format!("skin {}: {cause}", skin.value()))?;
                Some(matrices)
            }
        };
        Ok(Deformation { weights, joints })
    }

    /// Places mesh `mesh_index` by `world`: as an instance of the mesh kept once where it is
    /// instanced (see `instancing`) and not deformed, else by copying its triangles (morphed
    /// and skinned by `deformation`) into world space.
    fn instance_mesh(
        &mut self,
        mesh_index: usize,
        node: &json::Node,
        node_label: &str,
        world: Mat4,
        deformation: &Deformation,
    ) -> Result<(), SceneError> {
        let root = self.root;
        let Some(mesh) = root.meshes.get(mesh_index) else {
            return Err(self.object_error(
                node_label.to_string(),
                format!("mesh {mesh_index} does not exist"),
            ));
        };
        let mesh_label = label("mesh", mesh_index, mesh.name.as_deref());
        // glTF 2.0 §3.7.3.1: normals transform by the inverse transpose; a mirroring
        // transform (negative determinant) flips the winding, which is swapped back below.
        let linear = Mat3::from_mat4(world);
        let det = linear.determinant();
        if det == 0.0 || !det.is_finite() {
            self.scene.warnings.push(format!(
                "{node_label}: {mesh_label} has a singular transform (zero scale); not drawn"
            ));
            return Ok(());
        }
        let instance_name = mesh
            .name
            .as_deref()
            .or(node.name.as_deref())
            .map_or_else(|| format!("mesh {mesh_index}"), str::to_string);
        let normal_matrix = Some(linear.inverse().transpose());
        if deformation.is_active() {
            // Each deformed placement has triangles of its own.
            let flip = det < 0.0;
            return self.emit_mesh(
                mesh_index,
                node_label,
                &instance_name,
                world,
                normal_matrix,
                flip,
                Some(deformation),
            );
        }
        let shared = match self.shared.get(&mesh_index) {
            Some(&decided) => decided,
            None => {
                let decided = self.share(mesh_index, &mesh_label, &instance_name)?;
                self.shared.insert(mesh_index, decided);
                decided
            }
        };
        match shared {
            Some(shared) => self.place(shared, node_label, world),
            None => self.emit_mesh(
                mesh_index,
                node_label,
                &instance_name,
                world,
                normal_matrix,
                det < 0.0,
                None,
            ),
        }
    }

    /// The material of primitive `prim` (named `object` in errors): the variant's, else its
    /// own, else the default.
    fn primitive_material(
        &self,
        prim: &json::mesh::Primitive,
        object: &str,
    ) -> Result<u32, SceneError> {
        let variant_material = match self.variant {
            Some(v) => variants::material(prim, v)
                .map_err(|cause| self.object_error(object.to_string(), cause))?,
            None => None,
        };
        match variant_material.or(prim.material.map(|m| m.value())) {
            Some(m) if m < self.root.materials.len() => Ok(m as u32),
            Some(m) => {
                Err(self.object_error(object.to_string(), format!("material {m} does not exist")))
            }
            None => Ok(self.default_material),
        }
    }

    /// Decides whether mesh `mesh_index` is kept once, on first meeting it; if so, emits its
    /// triangles in its own space and returns its index in `Scene::shared_meshes`.
    fn share(
        &mut self,
        mesh_index: usize,
        mesh_label: &str,
        name: &str,
    ) -> Result<Option<u32>, SceneError> {
        let mesh = &self.root.meshes[mesh_index];
        let mut emissive = false;
        for (p_index, prim) in mesh.primitives.iter().enumerate() {
            let object = format!("{mesh_label} primitive {p_index}");
            let m = self.primitive_material(prim, &object)?;
            emissive |= self.scene.materials[m as usize].emission != Vec3::ZERO;
        }
        let placements = self.placements.get(mesh_index).copied().unwrap_or(1);
        let triangles = instancing::estimated_triangles(self.root, mesh);
        if !instancing::is_instanced(self.instancing, placements, triangles, emissive) {
            return Ok(None);
        }
        let first_triangle = self.scene.positions.len() as u32;
        self.emit_mesh(
            mesh_index,
            mesh_label,
            name,
            Mat4::IDENTITY,
            None,
            false,
            None,
        )?;
        let triangle_count = self.scene.positions.len() as u32 - first_triangle;
        if triangle_count == 0 {
            // Every primitive was skipped: nothing to place, and each placement says nothing.
            return Ok(None);
        }
        let mesh = SharedMesh {
            name: name.to_string(),
            first_triangle,
            triangle_count,
        };
        self.shared_bounds.push(mesh_bounds(&self.scene, &mesh));
        self.scene.shared_meshes.push(mesh);
        Ok(Some(self.scene.shared_meshes.len() as u32 - 1))
    }

    /// Places shared mesh `shared` by `world` (invertible).
    fn place(&mut self, shared: u32, node_label: &str, world: Mat4) -> Result<(), SceneError> {
        // One top-level slot stays free for the flattened triangles' own placement.
        let most = crate::bvh::MAX_INSTANCES - 1;
        if self.scene.instances.len() >= most {
            return Err(self.object_error(
                node_label.to_string(),
                format!("the scene would exceed {most} instances"),
            ));
        }
        let mesh = &self.scene.shared_meshes[shared as usize];
        let placed = crate::bvh::placed_bounds(&self.shared_bounds[shared as usize], &world);
        let limit = crate::bvh::MAX_COORDINATE;
        if !(placed.min.is_finite() && placed.max.is_finite())
            || placed.min.abs().max(placed.max.abs()).max_element() > limit
        {
            return Err(self.object_error(
                node_label.to_string(),
                format!(
                    "places {} with bounds {:?} .. {:?} in world space, beyond the ±{limit:e} bounce can bound",
                    mesh.name, placed.min, placed.max
                ),
            ));
        }
        if let Err(why) = self.budget.charge(INSTANCE_BYTES) {
            return Err(self.object_error(
                node_label.to_string(),
                format!("adds an instance, which {why}"),
            ));
        }
        self.scene.instances.push(Instance {
            name: node_label.to_string(),
            mesh: shared,
            world_from_mesh: world,
        });
        Ok(())
    }

    /// Emits every triangle primitive of mesh `mesh_index`, deformed by `deformation` where
    /// given, transformed by `world`, with shading normals by `normal_matrix` (`None`:
    /// `world` is the identity) and the winding swapped where `flip`.
    #[allow(clippy::too_many_arguments)]
    fn emit_mesh(
        &mut self,
        mesh_index: usize,
        node_label: &str,
        instance_name: &str,
        world: Mat4,
        normal_matrix: Option<Mat3>,
        flip: bool,
        deformation: Option<&Deformation>,
    ) -> Result<(), SceneError> {
        let root = self.root;
        let mesh = &root.meshes[mesh_index];
        let mesh_label = label("mesh", mesh_index, mesh.name.as_deref());
        let normal_matrix = normal_matrix.unwrap_or(Mat3::IDENTITY);
        for (p_index, prim) in mesh.primitives.iter().enumerate() {
            let object = format!("{mesh_label} primitive {p_index}");
            let material = self.primitive_material(prim, &object)?;
            if !self.cache.contains_key(&(mesh_index, p_index)) {
                let geometry = match primitive::read(&self.reader, prim) {
                    Ok(Outcome::Triangles(mut g)) => {
                        if let Some(note) = &g.note {
                            self.scene.warnings.push(format!("{object}: {note}"));
                        }
                        let material = &self.scene.materials[material as usize];
                        if let Some(why) = add_tangents(&mut g, material) {
                            self.scene.warnings.push(format!("{object}: {why}"));
                        }
                        Some(g)
                    }
                    Ok(Outcome::Skipped(why)) => {
                        self.skipped_primitives += 1;
                        self.scene.warnings.push(format!("{object}: {why}"));
                        None
                    }
                    Err(e) => return Err(self.primitive_error(object, e)),
                };
                self.cache.insert((mesh_index, p_index), geometry);
            }
            let Some(Some(cached)) = self.cache.get(&(mesh_index, p_index)) else {
                continue;
            };
            let deformed = match deformation {
                Some(d) => {
                    let mut g = d
                        .apply(&self.reader, prim, cached)
                        .map_err(|e| self.primitive_error(object.clone(), e))?;
                    // Generated tangents follow the surface they were made on: a morph changes
                    // it (its displacements carry no tangents of their own), so they are made
                    // again on the deformed one.
                    if d.morphs() && g.generated_tangents.is_some() {
                        g.generated_tangents = None;
                        add_tangents(&mut g, &self.scene.materials[material as usize]);
                    }
                    Some(g)
                }
                None => None,
            };
            let geometry = deformed.as_ref().unwrap_or(cached);
            if self.scene.positions.len() + geometry.triangles.len() > MAX_TRIANGLES {
                return Err(self.object_error(
                    object,
                    format!("the scene would exceed {MAX_TRIANGLES} triangles"),
                ));
            }
            let bytes = geometry.triangles.len() as u64 * SCENE_BYTES_PER_TRIANGLE;
            if let Err(why) = self.budget.charge(bytes) {
                let cause = format!("adds {} triangles, which {why}", geometry.triangles.len());
                return Err(self.object_error(object, cause));
            }
            let first_triangle = self.scene.positions.len() as u32;
            emit(
                &mut self.scene,
                geometry,
                world,
                normal_matrix,
                flip,
                material,
            )
            .map_err(|cause| SceneError::Object {
                file: self.file.clone(),
                object: format!("{object} (in {node_label})"),
                cause,
            })?;
            let name = if mesh.primitives.len() > 1 {
                format!("{instance_name}[{p_index}]")
            } else {
                instance_name.to_string()
            };
            self.scene.meshes.push(MeshInstance {
                name,
                first_triangle,
                triangle_count: geometry.triangles.len() as u32,
            });
        }
        Ok(())
    }

    fn finish(mut self) -> Result<Scene, SceneError> {
        if self.scene.positions.is_empty() {
            return Err(SceneError::NoTriangles {
                file: self.file,
                skipped: self.skipped_primitives,
            });
        }
        let scene = &self.scene;
        let mut world = crate::bvh::Aabb::empty();
        for i in scene.flattened_triangles() {
            world = world.union(&crate::bvh::Aabb::from_triangle(
                &scene.positions[i as usize],
            ));
        }
        // Each instance as the top level bounds it: its mesh's box placed.
        for instance in &scene.instances {
            let local = &self.shared_bounds[instance.mesh as usize];
            world = world.union(&crate::bvh::placed_bounds(local, &instance.world_from_mesh));
        }
        self.scene.bounds = Bounds {
            min: world.min,
            max: world.max,
        };
        Ok(self.scene)
    }
}

/// Host memory one instance takes, for the budget: its transform here, its box, placement and
/// record when lowered, and two top-level nodes.
const INSTANCE_BYTES: u64 = 512;

/// The bounds of a shared mesh's triangles in its own space.
fn mesh_bounds(scene: &Scene, mesh: &SharedMesh) -> crate::bvh::Aabb {
    let range = mesh.first_triangle as usize..(mesh.first_triangle + mesh.triangle_count) as usize;
    scene.positions[range]
        .iter()
        .fold(crate::bvh::Aabb::empty(), |b, t| {
            b.union(&crate::bvh::Aabb::from_triangle(t))
        })
}

/// Generates MikkTSpace tangents where `material` has a normal map (or a clearcoat normal
/// map) or is anisotropic (KHR_materials_anisotropy orients its lobe in the tangent frame)
/// and the primitive has no TANGENT (glTF 2.0 §3.7.2.1). The UV set is the normal texture's,
/// else the anisotropy texture's, else TEXCOORD_0. Returns a warning when the primitive lacks
/// that UV set: a normal map is then ignored, and an anisotropic lobe is oriented by a frame
/// built from the normal alone (shaders/lib/surface.wgsl `anisotropy_world`).
fn add_tangents(geometry: &mut LocalGeometry, material: &Material) -> Option<String> {
    if geometry.tangents.is_some() {
        return None;
    }
    let normal_map = material
        .texture(TextureSlot::Normal)
        .or(material.texture(TextureSlot::ClearcoatNormal));
    let set = match (normal_map, material.is_anisotropic()) {
        (Some(map), _) => map.texcoord as usize,
        (None, true) => material
            .texture(TextureSlot::Anisotropy)
            .map_or(0, |t| t.texcoord as usize),
        (None, false) => return None,
    };
    let Some(Some(texcoords)) = geometry.texcoords.get(set) else {
        if normal_map.is_none() {
            return Some(format!(
                "material '{}' is anisotropic but the primitive has neither TANGENT nor TEXCOORD_{set}; its anisotropy direction follows an arbitrary frame",
                material.name
            ));
        }
        return Some(format!(
            "material '{}' has a normal map on TEXCOORD_{set}, which the primitive lacks; not normal-mapped",
            material.name
        ));
    };
    let generated = tangents::generate(geometry, texcoords);
    geometry.generated_tangents = Some(generated);
    None
}

/// One triangle's corner values of a per-vertex attribute.
fn corner_values<T: Copy>(values: Option<&[T]>, corner: [u32; 3]) -> Option<[T; 3]> {
    let values = values?;
    let at = |i: u32| values.get(i as usize).copied();
    Some([at(corner[0])?, at(corner[1])?, at(corner[2])?])
}

/// Appends one instance's triangles in world space. Shading normals that vanish or turn
/// non-finite fall back to the face normal; `flip` swaps two vertices to keep the front face.
fn emit(
    scene: &mut Scene,
    g: &LocalGeometry,
    world: Mat4,
    normal_matrix: Mat3,
    flip: bool,
    material: u32,
) -> Result<(), String> {
    let positions: Vec<Vec3> = g
        .positions
        .iter()
        .map(|&p| world.transform_point3(p))
        .collect();
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(format!("vertex {i} is {p} in world space, not finite"));
    }
    // The BVH's quantised boxes bound coordinates up to MAX_COORDINATE.
    let limit = crate::bvh::MAX_COORDINATE;
    let beyond = |p: &Vec3| p.abs().max_element() > limit;
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| beyond(p)) {
        return Err(format!(
            "vertex {i} is {p} in world space, beyond the ±{limit:e} bounce can bound"
        ));
    }
    let normals: Option<Vec<Vec3>> = g.normals.as_ref().map(|ns| {
        ns.iter()
            .map(|&n| (normal_matrix * n).normalize_or_zero())
            .collect()
    });
    // Tangents are directions in the surface: they transform with the linear part. Under a
    // mirroring transform the transformed normal and tangent span the mirrored frame, so the
    // bitangent's sign flips with the determinant.
    let linear = Mat3::from_mat4(world);
    let handedness = if flip { -1.0 } else { 1.0 };
    let to_world_tangent = |t: Vec4| {
        let xyz = (linear * t.truncate()).normalize_or_zero();
        if xyz == Vec3::ZERO {
            DEFAULT_TANGENT
        } else {
            xyz.extend(t.w * handedness)
        }
    };
    let world_tangents = g
        .tangents
        .as_ref()
        .map(|ts| ts.iter().map(|&t| to_world_tangent(t)).collect::<Vec<_>>());
    let attributes = &mut scene.attributes;
    scene.positions.reserve(g.triangles.len());
    scene.normals.reserve(g.triangles.len());
    scene.triangle_materials.reserve(g.triangles.len());
    for (t, &[a, b, c]) in g.triangles.iter().enumerate() {
        let order = if flip { [0, 2, 1] } else { [0, 1, 2] };
        let corners_of = [a, b, c];
        let corners = order.map(|k| corners_of[k]);
        let count = scene.positions.len();
        for (set, column) in attributes.texcoords.iter_mut().enumerate() {
            let values = corner_values(g.texcoords[set].as_deref(), corners);
            attributes::push(column, count, values, DEFAULT_TEXCOORD);
        }
        attributes::push(
            &mut attributes.colors,
            count,
            corner_values(g.colors.as_deref(), corners),
            DEFAULT_COLOR,
        );
        let tangents = match (&world_tangents, &g.generated_tangents) {
            (Some(per_vertex), _) => corner_values(Some(per_vertex), corners),
            (None, Some(generated)) => generated
                .get(t)
                .map(|per_corner| order.map(|k| to_world_tangent(per_corner[k]))),
            (None, None) => None,
        };
        attributes::push(&mut attributes.tangents, count, tangents, DEFAULT_TANGENT);
        let fetch = |i: u32| {
            positions
                .get(i as usize)
                .copied()
                .ok_or_else(|| format!("index {i} is out of range"))
        };
        let p = [fetch(corners[0])?, fetch(corners[1])?, fetch(corners[2])?];
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        // A degenerate triangle has no face normal; it is never hit, so any unit vector serves.
        let face = if face == Vec3::ZERO { Vec3::Z } else { face };
        let shading = |i: u32| {
            normals
                .as_ref()
                .and_then(|ns| ns.get(i as usize))
                .copied()
                .filter(|n| *n != Vec3::ZERO)
                .unwrap_or(face)
        };
        scene.positions.push(p);
        scene.normals.push([
            shading(corners[0]),
            shading(corners[1]),
            shading(corners[2]),
        ]);
        scene.triangle_materials.push(material);
    }
    Ok(())
}
