//! Owen-scrambled Sobol sampling after Burley 2020 ("Practical Hash-based Owen Scrambling",
//! JCGT 9(4)): low-discrepancy sample values per (pixel, sample index, dimension), each pixel
//! with its own scramble, so samples of one pixel are stratified and pixels are decorrelated.
//!
//! Dimension layout: a Sampler starts at dimension 0 and each call, 1D or 2D, consumes the next
//! dimension. A 2D call yields a pair of a padded 2D Sobol set (dimensions 2k and 2k + 1 when
//! every call is 2D): the first two Sobol dimensions, scrambled independently per call, which is
//! a (0,2)-sequence. A 1D call yields the scrambled van der Corput sequence. What each dimension
//! means to the path tracer is documented in lib/path.wgsl.
//!
//! Per call, with key = hash(pixel_hash, dimension) (paper, sec. 5 and 6):
//!   1. the sample index is shuffled by a nested uniform (Owen) scramble of its bits, so
//!      samples [0, 2^k) of a pixel are one aligned block of 2^k Sobol points, a (0,k,2)-net;
//!   2. the Sobol point of the shuffled index is computed;
//!   3. each coordinate is Owen-scrambled with its own seed, which keeps the net property.
//! Values are the top 24 bits times 2^-24: exactly representable, in [0, 1). They depend only on
//! (pixel, sample index, seed, dimension), never on how samples are batched. The CPU twin,
//! src/harness/sobol.rs, computes the same bits.
#include "rng.wgsl"

struct Sampler {
    pixel_hash: u32,
    sample_index: u32,
    dimension: u32,
}

fn sampler_for_sample(pixel: u32, sample_index: u32, seed: u32) -> Sampler {
    // pcg_hash is a bijection, so distinct pixels of one seed get distinct scrambles.
    return Sampler(pcg_hash(pixel ^ pcg_hash(seed)), sample_index, 0u);
}

// The Laine-Karras style permutation of the paper (sec. 4, with its improved constants): each
// step (xor with an even multiple, add, multiply by an odd number) is a bijection in which an
// output bit depends only on the input bits at or below it. That makes it an Owen scramble of
// the bits read from least to most significant.
fn laine_karras_permutation(value: u32, seed: u32) -> u32 {
    var x = value;
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16u) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return x;
}

// Owen scrambling of a 32-bit binary fraction (most significant bit = first digit): reversing
// the bits turns "depends only on lower bits" into "depends only on earlier digits".
fn nested_uniform_scramble(value: u32, seed: u32) -> u32 {
    return reverseBits(laine_karras_permutation(reverseBits(value), seed));
}

// The second Sobol dimension as a 32-bit fraction: the xor of the direction numbers of the set
// index bits. Its primitive polynomial is x + 1, so v_0 = 1/2 and v_j = v_{j-1} xor v_{j-1}/2
// (Joe & Kuo 2008): fraction digit k + 1 of v_j is C(j, k) mod 2, which by Lucas' theorem is 1
// exactly when the bits of k are a subset of those of j. Digit k + 1 of the result is thus the
// xor of the index bits j that are supersets of k: a superset transform over the five bits of a
// bit position, one shift-and-mask step per bit, then the reversal that puts digit 1 on top.
// Five steps instead of a loop over all 32 bits of the scrambled index (src/harness/sobol.rs
// keeps that loop, and the sampler test checks the two agree bit for bit).
fn sobol_second_dimension(index: u32) -> u32 {
    var x = index;
    x ^= (x >> 1u) & 0x55555555u;
    x ^= (x >> 2u) & 0x33333333u;
    x ^= (x >> 4u) & 0x0f0f0f0fu;
    x ^= (x >> 8u) & 0x00ff00ffu;
    x ^= (x >> 16u) & 0x0000ffffu;
    return reverseBits(x);
}

// The seed of the current dimension: chained hashes, as in rng_for_sample.
fn sampler_dimension_key(s: ptr<function, Sampler>) -> u32 {
    return pcg_hash((*s).pixel_hash ^ pcg_hash((*s).dimension));
}

fn sampler_to_unit(bits: u32) -> f32 {
    return f32(bits >> 8u) * (1.0 / 16777216.0);
}

fn sampler_next_1d(s: ptr<function, Sampler>) -> f32 {
    let shuffle_seed = sampler_dimension_key(s);
    (*s).dimension += 1u;
    let index = nested_uniform_scramble((*s).sample_index, shuffle_seed);
    let x = nested_uniform_scramble(reverseBits(index), pcg_hash(shuffle_seed));
    return sampler_to_unit(x);
}

fn sampler_next_2d(s: ptr<function, Sampler>) -> vec2f {
    let shuffle_seed = sampler_dimension_key(s);
    (*s).dimension += 1u;
    let index = nested_uniform_scramble((*s).sample_index, shuffle_seed);
    let seed_x = pcg_hash(shuffle_seed);
    let seed_y = pcg_hash(seed_x);
    let x = nested_uniform_scramble(reverseBits(index), seed_x);
    let y = nested_uniform_scramble(sobol_second_dimension(index), seed_y);
    return vec2f(sampler_to_unit(x), sampler_to_unit(y));
}
