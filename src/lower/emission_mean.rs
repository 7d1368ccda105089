//! The mean emissive-texture value over one triangle, for the light table: lights are chosen
//! in proportion to their power, so a triangle on a mostly dark emissive texture should be
//! chosen rarely. A coarse estimate suffices (the kernel evaluates the exact radiance at each
//! sampled point, so the estimate only affects noise): the texture at the centroids of the
//! L^2 equal sub-triangles of an L-fold subdivision, with L about twice the square root of
//! the triangle's footprint in texels (so each texel gets a few samples), from 2 up to 8.

use glam::{Vec2, Vec3};

use crate::scene::texture::sample;
use crate::scene::{Scene, TextureSlot};

/// Subdivision level bound: at most 64 texture samples per emissive triangle.
const MAX_LEVEL: usize = 8;

/// The emissive texture's mean rgb over original triangle `triangle` (1 where its material
/// has no emissive texture).
pub fn emissive_texture_mean(scene: &Scene, triangle: usize) -> Vec3 {
    let Some(material) = scene
        .triangle_materials
        .get(triangle)
        .and_then(|&m| scene.materials.get(m as usize))
    else {
        return Vec3::ONE;
    };
    let Some(reference) = material.texture(TextureSlot::Emissive) else {
        return Vec3::ONE;
    };
    let (Some(texture), uvs) = (
        scene.textures.get(reference.texture as usize),
        scene.attributes.texcoords[reference.texcoord as usize & 1]
            .as_ref()
            .and_then(|t| t.get(triangle)),
    ) else {
        return Vec3::ONE;
    };
    let Some(image) = scene.images.get(texture.image as usize) else {
        return Vec3::ONE;
    };
    let corners = uvs
        .copied()
        .unwrap_or([Vec2::ZERO; 3])
        .map(|uv| Vec2::from_array(reference.transform_uv(uv.to_array())));
    let footprint = 0.5
        * (corners[1] - corners[0])
            .perp_dot(corners[2] - corners[0])
            .abs()
        * image.width as f32
        * image.height as f32;
    let level = ((2.0 * footprint.sqrt()).ceil() as usize).clamp(2, MAX_LEVEL);
    let at = |a: f32, b: f32| {
        let uv = corners[0] + (corners[1] - corners[0]) * a + (corners[2] - corners[0]) * b;
        sample(image, &texture.sampler, uv.to_array(), reference.srgb).truncate()
    };
    // The L^2 equal-area sub-triangles: "upright" ones at (i, j) for i + j < L and
    // "inverted" ones for i + j < L - 1.
    let l = level as f32;
    let mut sum = Vec3::ZERO;
    for i in 0..level {
        for j in 0..level - i {
            sum += at((i as f32 + 1.0 / 3.0) / l, (j as f32 + 1.0 / 3.0) / l);
            if i + j + 1 < level {
                sum += at((i as f32 + 2.0 / 3.0) / l, (j as f32 + 2.0 / 3.0) / l);
            }
        }
    }
    sum / (l * l)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{
        Bounds, Filter, Material, Sampler, Texture, TextureImage, TextureRef, TriangleAttributes,
        Wrap,
    };

    /// One triangle covering UV corners `uv` of a 2x1 texture: left texel black, right white.
    fn scene(uv: [Vec2; 3], emissive_texture: bool) -> Scene {
        let mut material = Material {
            emission: Vec3::ONE,
            ..Material::default()
        };
        if emissive_texture {
            material.textures[TextureSlot::Emissive as usize] = Some(TextureRef {
                texture: 0,
                texcoord: 0,
                transform: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                srgb: false,
            });
        }
        Scene {
            positions: vec![[Vec3::ZERO, Vec3::X, Vec3::Y]],
            normals: vec![[Vec3::Z; 3]],
            triangle_materials: vec![0],
            attributes: TriangleAttributes {
                texcoords: [Some(vec![uv]), None],
                colors: None,
                tangents: None,
            },
            materials: vec![material],
            material_variants: Vec::new(),
            chosen_variant: None,
            animations: Vec::new(),
            chosen_animation: None,
            textures: vec![Texture {
                name: "t".into(),
                image: 0,
                sampler: Sampler {
                    wrap_s: Wrap::ClampToEdge,
                    wrap_t: Wrap::ClampToEdge,
                    filter: Filter::Nearest,
                    ..Sampler::default()
                },
            }],
            images: vec![TextureImage {
                name: "i".into(),
                width: 2,
                height: 1,
                texels: vec![0xff00_0000, 0xffff_ffff],
            }],
            extensions_used: Vec::new(),
            meshes: Vec::new(),
            shared_meshes: Vec::new(),
            instances: Vec::new(),
            cameras: Vec::new(),
            lights: Vec::new(),
            bounds: Bounds {
                min: Vec3::ZERO,
                max: Vec3::ONE,
            },
            warnings: Vec::new(),
        }
    }

    #[test]
    fn the_mean_follows_the_covered_texels() {
        let right = [
            Vec2::new(0.6, 0.1),
            Vec2::new(0.9, 0.5),
            Vec2::new(0.7, 0.9),
        ];
        assert_eq!(emissive_texture_mean(&scene(right, true), 0), Vec3::ONE);
        let left = right.map(|uv| Vec2::new(uv.x - 0.5, uv.y));
        assert_eq!(emissive_texture_mean(&scene(left, true), 0), Vec3::ZERO);
        // Spanning both texels, with corners (0, 0), (1, 0), (0, 1): a footprint of one
        // texel, so L = 2, four sub-triangles with centroids at u = 1/6, 1/6, 2/3 and 1/3;
        // one is over the white texel, as is 1/4 of the triangle's area.
        let whole = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let mean = emissive_texture_mean(&scene(whole, true), 0);
        assert!((mean.x - 0.25).abs() < 1e-6, "{mean}");
        assert_eq!(mean.x, mean.y);
        // A footprint of 16 texels: L = 8, 64 equal cells. The texel edge u = 1/2 runs along
        // cell edges, so each cell is wholly on one side: the 16 cells with u >= 1/2 give
        // exactly the area share.
        let mut wide = scene(whole, true);
        wide.images[0] = TextureImage {
            name: "w".into(),
            width: 32,
            height: 1,
            texels: (0..32)
                .map(|x| if x < 16 { 0xff00_0000 } else { 0xffff_ffff })
                .collect(),
        };
        let mean = emissive_texture_mean(&wide, 0);
        assert!((mean.x - 0.25).abs() < 1e-6, "{mean}");
        // Without an emissive texture the factor stands alone.
        assert_eq!(emissive_texture_mean(&scene(whole, false), 0), Vec3::ONE);
    }
}
