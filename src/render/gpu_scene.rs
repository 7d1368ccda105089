//! The scene on the device: the lowered arrays (`lower::SceneArrays`, their textures packed
//! into pages for the device) uploaded once into tables (BVH nodes, triangle vertices, their
//! shading data and vertex attributes: `lower::ShadingTable`, the lights) and storage buffers,
//! and the bindings the kernels read them through.

use crate::gpu::{Buffer, BufferBinding, Context, Table, TableBinding};
use crate::gpu_types::TEXEL_PAGES;
use crate::kernel_features::FeatureSet;
use crate::lower::textures::PackedTextures;
use crate::lower::{scene_features, SceneArrays, ShadingTable};
use crate::scene::EnvironmentSettings;

use super::RenderError;

/// The uploaded scene.
pub struct GpuScene {
    /// The BVH nodes, then a two-level scene's instance records.
    pub nodes: Table,
    pub verts: Table,
    /// Shading normals and materials, then the vertex attributes (UVs, colours, tangents).
    pub shading: Table,
    pub materials: Buffer,
    pub texture_refs: Buffer,
    pub texture_headers: Buffer,
    /// Exactly [`TEXEL_PAGES`] buffers; unused pages are minimal placeholders.
    pub texel_pages: Vec<Buffer>,
    /// The BSDF's directional-albedo tables (crate::ggx_albedo), for energy compensation.
    pub ggx_albedo: Buffer,
    /// The environment map's texels, the lights, their alias table and each triangle's
    /// selection probability (`LightArrays::table_parts`).
    pub lights: Table,
    pub light_count: u32,
    /// What packing the textures changed (downscaled textures), for the user.
    pub warnings: Vec<String>,
    /// The kernel features the scene's data needs (`scene_features`).
    features: FeatureSet,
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
    /// Uploads `arrays`, with their textures packed as `textures` (see
    /// [`SceneArrays::pack_textures`]); nothing is computed here but device memory.
    pub fn upload(
        context: &Context,
        arrays: &SceneArrays,
        textures: &PackedTextures,
    ) -> Result<GpuScene, RenderError> {
        let nodes = context.upload_table_parts(
            "BVH nodes",
            &[
                bytemuck::cast_slice(&arrays.nodes),
                bytemuck::cast_slice(&arrays.instances),
            ],
        )?;
        let verts =
            context.upload_table("triangle vertices", bytemuck::cast_slice(&arrays.verts))?;
        let shading_table = ShadingTable::new(
            &arrays.shading,
            [
                bytemuck::cast_slice(&arrays.texcoords),
                bytemuck::cast_slice(&arrays.texcoords_1),
                bytemuck::cast_slice(&arrays.colors),
                bytemuck::cast_slice(&arrays.tangents),
            ],
        );
        let shading = context
            .upload_table_parts("triangle shading and attributes", &shading_table.parts())?;
        let materials = context.upload("materials", bytemuck::cast_slice(&arrays.materials))?;
        let texture_refs = context.upload(
            "texture references",
            bytemuck::cast_slice(&arrays.texture_refs),
        )?;
        let texture_headers =
            context.upload("texture headers", bytemuck::cast_slice(&textures.headers))?;
        let names = [
            "texel page 0",
            "texel page 1",
            "texel page 2",
            "texel page 3",
        ];
        let texel_pages = (0..TEXEL_PAGES)
            .map(|p| {
                let texels = textures.pages.get(p).map_or(&[][..], Vec::as_slice);
                context.upload(names[p], bytemuck::cast_slice(texels))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let ggx_albedo = context.upload(
            "GGX albedo table",
            bytemuck::cast_slice(&crate::ggx_albedo::gpu_table()),
        )?;
        let l = &arrays.lights;
        let texels = arrays
            .environment
            .as_ref()
            .map_or(&[][..], |(_, env)| bytemuck::cast_slice(&env.texels));
        let lights =
            context.upload_table_parts("environment map and lights", &l.table_parts(texels))?;
        // Without a map the kernel never reads this; it only has to be bindable.
        let (env_cdf, environment) = match &arrays.environment {
            Some((settings, env)) => (
                context.upload("environment tables", bytemuck::cast_slice(&env.cdf))?,
                Some(UploadedEnvironment {
                    settings: settings.clone(),
                    width: env.width,
                    height: env.height,
                    pmf: l.env_pmf,
                }),
            ),
            None => (context.zeroed("no environment tables", 16)?, None),
        };
        Ok(GpuScene {
            nodes,
            verts,
            shading,
            materials,
            texture_refs,
            texture_headers,
            texel_pages,
            ggx_albedo,
            lights,
            light_count: l.lights.len() as u32,
            warnings: textures.warnings.clone(),
            features: scene_features(arrays),
            env_cdf,
            environment,
        })
    }

    /// The trace kernel features this scene's data needs; the settings add theirs
    /// (`render::kernel_features`).
    pub fn features(&self) -> FeatureSet {
        self.features
    }

    /// The buffer of shaders/lib/environment.wgsl (the map's texels and the lights are a
    /// table, in `table_bindings`).
    pub fn light_bindings(&self) -> [BufferBinding<'_>; 1] {
        [BufferBinding::whole("env_cdf", &self.env_cdf)]
    }

    /// The tables of shaders/lib/scene.wgsl and shaders/lib/environment.wgsl (whose light
    /// table lib/lights.wgsl reads too).
    pub fn table_bindings(&self) -> [TableBinding<'_>; 4] {
        [
            TableBinding {
                name: "bvh_nodes",
                table: &self.nodes,
            },
            TableBinding {
                name: "tri_verts",
                table: &self.verts,
            },
            TableBinding {
                name: "tri_shading",
                table: &self.shading,
            },
            TableBinding {
                name: "light_table",
                table: &self.lights,
            },
        ]
    }

    /// The buffers of shaders/lib/scene.wgsl (its tables are `table_bindings`).
    pub fn bindings(&self) -> [BufferBinding<'_>; 1] {
        [BufferBinding::whole("materials", &self.materials)]
    }

    /// The bindings of shaders/lib/textures.wgsl and shaders/lib/surface.wgsl.
    pub fn surface_bindings(&self) -> Vec<BufferBinding<'_>> {
        const PAGES: [&str; TEXEL_PAGES] = ["texels_0", "texels_1", "texels_2", "texels_3"];
        let mut out = vec![
            BufferBinding::whole("texture_refs", &self.texture_refs),
            BufferBinding::whole("texture_headers", &self.texture_headers),
            BufferBinding::whole("ggx_albedo_table", &self.ggx_albedo),
        ];
        out.extend(
            PAGES
                .iter()
                .zip(&self.texel_pages)
                .map(|(name, page)| BufferBinding::whole(name, page)),
        );
        out
    }
}
