//! The path tracing kernel: one invocation per pixel adds `sample_count` samples to the
//! pixel's running sum in the film. Paths are iterative (no recursion): emission is added at
//! every front-face hit, the background on escape, Lambertian scattering is cosine sampled,
//! and Russian roulette starts at the third bounce (Kajiya 1986; pbrt-v4 ch. 13).
#include "lib/scene.wgsl"
#include "lib/rng.wgsl"
#include "lib/bvh.wgsl"
#include "lib/camera.wgsl"
#include "lib/bsdf.wgsl"
#include "lib/offset.wgsl"

struct FrameParams {
    camera_origin: vec4f,
    camera_right: vec4f,
    camera_up: vec4f,
    camera_forward: vec4f,
    // rgb: radiance of the constant environment.
    background: vec4f,
    width: u32,
    height: u32,
    max_bounces: u32,
    seed: u32,
}

// What changes between dispatches. The film binding starts at row `row_start`.
struct Dispatch {
    sample_start: u32,
    sample_count: u32,
    row_start: u32,
    row_count: u32,
}

@group(0) @binding(4) var<storage, read> frame: FrameParams;
// Per pixel of this band: rgb = sum of sample radiance, a = number of samples.
@group(0) @binding(5) var<storage, read_write> film: array<vec4f>;
// Rays traced, as a 64-bit count: [0] low word, [1] high word (for rays/s in the summary).
@group(0) @binding(6) var<storage, read_write> ray_count: array<atomic<u32>, 2>;
var<immediate> dispatch: Dispatch;

// Russian roulette starts once this many scattering events have happened.
const RR_START_BOUNCE: u32 = 2u;

fn max3(v: vec3f) -> f32 {
    return max(v.x, max(v.y, v.z));
}

fn is_finite3(v: vec3f) -> bool {
    // NaN fails every comparison; the bound excludes infinities.
    return all(abs(v) <= vec3f(3.0e38));
}

fn radiance(pixel: vec2u, sample_index: u32, rays: ptr<function, u32>) -> vec3f {
    let size = vec2u(frame.width, frame.height);
    var rng = rng_for_sample(pixel.y * frame.width + pixel.x, sample_index, frame.seed);
    let camera = Camera(frame.camera_origin, frame.camera_right, frame.camera_up, frame.camera_forward);
    var ray = camera_ray(camera, pixel, size, rng_next_2d(&rng));
    var throughput = vec3f(1.0);
    var sum = vec3f(0.0);
    for (var bounce = 0u; ; bounce++) {
        let hit = trace_closest(ray);
        *rays += 1u;
        if hit.prim == BVH_MISS {
            sum += throughput * frame.background.xyz;
            break;
        }
        let verts = tri_verts[hit.prim];
        let shading = tri_shading[hit.prim];
        let material = materials[bitcast<u32>(shading.n0.w)];
        let ng = normalize(cross(verts.p1.xyz - verts.p0.xyz, verts.p2.xyz - verts.p0.xyz));
        let front = dot(ray.dir, ng) < 0.0;
        // Emission is one-sided: only the counter-clockwise face emits.
        if front {
            sum += throughput * material.emission.xyz;
        }
        if bounce >= frame.max_bounces {
            break;
        }
        // Every surface reflects on both sides: work on the side the ray came from.
        let n_geo = select(-ng, ng, front);
        let w = 1.0 - hit.u - hit.v;
        var n_shade = normalize(w * shading.n0.xyz + hit.u * shading.n1.xyz + hit.v * shading.n2.xyz);
        if !is_finite3(n_shade) {
            n_shade = n_geo;
        }
        if dot(n_shade, n_geo) < 0.0 {
            n_shade = -n_shade;
        }
        let to_world = frame_from_normal(n_shade);
        let wo = -ray.dir * to_world;
        let s = sample_lambert(material.base_color.xyz, wo, rng_next_2d(&rng));
        var wi = to_world * s.wi;
        // Where the shading normal tilts away from the geometric one, a sampled direction can
        // point below the surface: mirror it back above the geometric plane rather than let
        // it leak through (or end the path and lose its energy). The mirror map preserves
        // measure, so the sample keeps its weight.
        let below = dot(wi, n_geo);
        if below <= 0.0 {
            wi = normalize(wi - 2.0 * below * n_geo);
        }
        // A direction exactly in the plane (a measure-zero sample) would hit nothing useful;
        // tilt it off the surface rather than end the path and lose its energy.
        if dot(wi, n_geo) <= 0.0 {
            wi = normalize(wi + 1e-4 * n_geo);
        }
        throughput *= s.weight;
        if bounce >= RR_START_BOUNCE {
            let survive = min(max3(throughput), 1.0);
            if rng_next_f32(&rng) >= survive {
                break;
            }
            throughput /= survive;
        }
        let p = w * verts.p0.xyz + hit.u * verts.p1.xyz + hit.v * verts.p2.xyz;
        ray = Ray(offset_ray_origin(p, n_geo), wi, 3.0e38);
    }
    // A NaN or infinite sample would poison the pixel for good; drop it.
    return select(vec3f(0.0), sum, is_finite3(sum));
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let row = dispatch.row_start + id.y;
    if id.x >= frame.width || id.y >= dispatch.row_count || row >= frame.height {
        return;
    }
    let index = id.y * frame.width + id.x;
    let before = film[index];
    // Add sample by sample onto the stored sum, so that any batching gives the same bits.
    var acc = before.xyz;
    var rays = 0u;
    for (var s = 0u; s < dispatch.sample_count; s++) {
        acc += radiance(vec2u(id.x, row), dispatch.sample_start + s, &rays);
    }
    film[index] = vec4f(acc, before.w + f32(dispatch.sample_count));
    // 64-bit add: carry into the high word when the low word wraps.
    let old = atomicAdd(&ray_count[0], rays);
    if old > 0xffffffffu - rays {
        atomicAdd(&ray_count[1], 1u);
    }
}
