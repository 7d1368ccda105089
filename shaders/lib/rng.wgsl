//! Random numbers: a PCG32 stream (O'Neill 2014) per path sample, seeded by hashing
//! (pixel, sample index, seed) with the PCG hash of Jarzynski & Olano 2020 ("Hash Functions
//! for GPU Rendering"), so a sample's numbers never depend on how samples were batched.

struct Rng {
    state: u32,
}

fn pcg_hash(x: u32) -> u32 {
    let state = x * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn rng_for_sample(pixel: u32, sample_index: u32, seed: u32) -> Rng {
    // Chained hashes decorrelate the three inputs; adding them first would collide.
    return Rng(pcg_hash(pixel ^ pcg_hash(sample_index ^ pcg_hash(seed))));
}

fn rng_next_u32(rng: ptr<function, Rng>) -> u32 {
    let old = (*rng).state;
    (*rng).state = old * 747796405u + 2891336453u;
    let word = ((old >> ((old >> 28u) + 4u)) ^ old) * 277803737u;
    return (word >> 22u) ^ word;
}

// Uniform in [0, 1): the top 24 bits, so every value is exactly representable.
fn rng_next_f32(rng: ptr<function, Rng>) -> f32 {
    return f32(rng_next_u32(rng) >> 8u) * (1.0 / 16777216.0);
}

fn rng_next_2d(rng: ptr<function, Rng>) -> vec2f {
    let x = rng_next_f32(rng);
    let y = rng_next_f32(rng);
    return vec2f(x, y);
}
