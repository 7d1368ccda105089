//! Lowering a scene to the arrays the kernels read: BVH nodes, triangles in leaf order with
//! their shading data and vertex attributes, materials, texture references and images, the
//! light table and the environment map's tables, all on the CPU; and the kernel features
//! those arrays need.

use crate::bvh::Bvh;
use crate::gpu_types as g;
use crate::kernel_features::FeatureSet;
use crate::scene::{
    AlphaMode, EnvironmentSettings, Scene, Texture, TextureImage, TextureSlot, TEXTURE_SLOTS,
};

use super::environment::EnvironmentArrays;
use super::lights::LightArrays;
use super::textures::{self, PackError, PackedTextures};

/// The host-side arrays, in exactly the layout the kernels read.
pub struct SceneArrays {
    pub nodes: Vec<g::BvhPackedNode>,
    /// A two-level scene's instance records in top-level leaf order, uploaded right after
    /// `nodes` into the same table; empty for a one-level scene.
    pub instances: Vec<g::InstanceRecord>,
    pub verts: Vec<g::TriangleVerts>,
    pub shading: Vec<g::TriangleShading>,
    pub materials: Vec<g::Material>,
    pub texture_refs: Vec<g::TextureRef>,
    /// UV set 0 per leaf-order triangle; empty without UVs.
    pub texcoords: Vec<g::TriangleTexcoords>,
    /// UV set 1 per leaf-order triangle; empty where the scene has no second set.
    pub texcoords_1: Vec<g::TriangleTexcoords>,
    /// COLOR_0 as unorm16 per leaf-order triangle; empty without colours.
    pub colors: Vec<g::TrianglePacked>,
    /// Tangents as snorm16 per leaf-order triangle; empty without tangents.
    pub tangents: Vec<g::TrianglePacked>,
    pub textures: Vec<Texture>,
    pub images: Vec<TextureImage>,
    /// Per image: every reference to it decodes sRGB (it is averaged in linear light when
    /// downscaled).
    pub image_is_srgb: Vec<bool>,
    pub lights: LightArrays,
    /// The environment map with the settings it was loaded with, if any.
    pub environment: Option<(EnvironmentSettings, EnvironmentArrays)>,
}

impl SceneArrays {
    /// The scene's textures packed into texel pages of at most `page_bytes` (see
    /// [`textures::page_bytes`]): the last lowering step, the one that needs a fact about the
    /// device.
    pub fn pack_textures(&self, page_bytes: u64) -> Result<PackedTextures, PackError> {
        textures::pack(
            &self.textures,
            &self.images,
            &self.image_is_srgb,
            page_bytes,
        )
    }

    /// The device memory the scene's buffers take once uploaded (texel pages hold the texels
    /// of `images` and their mip chains), for refusing a scene that cannot fit before
    /// uploading any of it.
    pub fn device_bytes(&self) -> u64 {
        self.buffer_bytes().iter().map(|(_, b)| b).sum()
    }

    /// The bytes of each device buffer (or group of buffers), by name, in upload order.
    pub fn buffer_bytes(&self) -> Vec<(&'static str, u64)> {
        fn bytes<T>(v: &[T]) -> u64 {
            std::mem::size_of_val(v) as u64
        }
        let env = self
            .environment
            .as_ref()
            .map_or(0, |(_, e)| bytes(&e.texels) + bytes(&e.cdf));
        // With the mip chains the samplers ask for (packing drops them only on a device too
        // small for them).
        let chained = textures::wants_mip_chain(&self.textures, self.images.len());
        let texels: u64 = self
            .images
            .iter()
            .zip(chained)
            .map(|(i, c)| textures::stored_bytes(i.width, i.height, c))
            .sum();
        let lights = &self.lights;
        vec![
            ("BVH nodes", bytes(&self.nodes)),
            ("instances", bytes(&self.instances)),
            ("triangle vertices", bytes(&self.verts)),
            ("triangle shading", bytes(&self.shading)),
            (
                "materials",
                bytes(&self.materials) + bytes(&self.texture_refs),
            ),
            (
                "texcoords",
                bytes(&self.texcoords) + bytes(&self.texcoords_1),
            ),
            ("colours", bytes(&self.colors)),
            ("tangents", bytes(&self.tangents)),
            ("texels", texels),
            (
                "lights",
                bytes(&lights.lights) + bytes(&lights.alias) + bytes(&lights.tri_light_pmf),
            ),
            ("environment", env),
        ]
    }
}

fn vec4(v: glam::Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// Two values in [0, 1] as unorm16 in one word, the first in the low half (WGSL
/// `pack2x16unorm`).
fn pack_unorm2(a: f32, b: f32) -> u32 {
    let q = |x: f32| (x.clamp(0.0, 1.0) * 65535.0).round() as u32;
    q(a) | q(b) << 16
}

/// Two values in [-1, 1] as snorm16 in one word (WGSL `pack2x16snorm`).
fn pack_snorm2(a: f32, b: f32) -> u32 {
    let q = |x: f32| ((x.clamp(-1.0, 1.0) * 32767.0).round() as i16) as u16 as u32;
    q(a) | q(b) << 16
}

fn packed(corners: [glam::Vec4; 3], pack: fn(f32, f32) -> u32) -> g::TrianglePacked {
    let p = |c: glam::Vec4| [pack(c.x, c.y), pack(c.z, c.w)];
    g::TrianglePacked {
        c0: p(corners[0]),
        c1: p(corners[1]),
        c2: p(corners[2]),
    }
}

// The device's texture mask is one word, with COLOR_0's bit above the texture slots.
const _: () = assert!(TEXTURE_SLOTS as u32 <= g::SLOT_VERTEX_COLOR && g::SLOT_VERTEX_COLOR < 32);

/// The device material of `m`; its references are appended to `refs`.
fn gpu_material(
    m: &crate::scene::Material,
    vertex_colors: bool,
    refs: &mut Vec<g::TextureRef>,
) -> g::Material {
    let first_texture = refs.len() as u32;
    let mut texture_mask = if vertex_colors {
        1 << g::SLOT_VERTEX_COLOR
    } else {
        0
    };
    for slot in TextureSlot::ALL {
        let Some(r) = m.texture(slot) else { continue };
        texture_mask |= 1 << slot as u32;
        let mut flags = 0;
        if r.texcoord == 1 {
            flags |= g::TEXREF_TEXCOORD_1;
        }
        if r.srgb {
            flags |= g::TEXREF_SRGB;
        }
        refs.push(g::TextureRef {
            transform_u: r.transform[0],
            texture: r.texture,
            transform_v: r.transform[1],
            flags,
        });
    }
    let alpha = match m.alpha_mode {
        AlphaMode::Opaque => g::ALPHA_OPAQUE,
        AlphaMode::Mask => g::ALPHA_MASK,
        AlphaMode::Blend => g::ALPHA_BLEND,
    };
    let mut flags = alpha << g::MATERIAL_ALPHA_SHIFT;
    if m.double_sided {
        flags |= g::MATERIAL_DOUBLE_SIDED;
    }
    if m.unlit {
        flags |= g::MATERIAL_UNLIT;
    }
    g::Material {
        base_color: vec4(m.base_color, m.alpha),
        emission: vec4(m.emission, m.normal_scale),
        specular: vec4(m.specular_color, m.specular),
        // The device spells "no absorption" as the largest float: infinities are best kept
        // out of shader arithmetic.
        attenuation: vec4(m.attenuation_color, m.attenuation_distance.min(f32::MAX)),
        sheen: vec4(m.sheen_color, m.sheen_roughness),
        metallic: m.metallic,
        roughness: m.roughness,
        ior: m.ior,
        transmission: m.transmission,
        thickness: m.thickness,
        clearcoat: m.clearcoat,
        clearcoat_roughness: m.clearcoat_roughness,
        clearcoat_normal_scale: m.clearcoat_normal_scale,
        alpha_cutoff: m.alpha_cutoff,
        flags,
        texture_mask,
        first_texture,
        anisotropy: {
            let (sin, cos) = m.anisotropy_rotation.sin_cos();
            [m.anisotropy_strength, cos, sin, 0.0]
        },
        diffuse_transmission: vec4(m.diffuse_transmission_color, m.diffuse_transmission),
        iridescence: [
            m.iridescence,
            m.iridescence_ior,
            m.iridescence_thickness[0],
            m.iridescence_thickness[1],
        ],
        dispersion: match crate::scene::channel_iors(m.ior, m.dispersion) {
            Some([r, g, b]) => [r, g, b, m.dispersion],
            None => [m.ior, m.ior, m.ior, 0.0],
        },
    }
}

/// Whether triangles of `m` need the traversal's alpha test: its mode is MASK or BLEND and its
/// coverage (baseColorFactor alpha × texture alpha × COLOR_0 alpha) can fall below what the
/// mode keeps. A constant coverage (no base colour texture, no colours) that always passes
/// is opaque, so it costs traversal nothing.
fn alpha_tested(m: &crate::scene::Material, vertex_colors: bool) -> bool {
    let varies = vertex_colors || m.texture(TextureSlot::BaseColor).is_some();
    match m.alpha_mode {
        AlphaMode::Opaque => false,
        AlphaMode::Mask => varies || m.alpha < m.alpha_cutoff,
        AlphaMode::Blend => varies || m.alpha < 1.0,
    }
}

/// Per image, whether every reference to it decodes sRGB.
fn srgb_images(scene: &Scene) -> Vec<bool> {
    let mut colour = vec![false; scene.images.len()];
    let mut data = vec![false; scene.images.len()];
    for r in scene
        .materials
        .iter()
        .flat_map(|m| m.textures.iter().flatten())
    {
        let Some(texture) = scene.textures.get(r.texture as usize) else {
            continue;
        };
        let image = texture.image as usize;
        let marks = if r.srgb { &mut colour } else { &mut data };
        if let Some(mark) = marks.get_mut(image) {
            *mark = true;
        }
    }
    colour.iter().zip(&data).map(|(&c, &d)| c && !d).collect()
}

impl SceneArrays {
    /// Lowers `scene` with its BVH, and the environment map (with the settings it was loaded
    /// with) among its lights when there is one: the light table is built once, here.
    pub fn new(
        scene: &Scene,
        bvh: &Bvh,
        environment: Option<(EnvironmentSettings, EnvironmentArrays)>,
    ) -> SceneArrays {
        let nodes = bvh.nodes.clone();
        let vertex_colors = scene.attributes.colors.is_some();
        let tested: Vec<bool> = scene
            .materials
            .iter()
            .map(|m| alpha_tested(m, vertex_colors))
            .collect();
        let count = bvh.order.len();
        let mut verts = Vec::with_capacity(count);
        let mut shading = Vec::with_capacity(count);
        for &original in &bvh.order {
            let i = original as usize;
            let [p0, p1, p2] = scene.positions[i];
            let [n0, n1, n2] = scene.normals[i];
            let material = scene.triangle_materials[i] as usize;
            let alpha = if tested.get(material).copied().unwrap_or(false) {
                g::TRIANGLE_ALPHA_TESTED
            } else {
                g::TRIANGLE_OPAQUE
            };
            verts.push(g::TriangleVerts {
                p0: vec4(p0, alpha),
                p1: vec4(p1, 0.0),
                p2: vec4(p2, 0.0),
            });
            shading.push(g::TriangleShading {
                n0: vec4(n0, f32::from_bits(scene.triangle_materials[i])),
                n1: vec4(n1, 0.0),
                n2: vec4(n2, 0.0),
            });
        }
        let attributes = &scene.attributes;
        // Set 1 needs set 0 (the kernel looks for set 1 only where set 0 is there).
        let sets = match &attributes.texcoords {
            [None, None] => 0,
            [_, None] => 1,
            [_, Some(_)] => 2,
        };
        let texcoords_of = |set: usize| -> Vec<g::TriangleTexcoords> {
            if set >= sets {
                return Vec::new();
            }
            bvh.order
                .iter()
                .map(|&original| {
                    let corners = attributes.texcoords[set]
                        .as_ref()
                        .and_then(|t| t.get(original as usize))
                        .copied()
                        .unwrap_or_default();
                    g::TriangleTexcoords {
                        c0: corners[0].to_array(),
                        c1: corners[1].to_array(),
                        c2: corners[2].to_array(),
                    }
                })
                .collect()
        };
        let (texcoords, texcoords_1) = (texcoords_of(0), texcoords_of(1));
        let in_leaf_order = |column: &Option<Vec<[glam::Vec4; 3]>>, pack: fn(f32, f32) -> u32| {
            column.as_ref().map_or_else(Vec::new, |values| {
                bvh.order
                    .iter()
                    .map(|&original| packed(values[original as usize], pack))
                    .collect()
            })
        };
        let colors = in_leaf_order(&attributes.colors, pack_unorm2);
        let tangents = in_leaf_order(&attributes.tangents, pack_snorm2);
        let mut texture_refs = Vec::new();
        let materials = scene
            .materials
            .iter()
            .map(|m| gpu_material(m, vertex_colors, &mut texture_refs))
            .collect();
        SceneArrays {
            nodes,
            instances: super::instance_records(scene, bvh),
            verts,
            shading,
            materials,
            texture_refs,
            texcoords,
            texcoords_1,
            colors,
            tangents,
            textures: scene.textures.clone(),
            images: scene.images.clone(),
            image_is_srgb: srgb_images(scene),
            lights: LightArrays::new(scene, bvh, environment.as_ref().map(|(_, arrays)| arrays)),
            environment,
        }
    }
}

/// The kernel features the arrays need: a feature is left out only where no material of a
/// triangle, no light and no triangle could reach its code, so the kernel without it takes
/// the same path as the full one. The tests are written so that NaN keeps a feature in.
pub fn scene_features(arrays: &SceneArrays) -> FeatureSet {
    use crate::kernel_features as f;
    let used = used_materials(arrays);
    let materials = arrays
        .materials
        .iter()
        .zip(&used)
        .filter(|(_, &u)| u)
        .map(|(m, _)| material_features(m))
        .fold(FeatureSet::EMPTY, FeatureSet::union);
    let lights = &arrays.lights.lights;
    let has_light = |kinds: &[u32]| lights.iter().any(|l| kinds.contains(&l.kind));
    materials
        .with(
            f::ALPHA_TEST,
            arrays
                .verts
                .iter()
                .any(|v| v.p0[3] == g::TRIANGLE_ALPHA_TESTED),
        )
        .with(f::AREA_LIGHTS, has_light(&[g::LIGHT_AREA]))
        .with(
            f::PUNCTUAL_LIGHTS,
            has_light(&[g::LIGHT_POINT, g::LIGHT_SPOT, g::LIGHT_DIRECTIONAL]),
        )
        .with(f::ENVIRONMENT_MAP, arrays.environment.is_some())
        .with(f::INSTANCES, !arrays.instances.is_empty())
}

/// Per material: whether a triangle uses it. (The importer appends a default material,
/// metallic 1 and so glossy, that most scenes never reference.)
pub fn used_materials(arrays: &SceneArrays) -> Vec<bool> {
    let mut used = vec![false; arrays.materials.len()];
    for s in &arrays.shading {
        if let Some(u) = used.get_mut(s.n0[3].to_bits() as usize) {
            *u = true;
        }
    }
    used
}

/// Whether a point of material `m` may be a smooth thin transmissive wall, which light and
/// shadow rays pass straight through (shaders/lib/shading_frame.wgsl `pbr_params`): its
/// transmission, and where its factors alone rule out thinness, smoothness or a dielectric
/// part, a texture that may bring them back (the factor multiplies the texture).
fn may_pass_through(m: &g::Material) -> bool {
    use crate::shader_constants::{GGX_ALPHA_MIN, SLOT_METALLIC_ROUGHNESS, SLOT_THICKNESS};
    let textured = |slot: u32| m.texture_mask >> slot & 1 != 0;
    let metallic_roughness = textured(SLOT_METALLIC_ROUGHNESS);
    // The kernel's tests, factor by factor (a texture only lowers a factor).
    let transmits = m.transmission > 0.0;
    let thin = m.thickness <= 0.0 || textured(SLOT_THICKNESS);
    let smooth = m.roughness * m.roughness <= GGX_ALPHA_MIN || metallic_roughness;
    let dielectric = m.metallic < 1.0 || metallic_roughness;
    transmits && thin && smooth && dielectric
}

/// The kernel features shading a surface of material `m` can reach (an emissive material
/// needs the area-light code, which finds and weighs the emission).
pub fn material_features(m: &g::Material) -> FeatureSet {
    use crate::kernel_features as f;
    // Above zero, or NaN: what the kernel's `x <= 0.0` tests do not rule out.
    let positive = |x: f32| x > 0.0 || x.is_nan();
    let diffuse_transmission = positive(m.diffuse_transmission[3]);
    let iridescence = positive(m.iridescence[0]);
    FeatureSet::EMPTY
        // Texture slots, and SLOT_VERTEX_COLOR where the scene has COLOR_0.
        .with(f::TEXTURES, m.texture_mask != 0)
        // shaders/lib/gltf_bsdf.wgsl `pbr_is_lambertian`.
        .with(
            f::GLOSSY,
            positive(m.metallic)
                || positive(m.specular[3])
                || positive(m.transmission)
                || diffuse_transmission
                || iridescence,
        )
        // Diffuse transmission through the boundary of a volume (thickness > 0) enters it,
        // so the path needs the volume's absorption.
        .with(
            f::TRANSMISSION,
            positive(m.transmission) || diffuse_transmission && positive(m.thickness),
        )
        .with(f::DIFFUSE_TRANSMISSION, diffuse_transmission)
        .with(f::PASS_THROUGH, may_pass_through(m))
        .with(f::IRIDESCENCE, iridescence)
        // path.wgsl `dispersed_ior`: a transmissive volume boundary with a dispersion.
        .with(
            f::DISPERSION,
            m.dispersion[3] > 0.0 && positive(m.transmission) && positive(m.thickness),
        )
        .with(f::CLEARCOAT, positive(m.clearcoat))
        .with(f::SHEEN, m.sheen[..3].iter().any(|c| positive(*c)))
        .with(f::ANISOTROPY, positive(m.anisotropy[0]))
        .with(f::UNLIT, m.flags & g::MATERIAL_UNLIT != 0)
        .with(f::AREA_LIGHTS, m.emission[..3].iter().any(|c| *c != 0.0))
}
