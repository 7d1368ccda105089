//! The Owen-scrambled Sobol sampler (shaders/lib/sobol.wgsl) through its test kernel: bit for
//! bit equal to the CPU twin, independent of batching, (0,2)-net stratified per pixel,
//! uniform and decorrelated across pixels and seeds, and far better than independent random
//! numbers at integrating a smooth function.

use bounce::gpu::{BufferBinding, Context, Pipeline};
use bounce::harness::sobol::{pcg_hash, Sampler};
use bounce::kernels::SAMPLER_TEST;

use crate::common;
use crate::common::stats::chi_square;

/// Mirror of the kernel's `SamplerTestParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    pixel_start: u32,
    pixel_stride: u32,
    pixel_count: u32,
    sample_start: u32,
    sample_count: u32,
    seed: u32,
    calls: u32,
    pattern_2d: u32,
}

/// What a 1D call leaves in the second word of its slot.
const NO_Y: u32 = u32::MAX;

impl Params {
    fn pixel(&self, i: u32) -> u32 {
        self.pixel_start
            .wrapping_add(i.wrapping_mul(self.pixel_stride))
    }

    /// The values as the kernel lays them out, from the CPU twin.
    fn cpu(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for i in 0..self.pixel_count {
            for j in 0..self.sample_count {
                let mut s = Sampler::for_sample(self.pixel(i), self.sample_start + j, self.seed);
                for c in 0..self.calls {
                    if (self.pattern_2d >> c) & 1 != 0 {
                        let [x, y] = s.next_2d();
                        out.extend([x.to_bits(), y.to_bits()]);
                    } else {
                        out.extend([s.next_1d().to_bits(), NO_Y]);
                    }
                }
            }
        }
        out
    }

    /// The same values from the kernel.
    fn gpu(&self, context: &Context) -> Vec<u32> {
        assert!(self.calls <= 32);
        let pipeline = Pipeline::new(context, &SAMPLER_TEST).unwrap();
        let words = (self.pixel_count * self.sample_count * self.calls * 2) as usize;
        let buffer = context.zeroed("sampler values", 4 * words as u64).unwrap();
        let group = pipeline
            .bind(&[BufferBinding::whole("sampler_values", &buffer)])
            .unwrap();
        let invocations = self.pixel_count * self.sample_count;
        let groups = invocations.div_ceil(SAMPLER_TEST.workgroup_size[0]);
        pipeline
            .dispatch(context, &group, bytemuck::bytes_of(self), [groups, 1, 1])
            .unwrap();
        let bytes = context.download(&buffer).unwrap();
        bytemuck::pod_collect_to_vec(&bytes[..4 * words])
    }

    /// Call `call`'s value(s) for pixel number `i`, samples in order.
    fn column(values: &[u32], p: &Params, i: u32, call: u32) -> Vec<[f32; 2]> {
        (0..p.sample_count)
            .map(|j| {
                let at = (((i * p.sample_count + j) * p.calls + call) * 2) as usize;
                [f32::from_bits(values[at]), f32::from_bits(values[at + 1])]
            })
            .collect()
    }
}

/// Index of the cell of `v` among 2^bits equal intervals of [0, 1); exact, since values are
/// multiples of 2^-24.
fn cell(v: f32, bits: u32) -> usize {
    (v * (1u32 << bits) as f32) as usize
}

/// Panics unless every 2^a x 2^b elementary-interval partition with a + b = log2(len) has
/// each of its cells hit exactly once: the (0,m,2)-net property.
fn assert_02_net(points: &[[f32; 2]], what: &str) {
    let k = points.len().trailing_zeros();
    assert_eq!(points.len(), 1 << k, "{what}: not a power of two");
    for a in 0..=k {
        let b = k - a;
        let mut hits = vec![0u32; points.len()];
        for p in points {
            hits[(cell(p[0], a) << b) | cell(p[1], b)] += 1;
        }
        let empty = hits.iter().filter(|h| **h == 0).count();
        assert_eq!(empty, 0, "{what}: {empty} empty cells of 2^{a} x 2^{b}");
    }
}

/// Panics unless the first 2^k values hit each of 2^k intervals once.
fn assert_stratified_1d(values: &[f32], what: &str) {
    let k = values.len().trailing_zeros();
    let mut hits = vec![0u32; values.len()];
    for v in values {
        hits[cell(*v, k)] += 1;
    }
    assert!(hits.iter().all(|h| *h == 1), "{what}: not stratified");
}

/// Pearson correlation of paired values.
fn correlation(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (ma, mb) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut cov, mut va, mut vb) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        cov += (x - ma) * (y - mb);
        va += (x - ma).powi(2);
        vb += (y - mb).powi(2);
    }
    cov / (va * vb).sqrt()
}

#[test]
fn params_mirror_matches_the_kernel() {
    let layout = SAMPLER_TEST.struct_layout("SamplerTestParams").unwrap();
    assert_eq!(layout.size as usize, std::mem::size_of::<Params>());
    assert_eq!(
        SAMPLER_TEST.immediate_size as usize,
        std::mem::size_of::<Params>()
    );
    let offsets: Vec<u32> = layout.members.iter().map(|m| m.1).collect();
    assert_eq!(offsets, [0, 4, 8, 12, 16, 20, 24, 28]);
}

#[test]
fn gpu_matches_cpu_bit_for_bit() {
    let runs = [
        // Many pixels, mixed 1D and 2D calls.
        Params {
            pixel_start: 0,
            pixel_stride: 7919,
            pixel_count: 64,
            sample_start: 0,
            sample_count: 256,
            seed: 0,
            calls: 8,
            pattern_2d: 0b1011_0101,
        },
        // The top of the pixel range, late samples, 32 dimensions.
        Params {
            pixel_start: u32::MAX - 7,
            pixel_stride: 1,
            pixel_count: 8,
            sample_start: 1_000_000,
            sample_count: 64,
            seed: 0xdead_beef,
            calls: 32,
            pattern_2d: 0x5555_aaaa,
        },
        // The last sample indices there are.
        Params {
            pixel_start: 12_345,
            pixel_stride: 1,
            pixel_count: 4,
            sample_start: u32::MAX - 63,
            sample_count: 64,
            seed: 7,
            calls: 4,
            pattern_2d: 0b0110,
        },
    ];
    let context = common::gpu();
    for p in &runs {
        let gpu = p.gpu(&context);
        let cpu = p.cpu();
        assert_eq!(gpu.len(), cpu.len());
        for (k, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
            assert_eq!(g, c, "{p:?}: word {k}: GPU {g:#x}, CPU {c:#x}");
        }
        for pair in cpu.chunks_exact(2) {
            let x = f32::from_bits(pair[0]);
            assert!((0.0..1.0).contains(&x), "{p:?}: x = {x}");
            if pair[1] != NO_Y {
                let y = f32::from_bits(pair[1]);
                assert!((0.0..1.0).contains(&y), "{p:?}: y = {y}");
            }
        }
    }
}

#[test]
fn values_do_not_depend_on_batching() {
    let whole = Params {
        pixel_start: 100,
        pixel_stride: 1,
        pixel_count: 1,
        sample_start: 0,
        sample_count: 128,
        seed: 3,
        calls: 6,
        pattern_2d: 0b10_1101,
    };
    let context = common::gpu();
    let all = whole.gpu(&context);
    let mut pieces = Vec::new();
    for (start, count) in [(0, 1), (1, 31), (32, 64), (96, 32)] {
        pieces.extend(
            Params {
                sample_start: start,
                sample_count: count,
                ..whole
            }
            .gpu(&context),
        );
    }
    assert_eq!(all, pieces);
}

#[test]
fn the_first_2k_samples_of_a_pixel_are_02_nets() {
    // Four 2D calls then four 1D calls, for one pixel, samples 0..1024.
    let p = Params {
        pixel_start: 4242,
        pixel_stride: 1,
        pixel_count: 1,
        sample_start: 0,
        sample_count: 1024,
        seed: 11,
        calls: 8,
        pattern_2d: 0x0f,
    };
    let gpu = p.gpu(&common::gpu());
    for (source, values) in [("GPU", gpu), ("CPU", p.cpu())] {
        for call in 0..p.calls {
            let column = Params::column(&values, &p, 0, call);
            for k in 4..=10 {
                let prefix = &column[..1 << k];
                let what = format!("{source} call {call}, first 2^{k}");
                if call < 4 {
                    assert_02_net(prefix, &what);
                } else {
                    let xs: Vec<f32> = prefix.iter().map(|v| v[0]).collect();
                    assert_stratified_1d(&xs, &what);
                }
            }
        }
    }
}

#[test]
fn one_dimension_is_uniform_across_pixels() {
    // Sample 5 of 65536 pixels: a 1D call, a 2D call, a 1D call.
    let p = Params {
        pixel_start: 0,
        pixel_stride: 1,
        pixel_count: 1 << 16,
        sample_start: 5,
        sample_count: 1,
        seed: 1,
        calls: 3,
        pattern_2d: 0b010,
    };
    let values = p.gpu(&common::gpu());
    let n = p.pixel_count as usize;
    let at = |i: usize, call: usize, y: usize| f32::from_bits(values[(i * 3 + call) * 2 + y]);
    // 64 bins per 1D value (1024 expected per bin), 16 x 16 for the 2D pair.
    for (what, call, bins_x, bins_y) in [
        ("1D call 0", 0, 6, 0),
        ("1D call 2", 2, 6, 0),
        ("2D call 1", 1, 4, 4),
    ] {
        let cells = 1usize << (bins_x + bins_y);
        let mut hits = vec![0u64; cells];
        for i in 0..n {
            let mut c = cell(at(i, call, 0), bins_x);
            if bins_y > 0 {
                c = (c << bins_y) | cell(at(i, call, 1), bins_y);
            }
            hits[c] += 1;
        }
        let r = chi_square(&hits, &vec![n as f64 / cells as f64; cells]);
        println!("{what}: chi-square {:.1}, p {:.4}", r.statistic, r.p_value);
        assert!(
            r.p_value >= 0.01,
            "{what}: chi-square {:.1} with {} dof: p {:.4} < 0.01",
            r.statistic,
            r.dof,
            r.p_value
        );
    }
}

#[test]
fn pixels_and_seeds_have_their_own_sequences() {
    let p = Params {
        pixel_start: 0,
        pixel_stride: 1,
        pixel_count: 64,
        sample_start: 0,
        sample_count: 256,
        seed: 0,
        calls: 2,
        pattern_2d: 0b01,
    };
    let context = common::gpu();
    let seed0 = p.gpu(&context);
    let seed1 = Params { seed: 1, ..p }.gpu(&context);
    for call in 0..p.calls {
        let a: Vec<_> = (0..p.pixel_count)
            .map(|i| Params::column(&seed0, &p, i, call))
            .collect();
        let b: Vec<_> = (0..p.pixel_count)
            .map(|i| Params::column(&seed1, &p, i, call))
            .collect();
        for i in 0..a.len() {
            for j in 0..i {
                assert_ne!(
                    a[i], a[j],
                    "call {call}: pixels {i} and {j} share a sequence"
                );
            }
            assert_ne!(
                a[i], b[i],
                "call {call}, pixel {i}: seeds 0 and 1 share a sequence"
            );
        }
    }
}

#[test]
fn pixels_seeds_and_dimensions_are_uncorrelated() {
    // One sample index at a time, across pixels, where the scrambles make values independent
    // (within a pixel they are stratified, hence dependent). The correlation of n independent
    // pairs has standard deviation 1/sqrt(n); allow 5 of them (two-sided false alarm rate
    // 6e-7 per check, 32 checks).
    let p = Params {
        pixel_start: 0,
        pixel_stride: 1,
        pixel_count: 1 << 14,
        sample_start: 0,
        sample_count: 4,
        seed: 0,
        calls: 2,
        pattern_2d: 0b11,
    };
    let context = common::gpu();
    let seed0 = p.gpu(&context);
    let seed1 = Params { seed: 1, ..p }.gpu(&context);
    let value = |values: &[u32], pixel: u32, sample: u32, call: u32, coord: u32| {
        let at = ((pixel * p.sample_count + sample) * p.calls + call) * 2 + coord;
        f64::from(f32::from_bits(values[at as usize]))
    };
    let n = p.pixel_count - 1;
    let bound = 5.0 / f64::from(n).sqrt();
    for sample in 0..p.sample_count {
        for coord in 0..2 {
            let pairs = |f: &dyn Fn(u32) -> (f64, f64)| (0..n).map(f).collect::<Vec<_>>();
            for (what, pairs) in [
                (
                    "neighbouring pixels",
                    pairs(&|i| {
                        (
                            value(&seed0, i, sample, 0, coord),
                            value(&seed0, i + 1, sample, 0, coord),
                        )
                    }),
                ),
                (
                    "seeds 0 and 1",
                    pairs(&|i| {
                        (
                            value(&seed0, i, sample, 0, coord),
                            value(&seed1, i, sample, 0, coord),
                        )
                    }),
                ),
                (
                    "dimensions 0 and 1",
                    pairs(&|i| {
                        (
                            value(&seed0, i, sample, 0, coord),
                            value(&seed0, i, sample, 1, coord),
                        )
                    }),
                ),
                (
                    "x and y",
                    pairs(&|i| {
                        (
                            value(&seed0, i, sample, 0, 0),
                            value(&seed0, i, sample, 0, 1),
                        )
                    }),
                ),
            ] {
                let r = correlation(&pairs);
                println!("sample {sample}, coordinate {coord}, {what}: correlation {r:+.4}");
                assert!(
                    r.abs() < bound,
                    "sample {sample}, coordinate {coord}, {what}: correlation {r:.4} (bound {bound:.4})"
                );
            }
        }
    }
}

/// A PCG32 stream seeded as rng.wgsl's `rng_for_sample` does: the independent random numbers
/// the Sobol sampler replaces.
struct Pcg(u32);

impl Pcg {
    fn for_sample(pixel: u32, sample_index: u32, seed: u32) -> Pcg {
        Pcg(pcg_hash(pixel ^ pcg_hash(sample_index ^ pcg_hash(seed))))
    }

    fn next_f32(&mut self) -> f32 {
        let old = self.0;
        self.0 = old.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
        let word = ((old >> ((old >> 28) + 4)) ^ old).wrapping_mul(277_803_737);
        (((word >> 22) ^ word) >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}

#[test]
fn sobol_integrates_a_smooth_function_far_better_than_independent_samples() {
    // An off-centre Gaussian bump; its integral over the unit square is the product of two 1D
    // integrals, taken here by composite Simpson with 20000 intervals (error ~1e-16).
    let (cx, cy, sigma) = (0.4f64, 0.55f64, 0.15f64);
    let bump =
        |x: f64, y: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * sigma * sigma)).exp();
    let simpson = |c: f64| {
        let m = 20_000;
        let h = 1.0 / f64::from(m);
        let f = |x: f64| (-(x - c).powi(2) / (2.0 * sigma * sigma)).exp();
        (0..=m)
            .map(|i| {
                let w = if i == 0 || i == m {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * f(f64::from(i) * h)
            })
            .sum::<f64>()
            * h
            / 3.0
    };
    let exact = simpson(cx) * simpson(cy);

    const N: u32 = 256;
    let p = Params {
        pixel_start: 1000,
        pixel_stride: 1,
        pixel_count: 64,
        sample_start: 0,
        sample_count: N,
        seed: 5,
        calls: 1,
        pattern_2d: 1,
    };
    let values = p.gpu(&common::gpu());
    let (mut sobol_sq, mut pcg_sq) = (0.0, 0.0);
    for i in 0..p.pixel_count {
        let sobol: f64 = Params::column(&values, &p, i, 0)
            .iter()
            .map(|v| bump(f64::from(v[0]), f64::from(v[1])))
            .sum::<f64>()
            / f64::from(N);
        let pcg: f64 = (0..N)
            .map(|j| {
                let mut rng = Pcg::for_sample(p.pixel(i), j, p.seed);
                let x = rng.next_f32();
                bump(f64::from(x), f64::from(rng.next_f32()))
            })
            .sum::<f64>()
            / f64::from(N);
        sobol_sq += (sobol - exact).powi(2);
        pcg_sq += (pcg - exact).powi(2);
    }
    let sobol_rms = (sobol_sq / f64::from(p.pixel_count)).sqrt();
    let pcg_rms = (pcg_sq / f64::from(p.pixel_count)).sqrt();
    println!(
        "integral {exact:.6}: RMS error over 64 pixels at {N} samples: Sobol {sobol_rms:.3e}, PCG {pcg_rms:.3e} ({:.1}x)",
        pcg_rms / sobol_rms
    );
    assert!(
        4.0 * sobol_rms <= pcg_rms,
        "Sobol RMS error {sobol_rms:.3e} is not 4x below PCG's {pcg_rms:.3e}"
    );
}
