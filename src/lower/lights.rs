//! The light table for next-event estimation: every emissive triangle, punctual light and
//! the environment map, its selection probability in proportion to its power (an emissive
//! texture counts with its mean over the triangle, see `emission_mean`), the alias table that samples that
//! distribution in O(1) on the device (Walker 1977; Vose 1991, "A Linear Algorithm for
//! Generating Random Numbers with a Given Distribution"), and each triangle's probability for
//! MIS weights.

use glam::Vec3;

use super::emission_mean::emissive_texture_mean;
use crate::bvh::Bvh;
use crate::gpu_types::{self as g, AliasEntry, Light};
use crate::scene::{LightKind, Scene, TextureSlot};

use super::environment::EnvironmentArrays;

/// The light arrays, laid out as shaders/lib/lights.wgsl reads them.
#[derive(Clone, Debug, Default)]
pub struct LightArrays {
    pub lights: Vec<Light>,
    pub alias: Vec<AliasEntry>,
    /// Per leaf-order triangle: the probability of choosing it as a light (0 if it is none).
    pub tri_light_pmf: Vec<f32>,
    /// The probability of choosing the environment map (0 if there is none or it is black).
    pub env_pmf: f32,
}

fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

fn vec4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

impl LightArrays {
    pub fn new(scene: &Scene, bvh: &Bvh, environment: Option<&EnvironmentArrays>) -> LightArrays {
        let mut lights = Vec::new();
        let mut power = Vec::new();
        for (leaf, &original) in bvh.order.iter().enumerate() {
            let i = original as usize;
            let factor = scene.materials[scene.triangle_materials[i] as usize].emission;
            if luminance(factor) <= 0.0 {
                continue;
            }
            // A triangle that emits nothing where the estimate looked is left out: hits on it
            // then count fully without MIS, so its light is still found.
            let textured = scene.materials[scene.triangle_materials[i] as usize]
                .texture(TextureSlot::Emissive)
                .is_some();
            let emission = factor * emissive_texture_mean(scene, i);
            if luminance(emission) <= 0.0 {
                continue;
            }
            let [p0, p1, p2] = scene.positions[i];
            let area = 0.5 * (p1 - p0).cross(p2 - p0).length();
            // Degenerate (or NaN-area) triangles cannot be sampled by area.
            if area.is_nan() || area <= 0.0 {
                continue;
            }
            // Radiant flux of a one-sided Lambertian emitter: pi * L * area.
            power.push(std::f32::consts::PI * luminance(emission) * area);
            lights.push(Light {
                position: vec4(Vec3::ZERO, area),
                // w = 1: the kernel evaluates the emissive texture at the sampled point.
                direction: vec4(Vec3::ZERO, if textured { 1.0 } else { 0.0 }),
                emission: vec4(emission, 0.0),
                kind: g::LIGHT_AREA,
                triangle: leaf as u32,
                ..Light::default()
            });
        }
        let scene_radius = 0.5 * (scene.bounds.max - scene.bounds.min).length();
        for light in &scene.lights {
            let radiant = light.color * light.intensity;
            if luminance(radiant) <= 0.0 {
                continue;
            }
            let (kind, flux, cos_inner, cos_outer) = match light.kind {
                LightKind::Point => (g::LIGHT_POINT, 4.0 * std::f32::consts::PI, 1.0, 1.0),
                LightKind::Spot {
                    inner_cone,
                    outer_cone,
                } => {
                    // The cone's solid angle at the middle of the falloff, as an estimate.
                    let mid = 0.5 * (inner_cone + outer_cone);
                    let solid = 2.0 * std::f32::consts::PI * (1.0 - mid.cos());
                    (g::LIGHT_SPOT, solid, inner_cone.cos(), outer_cone.cos())
                }
                // Irradiance over the scene's cross-section.
                LightKind::Directional => (
                    g::LIGHT_DIRECTIONAL,
                    std::f32::consts::PI * scene_radius * scene_radius,
                    1.0,
                    1.0,
                ),
            };
            power.push(flux * luminance(radiant));
            lights.push(Light {
                position: vec4(light.position, 0.0),
                direction: vec4(light.direction, light.range.unwrap_or(0.0)),
                emission: vec4(radiant, 0.0),
                kind,
                triangle: u32::MAX,
                cos_inner,
                cos_outer,
            });
        }
        if let Some(env) = environment.filter(|e| e.luminance_integral > 0.0) {
            // Like a directional light: the radiance integrated over the sphere, falling on
            // the scene's cross-section.
            let area = std::f64::consts::PI * f64::from(scene_radius * scene_radius);
            power.push((area * env.luminance_integral) as f32);
            lights.push(Light {
                kind: g::LIGHT_ENVIRONMENT,
                triangle: u32::MAX,
                ..Light::default()
            });
        }
        let total: f64 = power.iter().map(|p| f64::from(*p)).sum();
        let mut tri_light_pmf = vec![0.0; bvh.order.len()];
        let mut env_pmf = 0.0;
        for (light, p) in lights.iter_mut().zip(&power) {
            let pmf = (f64::from(*p) / total) as f32;
            light.emission[3] = pmf;
            match light.kind {
                g::LIGHT_AREA => tri_light_pmf[light.triangle as usize] = pmf,
                g::LIGHT_ENVIRONMENT => env_pmf = pmf,
                _ => {}
            }
        }
        let alias = alias_table(&power);
        LightArrays {
            lights,
            alias,
            tri_light_pmf,
            env_pmf,
        }
    }

    /// The light table (shaders/lib/environment.wgsl `light_table`) as parts of its rows, so
    /// that no array of it is bounded by a storage binding: the environment map's texels
    /// (`environment_texels`, one row each; none without a map), the alias entries two to a
    /// row (the last row padded), then each light in four rows, then the triangles'
    /// probabilities four to a row (shaders/lib/lights.wgsl `light_rows`).
    pub fn table_parts<'a>(&'a self, environment_texels: &'a [u8]) -> [&'a [u8]; 5] {
        const PADDING: [u8; 8] = [0; 8];
        let padding: &[u8] = if self.alias.len() % 2 == 1 {
            &PADDING
        } else {
            &[]
        };
        [
            environment_texels,
            bytemuck::cast_slice(&self.alias),
            padding,
            bytemuck::cast_slice(&self.lights),
            bytemuck::cast_slice(&self.tri_light_pmf),
        ]
    }
}

/// Vose's alias method: entry i keeps i with probability `threshold`, else takes `other`.
pub fn alias_table(weights: &[f32]) -> Vec<AliasEntry> {
    let n = weights.len();
    if n == 0 {
        return Vec::new();
    }
    let total: f64 = weights.iter().map(|w| f64::from(*w)).sum();
    let mut scaled: Vec<f64> = weights
        .iter()
        .map(|w| f64::from(*w) * n as f64 / total)
        .collect();
    let mut table: Vec<AliasEntry> = (0..n)
        .map(|i| AliasEntry {
            threshold: 1.0,
            other: i as u32,
        })
        .collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
    while let (Some(s), Some(&l)) = (small.pop(), large.last()) {
        table[s] = AliasEntry {
            threshold: scaled[s] as f32,
            other: l as u32,
        };
        scaled[l] -= 1.0 - scaled[s];
        if scaled[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // Whatever is left holds (up to rounding) exactly one unit: keep itself.
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The probability the device's lookup gives each index.
    fn implied(table: &[AliasEntry]) -> Vec<f64> {
        let n = table.len() as f64;
        let mut p = vec![0.0; table.len()];
        for (i, e) in table.iter().enumerate() {
            p[i] += f64::from(e.threshold) / n;
            p[e.other as usize] += (1.0 - f64::from(e.threshold)) / n;
        }
        p
    }

    #[test]
    fn the_alias_table_reproduces_its_weights() {
        let weights = [1.0, 0.0, 3.0, 0.5, 10.0, 0.25, 2.0];
        let total: f64 = weights.iter().map(|w| f64::from(*w)).sum();
        let p = implied(&alias_table(&weights));
        for (w, p) in weights.iter().zip(&p) {
            assert!(
                (f64::from(*w) / total - p).abs() < 1e-6,
                "{weights:?} -> {p:?}"
            );
        }
    }

    #[test]
    fn a_million_weights_build_and_stay_exact() {
        let weights: Vec<f32> = (0..1_000_000).map(|i| 1.0 + (i % 97) as f32).collect();
        let table = alias_table(&weights);
        let total: f64 = weights.iter().map(|w| f64::from(*w)).sum();
        let p = implied(&table);
        let worst = weights
            .iter()
            .zip(&p)
            .map(|(w, p)| ((f64::from(*w) / total) - p).abs() / (f64::from(*w) / total))
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "worst relative error {worst}");
    }

    /// Where shaders/lib/lights.wgsl `light_rows` looks, after e texels of a map: alias entry
    /// i in row e + i / 2, light i from row e + ceil(n / 2) + 4 i, triangle t's probability in
    /// row e + ceil(n / 2) + 4 n + t / 4.
    #[test]
    fn the_table_rows_are_where_the_kernel_reads_them() {
        for (n, e) in [(0usize, 0usize), (1, 0), (2, 3), (3, 2)] {
            let lights: Vec<Light> = (0..n)
                .map(|i| Light {
                    position: [i as f32, 0.5, 0.25, 2.0],
                    kind: g::LIGHT_POINT,
                    triangle: 100 + i as u32,
                    cos_outer: -(i as f32),
                    ..Light::default()
                })
                .collect();
            let arrays = LightArrays {
                alias: alias_table(&vec![1.0; n]),
                lights,
                tri_light_pmf: vec![0.125, 0.25, 0.5, 0.75, 1.0],
                env_pmf: 0.0,
            };
            let texels: Vec<[f32; 4]> = (0..e).map(|i| [i as f32; 4]).collect();
            let mut bytes = arrays.table_parts(bytemuck::cast_slice(&texels)).concat();
            let rows = bytes.len().div_ceil(16);
            // The upload fills the last row with zeros.
            bytes.resize(16 * rows, 0);
            let row = |r: usize| -> [u32; 4] {
                bytemuck::pod_read_unaligned(&bytes[16 * r..16 * r + 16])
            };
            for (i, texel) in texels.iter().enumerate() {
                assert_eq!(row(i), texel.map(f32::to_bits), "texel {i}");
            }
            for (i, entry) in arrays.alias.iter().enumerate() {
                let r = row(e + i / 2);
                let pair = if i % 2 == 0 {
                    [r[0], r[1]]
                } else {
                    [r[2], r[3]]
                };
                assert_eq!(
                    pair,
                    [entry.threshold.to_bits(), entry.other],
                    "{n} lights: alias {i}"
                );
            }
            let first = e + n.div_ceil(2);
            for (i, light) in arrays.lights.iter().enumerate() {
                let rows: Vec<u32> = (0..4).flat_map(|k| row(first + 4 * i + k)).collect();
                assert_eq!(
                    rows,
                    bytemuck::cast_slice::<Light, u32>(&[*light]),
                    "{n} lights: light {i}"
                );
            }
            for (t, pmf) in arrays.tri_light_pmf.iter().enumerate() {
                let r = row(first + 4 * n + t / 4);
                assert_eq!(r[t % 4], pmf.to_bits(), "{n} lights: triangle {t}");
            }
            assert_eq!(rows, first + 4 * n + 2, "{n} lights: rows");
        }
    }
}
