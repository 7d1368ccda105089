//! The BSDFs of shaders/lib (bsdf.wgsl, microfacet.wgsl, gltf_bsdf.wgsl) through their test
//! kernel shaders/bsdf_test.wgsl: this file drives the kernel; the submodules hold the tests.

pub(crate) mod albedo_table;
mod anisotropy;
mod chi_square;
mod consistency;
mod diffuse_transmission;
mod furnace;
mod iridescence;
mod layers;
mod pass_through;
mod quadrature;
mod sheen_table;
mod transmission;

use bounce::ggx_albedo;
use bounce::gpu::{Buffer, BufferBinding, Context, Pipeline};
use bounce::gpu_types::PbrParams;
use bounce::kernels::BSDF_TEST;

use crate::common;
use std::mem::{offset_of, size_of};

use crate::layouts::{check, mirror};
use bounce::shader_constants as k;

/// `BsdfTestCase::lobe` values: the kernel's LOBE_* constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Lobe {
    Lambert = k::LOBE_LAMBERT,
    /// GGX with Schlick Fresnel from the base colour to 1.
    Conductor = k::LOBE_CONDUCTOR,
    /// The material's dielectric GGX layer alone.
    Dielectric = k::LOBE_DIELECTRIC,
    /// The full glTF material: pbr_eval / pbr_pdf / pbr_sample.
    Pbr = k::LOBE_PBR,
    /// The rough dielectric interface alone (dielectric_bsdf.wgsl), untinted.
    DielectricBsdf = k::LOBE_DIELECTRIC_BSDF,
    /// The KHR_materials_sheen lobe alone (gltf_layers.wgsl), cosine sampled.
    Sheen = k::LOBE_SHEEN,
    /// The KHR_materials_clearcoat lobe alone, blend factor included.
    Clearcoat = k::LOBE_CLEARCOAT,
    /// The layered material: material_eval / material_pdf / material_sample.
    Material = k::LOBE_MATERIAL,
}

/// Mirror of the kernel's `BsdfTestCase`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Case {
    pub material: PbrParams,
    pub wo: [f32; 3],
    pub lobe: u32,
}

impl Case {
    /// `lobe` of `material`, seen from the direction at cos theta_o = `cos_o` and phi = pi, so
    /// that mirror reflections have phi near 0, where f32 resolves the narrowest lobes.
    pub fn new(lobe: Lobe, material: PbrParams, cos_o: f32) -> Case {
        let sin_o = (1.0 - cos_o * cos_o).max(0.0).sqrt();
        Case {
            material,
            wo: [-sin_o, 0.0, cos_o],
            lobe: lobe as u32,
        }
    }

    pub fn describe(&self) -> String {
        let m = &self.material;
        let lobe = match self.lobe {
            0 => "lambert",
            1 => "conductor",
            2 => "dielectric",
            3 => "pbr",
            10 => "dielectric bsdf",
            20 => "sheen",
            21 => "clearcoat",
            22 => "material",
            _ => "unknown lobe",
        };
        let transmission = if m.transmission > 0.0 || self.lobe == Lobe::DielectricBsdf as u32 {
            format!(
                " transmission {} eta {} thin {}",
                m.transmission, m.eta, m.thin_walled
            )
        } else {
            String::new()
        };
        let layers = if self.lobe >= Lobe::Sheen as u32 {
            format!(
                " sheen {:?} {} clearcoat {} {} normal {:?}",
                m.sheen_color,
                m.sheen_roughness,
                m.clearcoat,
                m.clearcoat_roughness,
                m.clearcoat_normal
            )
        } else {
            String::new()
        };
        let diffuse_transmission = if m.diffuse_transmission > 0.0 {
            format!(
                " diffuse transmission {} {:?}",
                m.diffuse_transmission, m.diffuse_transmission_color
            )
        } else {
            String::new()
        };
        let iridescence = if m.iridescence > 0.0 {
            format!(
                " film {} ior {} thickness {}",
                m.iridescence, m.iridescence_ior, m.iridescence_thickness
            )
        } else {
            String::new()
        };
        let anisotropy = if m.anisotropy > 0.0 {
            format!(
                " anisotropy {} along {:?}",
                m.anisotropy,
                &m.anisotropy_direction[..2]
            )
        } else {
            String::new()
        };
        format!(
            "{lobe} base {:?} metallic {} roughness {} ior {} specular {} {:?} comp {}{transmission}{diffuse_transmission}{iridescence}{layers}{anisotropy} cos_o {}",
            m.base_color,
            m.metallic,
            m.roughness,
            m.ior,
            m.specular,
            m.specular_color,
            m.energy_compensation,
            self.wo[2]
        )
    }
}

/// A material with the given parameters and the glTF defaults otherwise (compensation on).
pub fn material(base: f32, metallic: f32, roughness: f32, ior: f32) -> PbrParams {
    PbrParams {
        base_color: [base; 3],
        metallic,
        roughness,
        ior,
        ..PbrParams::default()
    }
}

/// Mirror of the kernel's `BsdfTestItem`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Item {
    wo: [f32; 4],
    arg: [f32; 4],
    case_index: u32,
    first_sample: u32,
    _pad0: u32,
    _pad1: u32,
}

/// Mirror of the kernel's `BsdfTestParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    mode: u32,
    item_count: u32,
    samples: u32,
    seed: u32,
    grid_z: u32,
    grid_phi: u32,
    simpson_n: u32,
    sphere: u32,
}

// `BsdfTestCase::mode` values, from the kernel.
use bounce::shader_constants::{
    MODE_EVAL, MODE_FRESNEL, MODE_INTEGRATE, MODE_IRIDESCENCE, MODE_MICROFACET, MODE_PASS_THROUGH,
    MODE_SAMPLE, MODE_SAMPLE_STATS,
};

/// Items per dispatch: within the device's workgroup count limit at 64 per group.
const ITEMS_PER_DISPATCH: usize = 1 << 20;

/// One sample as the kernel returns it; `pdf == 0` marks a lost sample.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub wi: [f32; 3],
    pub pdf: f32,
    pub weight: [f32; 3],
}

/// Mean and standard error of channel `c` of the sample weights, the samples `keep` rejects
/// (and lost ones) counting as 0: an estimate of the albedo into the directions kept.
pub fn mean_weight(samples: &[Sample], c: usize, keep: impl Fn(&Sample) -> bool) -> (f64, f64) {
    let values: Vec<f64> = samples
        .iter()
        .map(|s| {
            if s.pdf > 0.0 && keep(s) {
                f64::from(s.weight[c])
            } else {
                0.0
            }
        })
        .collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (variance / n).sqrt())
}

/// f, pdf and f cos / pdf at one (wo, wi).
#[derive(Clone, Copy, Debug)]
pub struct Eval {
    pub f: [f32; 3],
    pub pdf: f32,
    pub weight: [f32; 3],
}

/// Samples of one case, reduced on the device.
#[derive(Clone, Debug)]
pub struct Stats {
    pub samples: u64,
    pub lost: u64,
    /// Sums of the weights and of their squares, per channel.
    pub sum: [f64; 3],
    pub sum_sq: [f64; 3],
    /// grid.z x grid.phi cells (row-major in z), then the lost samples.
    pub histogram: Vec<u32>,
}

impl Stats {
    /// Mean weight (the directional albedo estimate) and its standard error, per channel.
    pub fn mean_and_error(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.samples as f64;
        let mut mean = [0.0; 3];
        let mut error = [0.0; 3];
        for c in 0..3 {
            mean[c] = self.sum[c] / n;
            let variance = (self.sum_sq[c] / n - mean[c] * mean[c]).max(0.0) * n / (n - 1.0);
            error[c] = (variance / n).sqrt();
        }
        (mean, error)
    }
}

/// Cells of the histogram: uniform in cos theta (z) over [0, 1] and phi over [-pi, pi), so each
/// has solid angle (1 / z) (2 pi / phi).
#[derive(Clone, Copy, Debug)]
pub struct Grid {
    pub z: u32,
    pub phi: u32,
}

impl Grid {
    pub fn cells(&self) -> usize {
        (self.z * self.phi) as usize
    }

    /// (z0, z1, phi0, phi1) of every cell, in histogram order.
    pub fn bounds(&self) -> Vec<[f64; 4]> {
        (0..self.cells()).map(|k| self.cell(k)).collect()
    }

    /// (z0, z1, phi0, phi1) of every cell of the histogram over the whole sphere (cos theta
    /// in [-1, 1]), in histogram order.
    pub fn sphere_bounds(&self) -> Vec<[f64; 4]> {
        (0..self.cells())
            .map(|k| {
                let [z0, z1, p0, p1] = self.cell(k);
                [2.0 * z0 - 1.0, 2.0 * z1 - 1.0, p0, p1]
            })
            .collect()
    }

    /// (z0, z1, phi0, phi1) of cell `k`.
    pub fn cell(&self, k: usize) -> [f64; 4] {
        let (iz, iphi) = (k as u32 / self.phi, k as u32 % self.phi);
        let dz = 1.0 / f64::from(self.z);
        let pi = std::f64::consts::PI;
        let dphi = 2.0 * pi / f64::from(self.phi);
        [
            f64::from(iz) * dz,
            f64::from(iz + 1) * dz,
            f64::from(iphi) * dphi - pi,
            f64::from(iphi + 1) * dphi - pi,
        ]
    }
}

/// The test kernel on the shared device.
pub struct Kernel {
    context: std::sync::MutexGuard<'static, Context>,
    pipeline: Pipeline,
    albedo_table: Buffer,
}

impl Kernel {
    pub fn new() -> Kernel {
        let context = common::gpu();
        let pipeline = Pipeline::new(&context, &BSDF_TEST).unwrap();
        let table = ggx_albedo::gpu_table();
        let albedo_table = context
            .upload("GGX albedo table", bytemuck::cast_slice(&table))
            .unwrap();
        Kernel {
            context,
            pipeline,
            albedo_table,
        }
    }

    /// Runs `mode` on `items` (in dispatches of at most ITEMS_PER_DISPATCH) and returns the
    /// results and the histogram (`histogram_words` counters, zeroed first).
    fn run(
        &self,
        cases: &[Case],
        items: &[Item],
        params: Params,
        results_per_item: usize,
        histogram_words: usize,
    ) -> (Vec<[f32; 4]>, Vec<u32>) {
        let context = &*self.context;
        let cases_buffer = context
            .upload("bsdf test cases", bytemuck::cast_slice(cases))
            .unwrap();
        let histogram = context
            .zeroed("bsdf test histogram", 4 * histogram_words as u64)
            .unwrap();
        let mut results = Vec::with_capacity(items.len() * results_per_item);
        for chunk in items.chunks(ITEMS_PER_DISPATCH) {
            let items_buffer = context
                .upload("bsdf test items", bytemuck::cast_slice(chunk))
                .unwrap();
            let out = context
                .zeroed(
                    "bsdf test results",
                    16 * (chunk.len() * results_per_item) as u64,
                )
                .unwrap();
            let group = self
                .pipeline
                .bind(&[
                    BufferBinding::whole("cases", &cases_buffer),
                    BufferBinding::whole("items", &items_buffer),
                    BufferBinding::whole("results", &out),
                    BufferBinding::whole("histogram", &histogram),
                    BufferBinding::whole(ggx_albedo::BINDING, &self.albedo_table),
                ])
                .unwrap();
            let p = Params {
                item_count: chunk.len() as u32,
                ..params
            };
            let groups = (chunk.len() as u32).div_ceil(BSDF_TEST.workgroup_size[0]);
            self.pipeline
                .dispatch(context, &group, bytemuck::bytes_of(&p), [groups, 1, 1])
                .unwrap();
            let bytes = context.download(&out).unwrap();
            let values: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
            results.extend_from_slice(&values[..chunk.len() * results_per_item]);
        }
        let counts = context.download(&histogram).unwrap();
        let counts: Vec<u32> = bytemuck::pod_collect_to_vec(&counts);
        (results, counts[..histogram_words].to_vec())
    }

    /// The first `count` samples of every case.
    pub fn sample(&self, cases: &[Case], count: u32, seed: u32) -> Vec<Vec<Sample>> {
        let items: Vec<Item> = (0..cases.len())
            .map(|c| Item {
                case_index: c as u32,
                ..Item::default()
            })
            .collect();
        let params = Params {
            mode: MODE_SAMPLE,
            samples: count,
            seed,
            ..Params::default()
        };
        let (results, _) = self.run(cases, &items, params, 2 * count as usize, 1);
        results
            .chunks_exact(2 * count as usize)
            .map(|case| {
                case.chunks_exact(2)
                    .map(|r| Sample {
                        wi: [r[0][0], r[0][1], r[0][2]],
                        pdf: r[0][3],
                        weight: [r[1][0], r[1][1], r[1][2]],
                    })
                    .collect()
            })
            .collect()
    }

    /// `count` samples of every case (a multiple of 256), histogrammed over `grid` and reduced.
    pub fn stats(&self, cases: &[Case], count: u32, grid: Grid, seed: u32) -> Vec<Stats> {
        self.stats_over(cases, count, grid, false, seed)
    }

    /// As `stats`, with the grid over the whole sphere of directions (Grid::sphere_bounds).
    pub fn sphere_stats(&self, cases: &[Case], count: u32, grid: Grid, seed: u32) -> Vec<Stats> {
        self.stats_over(cases, count, grid, true, seed)
    }

    fn stats_over(
        &self,
        cases: &[Case],
        count: u32,
        grid: Grid,
        sphere: bool,
        seed: u32,
    ) -> Vec<Stats> {
        const PER_ITEM: u32 = 256;
        assert_eq!(count % PER_ITEM, 0);
        let per_case = count / PER_ITEM;
        let items: Vec<Item> = (0..cases.len() as u32)
            .flat_map(|c| {
                (0..per_case).map(move |k| Item {
                    case_index: c,
                    first_sample: k * PER_ITEM,
                    ..Item::default()
                })
            })
            .collect();
        let params = Params {
            mode: MODE_SAMPLE_STATS,
            samples: PER_ITEM,
            seed,
            grid_z: grid.z,
            grid_phi: grid.phi,
            sphere: u32::from(sphere),
            ..Params::default()
        };
        let bins = grid.cells() + 1;
        let (results, histogram) = self.run(cases, &items, params, 2, cases.len() * bins);
        results
            .chunks_exact(2 * per_case as usize)
            .zip(histogram.chunks_exact(bins))
            .map(|(partials, counts)| {
                let mut stats = Stats {
                    samples: u64::from(count),
                    lost: 0,
                    sum: [0.0; 3],
                    sum_sq: [0.0; 3],
                    histogram: counts.to_vec(),
                };
                for p in partials.chunks_exact(2) {
                    stats.lost += p[0][3] as u64;
                    for (c, (sum, sum_sq)) in
                        stats.sum.iter_mut().zip(&mut stats.sum_sq).enumerate()
                    {
                        *sum += f64::from(p[0][c]);
                        *sum_sq += f64::from(p[1][c]);
                    }
                }
                stats
            })
            .collect()
    }

    /// f, pdf and weight of case `c` at (wo, wi), for each query (c, wo, wi).
    pub fn eval(&self, cases: &[Case], queries: &[(usize, [f32; 3], [f32; 3])]) -> Vec<Eval> {
        let items = query_items(queries);
        let params = Params {
            mode: MODE_EVAL,
            ..Params::default()
        };
        let (results, _) = self.run(cases, &items, params, 2, 1);
        results
            .chunks_exact(2)
            .map(|r| Eval {
                f: [r[0][0], r[0][1], r[0][2]],
                pdf: r[0][3],
                weight: [r[1][0], r[1][1], r[1][2]],
            })
            .collect()
    }

    /// (int f cos rgb, int pdf) over each (case, (u0, u1, phi0, phi1)) cell, u = sqrt(1 -
    /// cos theta), by composite Simpson with `n` x `n` intervals on the device.
    pub fn integrate(&self, cases: &[Case], cells: &[(usize, [f64; 4])], n: u32) -> Vec<[f64; 4]> {
        let items: Vec<Item> = cells
            .iter()
            .map(|(c, [u0, u1, p0, p1])| Item {
                arg: [
                    (0.5 * (u0 + u1)) as f32,
                    (0.5 * (u1 - u0)) as f32,
                    (0.5 * (p0 + p1)) as f32,
                    (0.5 * (p1 - p0)) as f32,
                ],
                case_index: *c as u32,
                ..Item::default()
            })
            .collect();
        let params = Params {
            mode: MODE_INTEGRATE,
            simpson_n: n,
            ..Params::default()
        };
        let (results, _) = self.run(cases, &items, params, 2, 1);
        results
            .chunks_exact(2)
            .map(|r| r[0].map(f64::from))
            .collect()
    }

    /// The microfacet terms of microfacet.wgsl for case `c`'s alpha at each (c, wo, wi):
    /// Lambda(wo), G1(wo), G2, G2 / G1(wo), V, D V, D_wo(h) / (4 wo.h), ggx_pdf_reflection.
    pub fn microfacet(
        &self,
        cases: &[Case],
        queries: &[(usize, [f32; 3], [f32; 3])],
    ) -> Vec<[f32; 8]> {
        let items = query_items(queries);
        let params = Params {
            mode: MODE_MICROFACET,
            ..Params::default()
        };
        let (results, _) = self.run(cases, &items, params, 2, 1);
        results
            .chunks_exact(2)
            .map(|r| {
                [
                    r[0][0], r[0][1], r[0][2], r[0][3], r[1][0], r[1][1], r[1][2], r[1][3],
                ]
            })
            .collect()
    }

    /// The weight of a pass through each case's material from its wo, and the probability
    /// with which a path takes it.
    pub fn pass_through(&self, cases: &[Case]) -> Vec<([f32; 3], f32)> {
        let items: Vec<Item> = (0..cases.len() as u32)
            .map(|c| Item {
                case_index: c,
                ..Item::default()
            })
            .collect();
        let params = Params {
            mode: MODE_PASS_THROUGH,
            ..Params::default()
        };
        let (results, _) = self.run(cases, &items, params, 2, 1);
        results
            .chunks_exact(2)
            .map(|r| ([r[0][0], r[0][1], r[0][2]], r[0][3]))
            .collect()
    }

    /// iridescent_fresnel (outside index 1) at each (cos theta, film index, thickness in
    /// nanometres, base f0).
    pub fn iridescence(&self, queries: &[(f32, f32, f32, [f32; 3])]) -> Vec<[f32; 3]> {
        let items: Vec<Item> = queries
            .iter()
            .map(|(c, ior, thickness, f0)| Item {
                wo: [f0[0], f0[1], f0[2], 0.0],
                arg: [*c, *ior, *thickness, 0.0],
                ..Item::default()
            })
            .collect();
        self.query(MODE_IRIDESCENCE, &items)
            .iter()
            .map(|r| [r[0], r[1], r[2]])
            .collect()
    }

    /// (fresnel_dielectric, Schlick with f0 from eta and f90 = 1) at each (cos theta, eta).
    pub fn fresnel(&self, queries: &[(f32, f32)]) -> Vec<[f32; 2]> {
        let items: Vec<Item> = queries
            .iter()
            .map(|(c, eta)| Item {
                arg: [*c, *eta, 0.0, 0.0],
                ..Item::default()
            })
            .collect();
        self.query(MODE_FRESNEL, &items)
            .iter()
            .map(|r| [r[0], r[1]])
            .collect()
    }

    /// The first result of each of `items` run in `mode`, a mode of formulas that read no
    /// material (the default one stands in).
    fn query(&self, mode: u32, items: &[Item]) -> Vec<[f32; 4]> {
        let params = Params {
            mode,
            ..Params::default()
        };
        let case = Case::new(Lobe::Pbr, PbrParams::default(), 1.0);
        let (results, _) = self.run(&[case], items, params, 2, 1);
        results.chunks_exact(2).map(|r| r[0]).collect()
    }
}

#[test]
fn kernel_structs_match_wgsl() {
    let k = &BSDF_TEST;
    mirror!(k, Case, "BsdfTestCase", [material, wo, lobe]);
    mirror!(
        k,
        Item,
        "BsdfTestItem",
        [wo, arg, case_index, first_sample, _pad0, _pad1]
    );
    mirror!(
        k,
        Params,
        "BsdfTestParams",
        [mode, item_count, samples, seed, grid_z, grid_phi, simpson_n, sphere]
    );
    assert_eq!(k.immediate_size as usize, std::mem::size_of::<Params>());
}

/// The kernel's items for queries (case, wo, wi).
fn query_items(queries: &[(usize, [f32; 3], [f32; 3])]) -> Vec<Item> {
    queries
        .iter()
        .map(|(c, wo, wi)| Item {
            wo: [wo[0], wo[1], wo[2], 0.0],
            arg: [wi[0], wi[1], wi[2], 0.0],
            case_index: *c as u32,
            ..Item::default()
        })
        .collect()
}
