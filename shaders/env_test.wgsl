//! A test kernel for the environment map (shaders/lib/environment.wgsl): draws directions
//! from its sampling distribution, or evaluates its radiance and pdf at given directions,
//! so tests can check the sampler against its pdf (chi-square) through the real code.
#include "lib/environment.wgsl"
#include "lib/rng.wgsl"

const ENV_TEST_SAMPLE: u32 = 0u;
const ENV_TEST_EVALUATE: u32 = 1u;

struct EnvTestParams {
    env: Environment,
    count: u32,
    seed: u32,
    mode: u32,
    _pad: u32,
}

// Per item i, two entries. ENV_TEST_SAMPLE: [2i] = (wi, pdf returned with the sample),
// [2i + 1] = (radiance, env_pdf(wi)). ENV_TEST_EVALUATE: [2i] = (radiance, env_pdf) at the
// direction env_directions[i].xyz; [2i + 1] unused.
@group(0) @binding(0) var<storage, read_write> env_results: array<vec4f>;
@group(0) @binding(1) var<storage, read> env_directions: array<vec4f>;
var<immediate> test_params: EnvTestParams;

@compute @workgroup_size(64, 1, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let p = test_params;
    let i = id.x;
    if i >= p.count {
        return;
    }
    if p.mode == ENV_TEST_SAMPLE {
        var rng = rng_for_sample(i, 0u, p.seed);
        let s = env_sample(p.env, rng_next_2d(&rng));
        env_results[2u * i] = vec4f(s.wi, s.pdf);
        env_results[2u * i + 1u] = vec4f(s.radiance, env_pdf(p.env, s.wi));
    } else {
        let d = env_directions[i].xyz;
        env_results[2u * i] = vec4f(env_radiance(p.env, d), env_pdf(p.env, d));
    }
}
