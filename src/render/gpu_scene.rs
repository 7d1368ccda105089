//! The scene as the kernels read it: BVH nodes, triangles in leaf order, shading data and
//! materials, uploaded once into device storage buffers.

use crate::bvh::{self, Bvh};
use crate::gpu::{Buffer, BufferBinding, Context};
use crate::gpu_types as g;
use crate::scene::Scene;

use super::environment::{EnvironmentArrays, EnvironmentSettings};
use super::lights::LightArrays;
use super::RenderError;

/// The host-side arrays, in exactly the layout the kernels read.
pub struct SceneArrays {
    pub nodes: Vec<g::BvhNode>,
    pub verts: Vec<g::TriangleVerts>,
    pub shading: Vec<g::TriangleShading>,
    pub materials: Vec<g::Material>,
    pub lights: LightArrays,
    /// The environment map with the settings it was loaded with, if any.
    pub environment: Option<(EnvironmentSettings, EnvironmentArrays)>,
}

fn child(c: &bvh::Child) -> g::BvhChild {
    g::BvhChild {
        lo: c.min,
        index: c.index,
        hi: c.max,
        count: c.count,
    }
}

fn vec4(v: glam::Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

impl SceneArrays {
    pub fn new(scene: &Scene, bvh: &Bvh) -> SceneArrays {
        let nodes = bvh
            .nodes
            .iter()
            .map(|n| g::BvhNode {
                a: child(&n.children[0]),
                b: child(&n.children[1]),
            })
            .collect();
        let mut verts = Vec::with_capacity(bvh.order.len());
        let mut shading = Vec::with_capacity(bvh.order.len());
        for &original in &bvh.order {
            let i = original as usize;
            let [p0, p1, p2] = scene.positions[i];
            let [n0, n1, n2] = scene.normals[i];
            verts.push(g::TriangleVerts {
                p0: vec4(p0, 0.0),
                p1: vec4(p1, 0.0),
                p2: vec4(p2, 0.0),
            });
            shading.push(g::TriangleShading {
                n0: vec4(n0, f32::from_bits(scene.triangle_materials[i])),
                n1: vec4(n1, 0.0),
                n2: vec4(n2, 0.0),
            });
        }
        let materials = scene
            .materials
            .iter()
            .map(|m| g::Material {
                base_color: vec4(m.base_color, 1.0),
                emission: vec4(m.emission, 0.0),
            })
            .collect();
        SceneArrays {
            nodes,
            verts,
            shading,
            materials,
            lights: LightArrays::new(scene, bvh, None),
            environment: None,
        }
    }
}

/// The uploaded scene.
pub struct GpuScene {
    pub nodes: Buffer,
    pub verts: Buffer,
    pub shading: Buffer,
    pub materials: Buffer,
    pub lights: Buffer,
    pub light_alias: Buffer,
    pub tri_light_pmf: Buffer,
    pub light_count: u32,
    pub env_texels: Buffer,
    pub env_cdf: Buffer,
    /// Size, selection probability and settings of the environment map, if any.
    pub environment: Option<UploadedEnvironment>,
}

pub struct UploadedEnvironment {
    pub settings: EnvironmentSettings,
    pub width: u32,
    pub height: u32,
    pub pmf: f32,
}

impl GpuScene {
    pub fn upload(context: &Context, arrays: &SceneArrays) -> Result<GpuScene, RenderError> {
        let nodes = context.upload("BVH nodes", bytemuck::cast_slice(&arrays.nodes))?;
        let verts = context.upload("triangle vertices", bytemuck::cast_slice(&arrays.verts))?;
        let shading = context.upload("triangle shading", bytemuck::cast_slice(&arrays.shading))?;
        let materials = context.upload("materials", bytemuck::cast_slice(&arrays.materials))?;
        let l = &arrays.lights;
        let lights = context.upload("lights", bytemuck::cast_slice(&l.lights))?;
        let light_alias = context.upload("light alias table", bytemuck::cast_slice(&l.alias))?;
        let tri_light_pmf =
            context.upload("triangle light pmf", bytemuck::cast_slice(&l.tri_light_pmf))?;
        // Without a map the kernel never reads these; they only have to be bindable.
        let (env_texels, env_cdf, environment) = match &arrays.environment {
            Some((settings, env)) => (
                context.upload("environment map", bytemuck::cast_slice(&env.texels))?,
                context.upload("environment tables", bytemuck::cast_slice(&env.cdf))?,
                Some(UploadedEnvironment {
                    settings: settings.clone(),
                    width: env.width,
                    height: env.height,
                    pmf: l.env_pmf,
                }),
            ),
            None => (
                context.zeroed("no environment map", 16)?,
                context.zeroed("no environment tables", 16)?,
                None,
            ),
        };
        Ok(GpuScene {
            nodes,
            verts,
            shading,
            materials,
            lights,
            light_alias,
            tri_light_pmf,
            light_count: l.lights.len() as u32,
            env_texels,
            env_cdf,
            environment,
        })
    }

    /// The bindings of shaders/lib/lights.wgsl and shaders/lib/environment.wgsl.
    pub fn light_bindings(&self) -> [BufferBinding<'_>; 5] {
        [
            BufferBinding::whole("lights", &self.lights),
            BufferBinding::whole("light_alias", &self.light_alias),
            BufferBinding::whole("tri_light_pmf", &self.tri_light_pmf),
            BufferBinding::whole("env_texels", &self.env_texels),
            BufferBinding::whole("env_cdf", &self.env_cdf),
        ]
    }

    /// The bindings of shaders/lib/scene.wgsl.
    pub fn bindings(&self) -> [BufferBinding<'_>; 4] {
        [
            BufferBinding::whole("bvh_nodes", &self.nodes),
            BufferBinding::whole("tri_verts", &self.verts),
            BufferBinding::whole("tri_shading", &self.shading),
            BufferBinding::whole("materials", &self.materials),
        ]
    }
}
