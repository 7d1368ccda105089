//! The CPU twin of shaders/lib/sobol.wgsl: Owen-scrambled Sobol sampling after Burley 2020
//! ("Practical Hash-based Owen Scrambling", JCGT 9(4)), bit for bit the kernel's arithmetic,
//! for tests and as readable documentation of what the kernel computes.
//!
//! Dimension layout: a [`Sampler`] starts at dimension 0 and each call, 1D or 2D, consumes the
//! next dimension. A 2D call yields one pair of a padded 2D Sobol set: the first two Sobol
//! dimensions (a (0,2)-sequence), with their own index shuffle and scrambles per call. A 1D
//! call yields the scrambled van der Corput sequence. The path tracer's use of the dimensions
//! is documented in shaders/lib/path.wgsl.

/// The integer hash of shaders/lib/rng.wgsl (PCG hash; Jarzynski & Olano 2020). A bijection
/// on u32.
pub fn pcg_hash(x: u32) -> u32 {
    let state = x.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// The Laine-Karras style permutation of Burley 2020 (sec. 4, improved constants). Every step
/// (xor with an even multiple, add, multiply by an odd number) is a bijection whose output bit
/// i depends only on input bits 0..=i: an Owen scramble of the bits read from the least
/// significant up.
pub fn laine_karras_permutation(value: u32, seed: u32) -> u32 {
    let mut x = value;
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Owen scrambling of a 32-bit binary fraction (most significant bit = first digit): each bit
/// is flipped by a function of the bits above it only.
pub fn nested_uniform_scramble(value: u32, seed: u32) -> u32 {
    laine_karras_permutation(value.reverse_bits(), seed).reverse_bits()
}

/// The second Sobol dimension as a 32-bit fraction: the xor of the direction numbers of the
/// set index bits, with v_0 = 1/2 and v_j = v_{j-1} xor v_{j-1}/2 (primitive polynomial x + 1;
/// Joe & Kuo 2008). The first dimension is `index.reverse_bits()`.
pub fn sobol_second_dimension(index: u32) -> u32 {
    let mut result = 0;
    let mut direction = 0x8000_0000u32;
    let mut bits = index;
    while bits != 0 {
        if bits & 1 != 0 {
            result ^= direction;
        }
        bits >>= 1;
        direction ^= direction >> 1;
    }
    result
}

/// The top 24 bits of a fraction as an f32 in [0, 1), exactly.
fn to_unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The sample values of one (pixel, sample index, seed): mirrors the WGSL `Sampler`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampler {
    pub pixel_hash: u32,
    pub sample_index: u32,
    pub dimension: u32,
}

impl Sampler {
    /// `sampler_for_sample`: the sampler of sample `sample_index` of `pixel`, at dimension 0.
    pub fn for_sample(pixel: u32, sample_index: u32, seed: u32) -> Sampler {
        Sampler {
            pixel_hash: pcg_hash(pixel ^ pcg_hash(seed)),
            sample_index,
            dimension: 0,
        }
    }

    /// The seed of the current dimension, which also shuffles the sample index.
    fn dimension_key(&self) -> u32 {
        pcg_hash(self.pixel_hash ^ pcg_hash(self.dimension))
    }

    /// `sampler_next_1d`: a value in [0, 1); consumes one dimension.
    pub fn next_1d(&mut self) -> f32 {
        let shuffle_seed = self.dimension_key();
        self.dimension = self.dimension.wrapping_add(1);
        let index = nested_uniform_scramble(self.sample_index, shuffle_seed);
        to_unit(nested_uniform_scramble(
            index.reverse_bits(),
            pcg_hash(shuffle_seed),
        ))
    }

    /// `sampler_next_2d`: a point in [0, 1)^2; consumes one dimension (one 2D pair).
    pub fn next_2d(&mut self) -> [f32; 2] {
        let shuffle_seed = self.dimension_key();
        self.dimension = self.dimension.wrapping_add(1);
        let index = nested_uniform_scramble(self.sample_index, shuffle_seed);
        let seed_x = pcg_hash(shuffle_seed);
        let seed_y = pcg_hash(seed_x);
        [
            to_unit(nested_uniform_scramble(index.reverse_bits(), seed_x)),
            to_unit(nested_uniform_scramble(
                sobol_second_dimension(index),
                seed_y,
            )),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cell of `v` in a partition of [0, 1) into 2^bits intervals (values are multiples of
    /// 2^-24, so this is exact).
    fn cell(v: f32, bits: u32) -> usize {
        (v * (1u32 << bits) as f32) as usize
    }

    /// True when `points` hit every cell of every 2^a x 2^b elementary-interval partition
    /// with a + b = log2(len) exactly once: the (0,m,2)-net property.
    fn is_02_net(points: &[[f32; 2]]) -> bool {
        let k = points.len().trailing_zeros();
        assert_eq!(points.len(), 1 << k);
        (0..=k).all(|a| {
            let b = k - a;
            let mut seen = vec![false; points.len()];
            points.iter().all(|p| {
                let c = (cell(p[0], a) << b) | cell(p[1], b);
                !std::mem::replace(&mut seen[c], true)
            })
        })
    }

    #[test]
    fn pcg_hash_matches_values_worked_independently() {
        // Computed from rng.wgsl's formula in arbitrary-precision integer arithmetic, mod 2^32.
        assert_eq!(pcg_hash(0), 0x07bb_2fe2);
        assert_eq!(pcg_hash(1), 0xa8be_ea3c);
        assert_eq!(pcg_hash(0xdead_beef), 0x6729_9972);
    }

    #[test]
    fn second_dimension_matches_its_direction_numbers() {
        // m_j = 2 m_{j-1} xor m_{j-1} (x + 1), m_1 = 1: 1, 3, 5, 15, 17, 51; v_j = m_j / 2^j.
        let m = [1u32, 3, 5, 15, 17, 51];
        for (j, mj) in m.iter().enumerate() {
            assert_eq!(sobol_second_dimension(1 << j), mj << (31 - j), "v_{j}");
        }
        // Linear over GF(2) in the index.
        assert_eq!(
            sobol_second_dimension(0b1011),
            sobol_second_dimension(0b1000) ^ sobol_second_dimension(0b11)
        );
    }

    #[test]
    fn unscrambled_sobol_pairs_are_a_02_sequence() {
        // Every aligned block of 2^k points is a (0,k,2)-net.
        for k in 0..=10u32 {
            for block in [0u32, 1, 7] {
                let points: Vec<[f32; 2]> = (block << k..(block + 1) << k)
                    .map(|i| {
                        [
                            to_unit(i.reverse_bits()),
                            to_unit(sobol_second_dimension(i)),
                        ]
                    })
                    .collect();
                assert!(is_02_net(&points), "k {k} block {block}");
            }
        }
    }

    #[test]
    fn laine_karras_low_bits_depend_only_on_low_bits() {
        // Changing bits at or above j never changes output bits below j.
        for seed in [0u32, 1, 0xdead_beef, 0x8000_0001] {
            for x in [0u32, 5, 0x1234_5678, u32::MAX] {
                for j in 0..32 {
                    let y = x ^ (1u32 << j);
                    let mask = (1u32 << j).wrapping_sub(1);
                    let (px, py) = (
                        laine_karras_permutation(x, seed),
                        laine_karras_permutation(y, seed),
                    );
                    assert_eq!(px & mask, py & mask, "seed {seed:#x} x {x:#x} bit {j}");
                    assert_ne!(px, py, "not injective");
                }
            }
        }
    }

    #[test]
    fn index_shuffle_maps_the_first_2k_samples_onto_one_aligned_block() {
        for seed in [3u32, 0x9e37_79b9, 0xffff_0000] {
            for k in [1u32, 4, 8] {
                let mut blocks: Vec<u32> = (0..1u32 << k)
                    .map(|i| nested_uniform_scramble(i, seed) >> k)
                    .collect();
                blocks.dedup();
                assert_eq!(blocks.len(), 1, "seed {seed:#x} k {k}");
                let mut low: Vec<u32> = (0..1u32 << k)
                    .map(|i| nested_uniform_scramble(i, seed) & ((1 << k) - 1))
                    .collect();
                low.sort_unstable();
                assert!(low.iter().enumerate().all(|(i, v)| i as u32 == *v));
            }
        }
    }

    #[test]
    fn scrambled_2d_samples_stay_a_02_net() {
        for pixel in [0u32, 17, 123_456] {
            for k in 4..=10u32 {
                for dimension in [0u32, 3] {
                    let points: Vec<[f32; 2]> = (0..1u32 << k)
                        .map(|i| {
                            let mut s = Sampler::for_sample(pixel, i, 42);
                            s.dimension = dimension;
                            s.next_2d()
                        })
                        .collect();
                    assert!(is_02_net(&points), "pixel {pixel} k {k} dim {dimension}");
                }
            }
        }
    }

    #[test]
    fn scrambled_1d_samples_are_stratified() {
        for k in 1..=10u32 {
            let mut seen = vec![false; 1 << k];
            for i in 0..1u32 << k {
                let mut s = Sampler::for_sample(9, i, 7);
                s.next_2d();
                let v = s.next_1d();
                assert!(!std::mem::replace(&mut seen[cell(v, k)], true), "k {k}");
            }
        }
    }

    #[test]
    fn each_call_consumes_one_dimension() {
        let mut a = Sampler::for_sample(5, 6, 7);
        a.next_1d();
        let after_1d = a.next_2d();
        let mut b = Sampler::for_sample(5, 6, 7);
        b.next_2d();
        assert_eq!(b.dimension, 1);
        assert_eq!(after_1d, b.next_2d());
        assert_eq!(a.dimension, 2);
    }
}
