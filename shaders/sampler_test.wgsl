//! A test kernel: evaluates the Owen-scrambled Sobol sampler for a grid of (pixel, sample)
//! pairs and writes the raw bits of every value, so tests can compare it with the CPU twin.
#include "lib/sobol.wgsl"

struct SamplerTestParams {
    // Pixels pixel_start + i * pixel_stride for i in [0, pixel_count).
    pixel_start: u32,
    pixel_stride: u32,
    pixel_count: u32,
    // Samples [sample_start, sample_start + sample_count) of each pixel.
    sample_start: u32,
    sample_count: u32,
    seed: u32,
    // Calls per sample (at most 32); bit c of pattern_2d makes call c a 2D call.
    calls: u32,
    pattern_2d: u32,
}

// Per (pixel, sample), pixel-major: 2 words per call, the f32 bits of x and y; a 1D call
// writes 0xffffffff (a NaN the sampler never returns) as y.
@group(0) @binding(0) var<storage, read_write> sampler_values: array<u32>;
var<immediate> test_params: SamplerTestParams;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let p = test_params;
    if id.x >= p.pixel_count * p.sample_count {
        return;
    }
    let pixel = p.pixel_start + (id.x / p.sample_count) * p.pixel_stride;
    let sample_index = p.sample_start + id.x % p.sample_count;
    var s = sampler_for_sample(pixel, sample_index, p.seed);
    let base = id.x * p.calls * 2u;
    for (var c = 0u; c < min(p.calls, 32u); c++) {
        if ((p.pattern_2d >> c) & 1u) != 0u {
            let v = sampler_next_2d(&s);
            sampler_values[base + 2u * c] = bitcast<u32>(v.x);
            sampler_values[base + 2u * c + 1u] = bitcast<u32>(v.y);
        } else {
            sampler_values[base + 2u * c] = bitcast<u32>(sampler_next_1d(&s));
            sampler_values[base + 2u * c + 1u] = 0xffffffffu;
        }
    }
}
