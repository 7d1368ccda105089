//! One path of the path tracer, a vertex at a time, shared by the kernels that run paths
//! (trace.wgsl runs each path to its end in one invocation; the wavefront kernels run it in
//! stages). Paths are iterative (no recursion): at every vertex a light is sampled
//! (next-event estimation) and combined with a sample of the glTF material
//! (lib/gltf_layers.wgsl: clearcoat and sheen over the BSDF of lib/gltf_bsdf.wgsl) by multiple
//! importance sampling with the power heuristic (Veach 1997, ch. 9); inside volumes light is
//! absorbed by Beer-Lambert; the environment (a map, importance sampled as one of the lights,
//! or a constant background) is added on escape; Russian roulette starts at the third bounce
//! (pbrt-v4 ch. 13). Materials are evaluated at each hit by `surface_at` (lib/surface.wgsl) and
//! handed to the BSDF in the shading frame of the side the ray arrived from
//! (lib/shading_frame.wgsl). Besides the radiance sum a path's sample adds to the per-channel
//! second moment (for noise estimates and adaptive sampling) and, when asked, to first-hit
//! AOVs (albedo, normal, depth).
//!
//! Smooth thin walls (window panes; gltf_bsdf.wgsl's pass_through) pass light straight
//! through: at such a hit the path either passes (a vertex that samples no light and keeps its
//! ray's direction and bsdf_pdf, counted as a bounce as the glass vertex it replaces was) or
//! scatters by the BSDF without the pass, chosen by the pass's share of the weight; shadow
//! rays pass such walls with the same weight (`trace_shadow`), so next-event estimation and
//! the paths that find a light behind a window estimate the same thing, and MIS weighs them
//! with the light's pdf from the vertex that sampled the direction (`pass_distance`).
//!
//! A dispersive volume (KHR_materials_dispersion) bends each colour by its own index: at its
//! boundary the path keeps one colour channel, picked by the channel's share of the
//! throughput, which then carries the weight of all three (so each channel's estimate stays
//! unbiased), and every dispersive boundary it meets from there on takes that channel's index
//! (`dispersed_surface`). Materials without dispersion never pick, so they render as before.
//!
//! Here: the frame parameters and the film, the path's state and sampler, `path_start` (the
//! camera ray), `path_scatter` (one vertex), `trace_shadow` and `add_sample`. Tracing is the
//! caller's: `path_scatter` takes the closest hit of the path's ray and hands back the shadow
//! ray it wants traced. A kernel that includes this file declares `dispatch`, with the band's first
//! row in `dispatch.row_start` (the film bindings start there).
#include "scene.wgsl"
#include "surface.wgsl"
#include "rng.wgsl"
#include "bvh.wgsl"
#include "camera.wgsl"
#include "gltf_layers.wgsl"
#include "shading_frame.wgsl"
#include "offset.wgsl"
#include "lights.wgsl"
#include "sobol.wgsl"
#include "features.wgsl"
#include "ray_cone.wgsl"

// FrameParams.flags bits.
const FLAG_AOVS: u32 = 1u;
const FLAG_ADAPTIVE: u32 = 2u;
const FLAG_SOBOL: u32 = 4u;
// Camera rays that escape see black instead of the environment (it still lights the scene).
const FLAG_ENV_HIDDEN: u32 = 8u;
// The specification's single-scattering BSDF (PbrParams.energy_compensation 0).
const FLAG_NO_ENERGY_COMPENSATION: u32 = 16u;
// Every texture reads its base level (no ray cones, no mip maps).
const FLAG_NO_TEXTURE_LOD: u32 = 32u;

// FrameParams.sampling: how paths find light.
const SAMPLING_MIS: u32 = 0u;
const SAMPLING_BSDF: u32 = 1u;
const SAMPLING_LIGHT: u32 = 2u;

struct FrameParams {
    camera_origin: vec4f,
    camera_right: vec4f,
    camera_up: vec4f,
    camera_forward: vec4f,
    // rgb: radiance of the constant environment (used when there is no environment map).
    background: vec4f,
    width: u32,
    height: u32,
    max_bounces: u32,
    seed: u32,
    flags: u32,
    light_count: u32,
    sampling: u32,
    // > 0: the most any channel of one sample may contribute (biased firefly control).
    clamp: f32,
    env: Environment,
}

// Group 0 holds what is the same for every band, bound once per render: the scene (its
// bindings are declared by the libraries), these frame parameters, the adaptive mask and the
// ray counter. Group 1 holds each band's slice of the film (and what the kernel keeps per
// band besides).
@group(0) @binding(4) var<storage, read> frame: FrameParams;
// Per pixel of the whole image, with FLAG_ADAPTIVE: 0 = converged, skip.
@group(0) @binding(9) var<storage, read> active_mask: array<u32>;
// Rays traced, as a 64-bit count: [0] low word, [1] high word (for rays/s in the summary).
@group(0) @binding(10) var<storage, read_write> ray_count: array<atomic<u32>, 2>;
// Per pixel of this band: rgb = sum of sample radiance, a = number of samples.
@group(1) @binding(0) var<storage, read_write> film: array<vec4f>;
// Per pixel of this band: rgb = sum of squared sample radiance (w unused).
@group(1) @binding(1) var<storage, read_write> moments: array<vec4f>;
// Per pixel of this band, with FLAG_AOVS: rgb = sum of first-hit albedo, a = sum of depth.
@group(1) @binding(2) var<storage, read_write> aov_albedo_depth: array<vec4f>;
// Per pixel of this band, with FLAG_AOVS: xyz = sum of first-hit shading normals.
@group(1) @binding(3) var<storage, read_write> aov_normal: array<vec4f>;

// Russian roulette starts once this many scattering events have happened.
const RR_START_BOUNCE: u32 = 2u;

// The power heuristic with beta = 2 (Veach 1997, eq. 9.13) for one sample of each strategy.
fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let a = pdf_a * pdf_a;
    let b = pdf_b * pdf_b;
    return select(0.0, a / (a + b), a + b > 0.0);
}

fn max3(v: vec3f) -> f32 {
    return max(v.x, max(v.y, v.z));
}

fn is_finite3(v: vec3f) -> bool {
    // NaN fails every comparison; the bound excludes infinities.
    return all(abs(v) <= vec3f(3.0e38));
}

// The random numbers of one path sample: Owen-scrambled Sobol (FLAG_SOBOL) or the PCG stream.
// Dimension layout (one dimension per call): 2D pixel jitter; 2D lens sample (only with a
// thin lens); then at every vertex that
// scatters: 1D light choice and 2D light sample (when lights are sampled), 1D BSDF lobe
// choice and 2D BSDF sample, and from the third bounce on 1D Russian roulette.
struct PathSampler {
    sobol: Sampler,
    rng: Rng,
    use_sobol: bool,
}

// A kernel with one sampler's feature only sets up and runs that one.
fn path_sampler(pixel: u32, sample_index: u32) -> PathSampler {
    var s: PathSampler;
    s.use_sobol = (frame.flags & FLAG_SOBOL) != 0u;
    if FEATURE_SOBOL {
        s.sobol = sampler_for_sample(pixel, sample_index, frame.seed);
    }
    if FEATURE_INDEPENDENT {
        s.rng = rng_for_sample(pixel, sample_index, frame.seed);
    }
    return s;
}

// The run-time choice, where the kernel has both samplers.
fn uses_sobol(s: ptr<function, PathSampler>) -> bool {
    return FEATURE_SOBOL && (!FEATURE_INDEPENDENT || (*s).use_sobol);
}

// The generators work on local copies: naga 31's SPIR-V writer fails on pointers to members
// reached through a pointer parameter.
fn next_1d(s: ptr<function, PathSampler>) -> f32 {
    if uses_sobol(s) {
        var sobol = (*s).sobol;
        let value = sampler_next_1d(&sobol);
        (*s).sobol = sobol;
        return value;
    }
    var rng = (*s).rng;
    let value = rng_next_f32(&rng);
    (*s).rng = rng;
    return value;
}

fn next_2d(s: ptr<function, PathSampler>) -> vec2f {
    if uses_sobol(s) {
        var sobol = (*s).sobol;
        let value = sampler_next_2d(&sobol);
        (*s).sobol = sobol;
        return value;
    }
    var rng = (*s).rng;
    let value = rng_next_2d(&rng);
    (*s).rng = rng;
    return value;
}

// What a ray leaving the scene in direction `dir` brings back, weighted against next-event
// estimation having sampled the environment map when a BSDF sample (pdf bsdf_pdf) found it.
// bsdf_pdf 0 marks the camera's ray (also after passes through thin walls): no light was
// sampled before it.
fn escaped_radiance(dir: vec3f, bsdf_pdf: f32, use_lights: bool) -> vec3f {
    let from_camera = bsdf_pdf <= 0.0;
    if from_camera && (frame.flags & FLAG_ENV_HIDDEN) != 0u {
        return vec3f(0.0);
    }
    if !FEATURE_ENVIRONMENT_MAP || frame.env.width == 0u {
        return frame.background.xyz;
    }
    var weight = 1.0;
    if !from_camera && use_lights && frame.env.pmf > 0.0 {
        if frame.sampling == SAMPLING_LIGHT {
            weight = 0.0;
        } else {
            weight = power_heuristic(bsdf_pdf, frame.env.pmf * env_pdf(frame.env, dir));
        }
    }
    return env_radiance(frame.env, dir) * weight;
}

// One path in flight: everything a bounce reads from the bounces before it.
struct PathState {
    pixel: vec2u,
    rng: PathSampler,
    ray: Ray,
    bounce: u32,
    throughput: vec3f,
    // Radiance gathered so far.
    sum: vec3f,
    // Solid-angle pdf of the BSDF sample that produced `ray` (0: camera ray, no MIS), kept
    // through passes: a pass goes on along the sampled direction.
    bsdf_pdf: f32,
    // How far the sampled direction has gone through thin walls (passes) before `ray` starts:
    // what a light found at the end is away from the vertex that sampled it.
    pass_distance: f32,
    // Absorption coefficient of the volume the ray travels through (KHR_materials_volume;
    // zero outside every volume). Volumes do not nest: leaving one returns to the outside.
    absorption: vec3f,
    // Product of eta^2 over the refractions so far: transmitted radiance is scaled by 1/eta^2,
    // which Russian roulette must not mistake for lost energy (pbrt-v4's etaScale).
    eta_scale: f32,
    // First hit: base colour, world-space shading normal facing the camera, distance from
    // the camera. All zero when the camera ray escapes.
    albedo: vec3f,
    normal: vec3f,
    depth: f32,
    rays: u32,
    // The ray's cone, for texture filtering: its width where the ray starts and the angle it
    // widens by per unit of distance (lib/ray_cone.wgsl). Only kept in kernels with textures.
    cone_width: f32,
    cone_spread: f32,
    // The colour channel the path follows since it met a dispersive volume (0 red, 1 green,
    // 2 blue; its throughput is zero in the others), ALL_CHANNELS before.
    channel: u32,
    // The path has ended; its sample is ready.
    done: bool,
}

const ALL_CHANNELS: u32 = 3u;

// A path of sample `sample_index` through `pixel`, with its camera ray.
fn path_start(pixel: vec2u, sample_index: u32) -> PathState {
    var st: PathState;
    st.pixel = pixel;
    var rng = path_sampler(pixel.y * frame.width + pixel.x, sample_index);
    let size = vec2u(frame.width, frame.height);
    let camera = Camera(frame.camera_origin, frame.camera_right, frame.camera_up, frame.camera_forward);
    let jitter = next_2d(&rng);
    // The lens takes the next dimension only where there is one, so pinhole renders keep
    // their sample sequence.
    var lens = vec2f(0.0);
    if camera_has_lens(camera) {
        lens = next_2d(&rng);
    }
    st.ray = camera_ray(camera, pixel, size, jitter, lens);
    let cone = camera_cone(camera, size);
    st.cone_width = cone.x;
    st.cone_spread = cone.y;
    st.rng = rng;
    st.bounce = 0u;
    st.throughput = vec3f(1.0);
    st.sum = vec3f(0.0);
    st.bsdf_pdf = 0.0;
    st.pass_distance = 0.0;
    st.absorption = vec3f(0.0);
    st.eta_scale = 1.0;
    st.albedo = vec3f(0.0);
    st.normal = vec3f(0.0);
    st.depth = 0.0;
    st.rays = 0u;
    st.channel = ALL_CHANNELS;
    st.done = false;
    return st;
}

// The path, ended.
fn path_ended(state: PathState, rng: PathSampler) -> PathState {
    var st = state;
    st.rng = rng;
    st.done = true;
    return st;
}

// The shadow ray of a vertex's next-event estimate and what it adds to the path's sum if it
// reaches the light unblocked.
struct ShadowTest {
    ray: Ray,
    contribution: vec3f,
    // There is a ray to trace: a light sample that the BSDF does not give zero.
    pending: bool,
}

// A path after one vertex, and its shadow test. The caller traces the shadow ray and adds the
// contribution before the path's next vertex (or its end) adds anything: the sum is then the
// same as if the test had been made in place.
struct Scattered {
    state: PathState,
    shadow: ShadowTest,
}

fn scattered(st: PathState, shadow: ShadowTest) -> Scattered {
    return Scattered(st, shadow);
}

// The geometric normal of the triangle hit, in world space, counter-clockwise as wound (a
// mirroring instance reverses the winding its mesh was written with).
fn hit_geometric_normal(hit: Hit, verts: TriangleVerts) -> vec3f {
    var ng = normalize(cross(verts.p1.xyz - verts.p0.xyz, verts.p2.xyz - verts.p0.xyz));
    if FEATURE_INSTANCES && hit.inst != NO_INSTANCE {
        ng *= instance_handedness(instance_record(hit.inst));
    }
    return ng;
}

fn hit_point(hit: Hit, verts: TriangleVerts) -> vec3f {
    let w = 1.0 - hit.u - hit.v;
    return w * verts.p0.xyz + hit.u * verts.p1.xyz + hit.v * verts.p2.xyz;
}

// The shading normal at a hit on the side n_geo (the geometric normal on the side the ray
// arrived from, `side` +1 for the front face): the surface's normal on that side, the
// geometric one where it is not finite, tilted to face -dir.
fn hit_shading_normal(surface_normal: vec3f, n_geo: vec3f, side: f32, dir: vec3f) -> vec3f {
    var n_shade = surface_normal * side;
    if !is_finite3(n_shade) {
        n_shade = n_geo;
    }
    if dot(n_shade, n_geo) < 0.0 {
        n_shade = -n_shade;
    }
    return facing_shading_normal(n_shade, -dir);
}

// Whether a hit on triangle prim may pass light straight through (a thin transmissive
// wall): such a hit reads its textures' base level, the level shadow rays read, so that the
// path and the shadow rays agree on the pass (pass_through_weight).
fn hit_may_pass(prim: u32) -> bool {
    if !FEATURE_PASS_THROUGH {
        return false;
    }
    let m = materials[triangle_material(prim)];
    let thin = m.thickness <= 0.0 || ((m.texture_mask >> SLOT_THICKNESS) & 1u) != 0u;
    return m.transmission > 0.0 && thin;
}

// The weight of a pass of `ray` through what it hit: material_pass_through (gltf_layers.wgsl)
// in the shading frame path_scatter sets up there, at the textures' base level; 0 where the
// surface is not a smooth thin wall.
fn pass_through_weight(hit: Hit, ray: Ray) -> vec3f {
    let verts = hit_verts(hit);
    let ng = hit_geometric_normal(hit, verts);
    let surface = surface_at(hit.prim, hit.inst, hit.u, hit.v, ng, NO_FOOTPRINT);
    if FEATURE_UNLIT && (surface.flags & MATERIAL_UNLIT) != 0u {
        return vec3f(0.0);
    }
    let front = dot(ray.dir, ng) < 0.0;
    let side = select(-1.0, 1.0, front);
    let n_shade = hit_shading_normal(surface.normal, ng * side, side, ray.dir);
    let to_world = frame_from_normal(n_shade);
    let material = pbr_params(surface, to_world, side, front, true);
    return material_pass_through(material, -ray.dir * to_world);
}

// The most thin walls a shadow ray passes through; behind more it counts as blocked.
const SHADOW_PASS_LIMIT: u32 = 8u;

// The fraction of light that arrives along shadow ray `ray`: 0 where something blocks it,
// else the product of the weights of the passes through the smooth thin walls it crosses
// (the same weights a path that crosses them takes). w: the rays traced beyond the first.
// The first traversal takes any hit: most shadow rays meet nothing, or something opaque
// that blocks them wherever it is. Only one that met a thin wall walks the walls from the
// origin, nearest first. Both kinds of traversal go through one call, so the kernel carries
// one copy of it: the driver inlines every call site.
fn trace_shadow(ray: Ray) -> vec4f {
    if !FEATURE_PASS_THROUGH {
        return select(vec4f(1.0, 1.0, 1.0, 0.0), vec4f(0.0), trace_any(ray));
    }
    var segment = ray;
    var transmittance = vec3f(1.0);
    for (var i = 0u; i <= SHADOW_PASS_LIMIT + 1u; i++) {
        let hit = bvh_traverse(segment, i == 0u);
        if hit.prim == BVH_MISS {
            return vec4f(transmittance, f32(i));
        }
        if i == 0u {
            if !hit_may_pass(hit.prim) {
                return vec4f(0.0);
            }
            continue;
        }
        var through = vec3f(0.0);
        if i <= SHADOW_PASS_LIMIT && hit_may_pass(hit.prim) {
            through = pass_through_weight(hit, segment);
        }
        if !any(through > vec3f(0.0)) {
            return vec4f(0.0, 0.0, 0.0, f32(i));
        }
        transmittance *= through;
        // On from the far side, as a path that passes the wall goes on.
        let verts = hit_verts(hit);
        let ng = hit_geometric_normal(hit, verts);
        let far_side = select(ng, -ng, dot(segment.dir, ng) < 0.0);
        segment = Ray(offset_ray_origin(hit_point(hit, verts), far_side), segment.dir, segment.tmax - hit.t);
    }
    return vec4f(0.0, 0.0, 0.0, f32(SHADOW_PASS_LIMIT + 1u));
}

// A path's throughput and channel after it meets a dispersive surface (`dispersed_surface`).
struct ChannelChoice {
    throughput: vec3f,
    channel: u32,
}

// Channel c with probability throughput_c / total (u uniform in [0, 1)), carrying
// throughput_c / that probability = total, so that each channel's expectation is unchanged.
fn choose_channel(throughput: vec3f, u: f32) -> ChannelChoice {
    let total = throughput.x + throughput.y + throughput.z;
    let x = u * total;
    var c = 0u;
    if x >= throughput.x {
        c = 1u;
    }
    if x >= throughput.x + throughput.y {
        c = 2u;
    }
    // Rounding can put x at the end of the range, past the last channel with weight.
    if c == 2u && throughput.z <= 0.0 {
        c = 1u;
    }
    if c == 1u && throughput.y <= 0.0 {
        c = 0u;
    }
    var one_channel = vec3f(0.0);
    one_channel[c] = total;
    return ChannelChoice(one_channel, c);
}

// A path at a surface and what it carries there, after dispersion (see the header).
struct DispersedSurface {
    surface: Surface,
    throughput: vec3f,
    channel: u32,
    rng: PathSampler,
}

// The surface of triangle prim as the path sees it: a transmissive volume boundary with a
// dispersion (KHR_materials_dispersion; thin walls do not bend light, so they do not disperse)
// takes the index of the path's channel, which a path with all three picks here.
fn dispersed_surface(surface: Surface, prim: u32, throughput: vec3f, channel: u32, sampler: PathSampler) -> DispersedSurface {
    var out = DispersedSurface(surface, throughput, channel, sampler);
    if !FEATURE_DISPERSION {
        return out;
    }
    let iors = materials[triangle_material(prim)].dispersion;
    if iors.w > 0.0 && surface.transmission > 0.0 && surface.thickness > 0.0 {
        if channel == ALL_CHANNELS {
            var rng = sampler;
            let choice = choose_channel(throughput, next_1d(&rng));
            out.throughput = choice.throughput;
            out.channel = choice.channel;
            out.rng = rng;
        }
        out.surface.ior = iors[out.channel];
    }
    return out;
}

// The path after a vertex at `bounce`: Russian roulette from RR_START_BOUNCE on, then `ray`
// next, or the end.
fn path_continued(state: PathState, throughput: vec3f, ray: Ray, bounce: u32, sampler: PathSampler) -> PathState {
    var st = state;
    var rng = sampler;
    var weight = throughput;
    if bounce >= RR_START_BOUNCE {
        let survive = min(max3(weight) * st.eta_scale, 1.0);
        if next_1d(&rng) >= survive {
            return path_ended(st, rng);
        }
        weight /= survive;
    }
    st.throughput = weight;
    st.ray = ray;
    st.bounce = bounce + 1u;
    st.rng = rng;
    return st;
}

// Scatters the path at `hit`, what its ray found: light found there is added to the sum, a
// light is sampled (the shadow test is handed back), and the next ray is set up, or the path
// ends (`done`). (By value, with the sampler in a local variable: naga 31's SPIR-V writer
// fails on pointers to struct members.)
fn path_scatter(state: PathState, hit: Hit) -> Scattered {
    var st = state;
    var rng = st.rng;
    let ray = st.ray;
    let bounce = st.bounce;
    var throughput = st.throughput;
    let bsdf_pdf = st.bsdf_pdf;
    let absorption = st.absorption;
    let use_lights = frame.light_count > 0u && frame.sampling != SAMPLING_BSDF;
    var shadow: ShadowTest;
    shadow.pending = false;
    st.rays += 1u;
    if hit.prim == BVH_MISS {
        // A ray that escapes from inside a volume left a mesh that was not closed: it is
        // not attenuated (its length is unbounded).
        st.sum += throughput * escaped_radiance(ray.dir, bsdf_pdf, use_lights);
        return scattered(path_ended(st, rng), shadow);
    }
    if FEATURE_TRANSMISSION && any(absorption > vec3f(0.0)) {
        throughput *= exp(-absorption * (hit.t * length(ray.dir)));
    }
    let verts = hit_verts(hit);
    let ng = hit_geometric_normal(hit, verts);
    // The ray cone's width at the hit, and the footprint it makes on the triangle.
    var cone_width = 0.0;
    var log2_footprint = NO_FOOTPRINT;
    if FEATURE_TEXTURES && (frame.flags & FLAG_NO_TEXTURE_LOD) == 0u {
        cone_width = st.cone_width + st.cone_spread * (hit.t * length(ray.dir));
        if !hit_may_pass(hit.prim) {
            log2_footprint = cone_log2_footprint(cone_width, ray.dir, ng, verts);
        }
    }
    let surface = surface_at(hit.prim, hit.inst, hit.u, hit.v, ng, log2_footprint);
    let front = dot(ray.dir, ng) < 0.0;
    // Emission is one-sided: only the counter-clockwise face emits. Found by a BSDF
    // sample, it is weighted against next-event estimation having found it.
    if FEATURE_AREA_LIGHTS && front && any(surface.emission > vec3f(0.0)) {
        var weight = 1.0;
        if bsdf_pdf > 0.0 && use_lights {
            if frame.sampling == SAMPLING_LIGHT {
                weight = 0.0;
            } else {
                // From the vertex that sampled the direction: sampled directions are unit
                // vectors, so t is a distance.
                let rows = light_rows(frame.light_count, frame.env);
                let light_pdf = light_pdf_of_hit(rows, hit.prim, ray.dir, st.pass_distance + hit.t);
                weight = power_heuristic(bsdf_pdf, light_pdf);
            }
        }
        st.sum += throughput * surface.emission * weight;
    }
    // Unlit (KHR_materials_unlit): the surface shows its base colour and scatters nothing.
    if FEATURE_UNLIT && (surface.flags & MATERIAL_UNLIT) != 0u {
        st.sum += throughput * surface.base_color;
        if FEATURE_AOVS && bounce == 0u {
            st.albedo = surface.base_color;
            st.normal = select(-ng, ng, front);
            st.depth = hit.t * length(ray.dir);
        }
        return scattered(path_ended(st, rng), shadow);
    }
    // Every surface scatters on both sides: work on the side the ray came from.
    let side = select(-1.0, 1.0, front);
    let n_geo = ng * side;
    let n_shade = hit_shading_normal(surface.normal, n_geo, side, ray.dir);
    let p = hit_point(hit, verts);
    if FEATURE_AOVS && bounce == 0u {
        st.albedo = surface.base_color;
        st.normal = n_shade;
        // Distance from the pinhole, or from the view plane of an orthographic camera.
        let orthographic = frame.camera_forward.w > 0.0;
        let plane_depth = dot(p - frame.camera_origin.xyz, frame.camera_forward.xyz);
        st.depth = select(distance(p, frame.camera_origin.xyz), plane_depth, orthographic);
    }
    if bounce >= frame.max_bounces {
        return scattered(path_ended(st, rng), shadow);
    }
    let dispersed = dispersed_surface(surface, hit.prim, throughput, st.channel, rng);
    throughput = dispersed.throughput;
    st.channel = dispersed.channel;
    rng = dispersed.rng;
    let to_world = frame_from_normal(n_shade);
    let wo = -ray.dir * to_world;
    let energy_compensation = (frame.flags & FLAG_NO_ENERGY_COMPENSATION) == 0u;
    let material = pbr_params(dispersed.surface, to_world, side, front, energy_compensation);
    // A smooth thin wall: the light it transmits passes straight through, a vertex that
    // neither samples a light nor a direction (the path goes on along its ray, its bsdf_pdf
    // kept for the MIS weight of what it finds). It is chosen by a share of its weight; the
    // rest of the time the wall scatters by the BSDF, which leaves the pass out.
    if FEATURE_PASS_THROUGH && material.pass_through != 0u {
        let through = material_pass_through(material, wo);
        let chance = material_pass_probability(material, wo, through);
        if chance > 0.0 {
            if next_1d(&rng) < chance {
                if FEATURE_TEXTURES {
                    st.cone_width = cone_width;
                }
                st.pass_distance += hit.t * length(ray.dir);
                let beyond = Ray(offset_ray_origin(p, -n_geo), ray.dir, 3.0e38);
                return scattered(path_continued(st, throughput * (through / chance), beyond, bounce, rng), shadow);
            }
            throughput /= 1.0 - chance;
        }
    }
    if use_lights {
        // Next-event estimation: one light, chosen by power, tested with a shadow ray.
        let choice = next_1d(&rng);
        let rows = light_rows(frame.light_count, frame.env);
        let ls = sample_light(rows, choose_light(rows, choice), p, next_2d(&rng), frame.env);
        let wi_local = ls.wi * to_world;
        let cos_geo = dot(ls.wi, n_geo);
        // The shading and the geometric normal must agree on the side wi is on.
        if ls.pdf > 0.0 && wi_local.z * cos_geo > 0.0 {
            let f = material_eval(material, wo, wi_local);
            // Stop just short of the light so its own triangle does not shadow it.
            let shadow_origin = offset_ray_origin(p, select(-n_geo, n_geo, cos_geo > 0.0));
            let shadow_ray = Ray(shadow_origin, ls.wi, ls.distance * (1.0 - 1e-4));
            st.rays += 1u;
            if any(f > vec3f(0.0)) {
                var weight = 1.0;
                if !ls.is_delta && frame.sampling == SAMPLING_MIS {
                    weight = power_heuristic(ls.pdf, material_pdf(material, wo, wi_local));
                }
                // Beer-Lambert along the shadow ray through the volume it travels in: the
                // path's own where it stays on wo's side or crosses a thin wall, else the one
                // across this surface's boundary (entered through its front, left through
                // its back).
                var shadow_absorption = absorption;
                if FEATURE_TRANSMISSION && wi_local.z < 0.0 && material.thin_walled == 0u {
                    shadow_absorption = select(vec3f(0.0), volume_absorption(surface), front);
                }
                let transmittance = exp(-shadow_absorption * ls.distance);
                shadow.ray = shadow_ray;
                shadow.contribution = throughput * transmittance * f * abs(wi_local.z) * ls.value * (weight / ls.pdf);
                shadow.pending = true;
            }
        }
    }
    let u_lobe = next_1d(&rng);
    let s = material_sample(material, wo, u_lobe, next_2d(&rng));
    if s.pdf <= 0.0 {
        return scattered(path_ended(st, rng), shadow);
    }
    let wi = onto_side(to_world * s.wi, s.wi.z, n_geo);
    let origin = offset_ray_origin(p, select(-n_geo, n_geo, s.wi.z > 0.0));
    throughput *= s.weight;
    // Crossing the boundary of a volume: entering through its front face, leaving through
    // its back face (a thin-walled surface bounds none). Diffuse transmission crosses it too.
    // Its lobe does not scale radiance by 1 / eta^2, so eta_scale is then only an estimate
    // for Russian roulette, which stays unbiased for any survival probability; entering and
    // leaving cancel in it whichever lobes crossed.
    if FEATURE_TRANSMISSION && s.wi.z < 0.0 && material.thin_walled == 0u {
        st.absorption = select(vec3f(0.0), volume_absorption(surface), front);
        st.eta_scale *= material.eta * material.eta;
    }
    st.bsdf_pdf = s.pdf;
    st.pass_distance = 0.0;
    if FEATURE_TEXTURES {
        st.cone_width = cone_width;
        st.cone_spread = cone_spread_after(st.cone_spread, s.pdf);
    }
    return scattered(path_continued(st, throughput, Ray(origin, wi, 3.0e38), bounce, rng), shadow);
}

// The path's sample radiance: a NaN or infinite sample would poison the pixel for good, so it
// is dropped; with a clamp, scaled (not clipped, so the sample keeps its colour).
fn path_radiance(st: PathState) -> vec3f {
    var radiance = select(vec3f(0.0), st.sum, is_finite3(st.sum));
    if frame.clamp > 0.0 {
        radiance *= min(1.0, frame.clamp / max(max3(radiance), 1e-30));
    }
    return radiance;
}

// Adds a finished path's sample to its pixel's sums. Each pixel takes one path per dispatch,
// and each dispatch adds onto the stored sums, so the sums are the same however the
// dispatches are grouped into batches.
fn add_sample(st: PathState) {
    let index = (st.pixel.y - dispatch.row_start) * frame.width + st.pixel.x;
    let radiance = path_radiance(st);
    let before = film[index];
    film[index] = vec4f(before.xyz + radiance, before.w + 1.0);
    moments[index] = vec4f(moments[index].xyz + radiance * radiance, 0.0);
    if FEATURE_AOVS && (frame.flags & FLAG_AOVS) != 0u {
        aov_albedo_depth[index] += vec4f(st.albedo, st.depth);
        aov_normal[index] = vec4f(aov_normal[index].xyz + st.normal, 0.0);
    }
}

// Adds `rays` to the render's ray count, once per invocation (an atomic per path would
// cost more than it counts).
fn count_rays(rays: u32) {
    if rays > 0u {
        // 64-bit add: carry into the high word when the low word wraps.
        let old = atomicAdd(&ray_count[0], rays);
        if old > 0xffffffffu - rays {
            atomicAdd(&ray_count[1], 1u);
        }
    }
}
