//! What the wavefront kernels share (wavefront_generate, _extend, _shade and _shadow; see
//! src/harness/wavefront.rs for the host's loop). They run the paths of trace.wgsl split into
//! stages, each stage one dispatch over a queue of the paths that need it, with each path's
//! state stored in a device buffer between stages (Laine et al. 2013, "Megakernels
//! considered harmful"):
//!
//! - generate: every pixel of the band that takes samples starts its path: ray queue 0.
//! - extend: the closest hit of every queued path's ray; the path joins the queue of the
//!   material class it hit (class 0 for a miss).
//! - shade, once per class: `path_scatter` at that hit, in a kernel specialised to the
//!   class's material features; the path goes on the other ray queue unless it ended, and its
//!   light sample on the shadow queue.
//! - shadow: the shadow rays; unblocked ones add their contribution; ended paths add their
//!   sample to the film.
//!
//! The host records generate and then max_bounces + 1 rounds of extend, shade (per class) and
//! shadow for each sample, the round number in `dispatch.bounce`. The ray queues alternate by
//! round. Every stage's invocations step through their queue with the grid's stride, so the
//! host can dispatch one fixed grid without knowing the queue's length.
#include "path.wgsl"

// The immediates of every wavefront dispatch.
struct WavefrontDispatch {
    sample_index: u32,
    row_start: u32,
    row_count: u32,
    // The round: bounce b's rays are extended and shaded in round b.
    bounce: u32,
    // The material class a shade dispatch shades (its queue is FIRST_CLASS_QUEUE + it).
    material_class: u32,
    // How many classes there are.
    classes: u32,
}

// A path between stages: `PathState` in a form a storage buffer holds (no bools).
struct StoredPath {
    pixel: vec2u,
    sobol: Sampler,
    rng: Rng,
    // PATH_USES_SOBOL | PATH_DONE | the channel << PATH_CHANNEL_SHIFT
    flags: u32,
    ray: Ray,
    bounce: u32,
    throughput: vec3f,
    bsdf_pdf: f32,
    sum: vec3f,
    eta_scale: f32,
    absorption: vec3f,
    depth: f32,
    albedo: vec3f,
    rays: u32,
    normal: vec3f,
    cone_width: f32,
    cone_spread: f32,
    pass_distance: f32,
}

const PATH_USES_SOBOL: u32 = 1u;
const PATH_DONE: u32 = 2u;
// PathState.channel, two bits.
const PATH_CHANNEL_SHIFT: u32 = 2u;

// A shadow test waiting for the shadow stage.
struct StoredShadow {
    ray: Ray,
    contribution: vec3f,
}

// Queues by index in `queues` and `queue_lengths`: the ray queues are 0 and 1, then the
// shadow queue, then one per material class.
const SHADOW_QUEUE: u32 = 2u;
const FIRST_CLASS_QUEUE: u32 = 3u;

var<immediate> dispatch: WavefrontDispatch;
// Per pixel of the band (the path's index is its pixel's in the band): its path,
// the closest hit of its ray, its pending shadow test.
@group(1) @binding(5) var<storage, read_write> paths: array<StoredPath>;
@group(1) @binding(6) var<storage, read_write> hits: array<Hit>;
@group(1) @binding(7) var<storage, read_write> shadows: array<StoredShadow>;
// The queues of path indices, each as long as the band has pixels.
@group(1) @binding(8) var<storage, read_write> queues: array<u32>;
// How many paths each queue holds. Zero before the band's first dispatch; each is zeroed in
// a later stage than the last one that reads it, before the next one that fills it: the
// shadow queue by extend, a round's ray queue and the class queues by that round's shadow.
@group(1) @binding(9) var<storage, read_write> queue_lengths: array<atomic<u32>>;
// Per material: its class (src/harness/wavefront.rs groups materials by the features their
// shading needs).
@group(1) @binding(10) var<storage, read> material_class: array<u32>;

fn band_pixels() -> u32 {
    return dispatch.row_count * frame.width;
}

// The ray queue this round's extend and shade read; shade fills the other one.
fn ray_queue() -> u32 {
    return dispatch.bounce & 1u;
}

fn queue_push(queue: u32, path: u32) {
    let slot = atomicAdd(&queue_lengths[queue], 1u);
    queues[queue * band_pixels() + slot] = path;
}

fn queued_path(queue: u32, slot: u32) -> u32 {
    return queues[queue * band_pixels() + slot];
}

fn store_path(st: PathState) -> StoredPath {
    var flags = 0u;
    if st.rng.use_sobol {
        flags |= PATH_USES_SOBOL;
    }
    if st.done {
        flags |= PATH_DONE;
    }
    flags |= st.channel << PATH_CHANNEL_SHIFT;
    return StoredPath(st.pixel, st.rng.sobol, st.rng.rng, flags, st.ray, st.bounce, st.throughput,
        st.bsdf_pdf, st.sum, st.eta_scale, st.absorption, st.depth, st.albedo, st.rays, st.normal,
        st.cone_width, st.cone_spread, st.pass_distance);
}

fn load_path(s: StoredPath) -> PathState {
    var st: PathState;
    st.pixel = s.pixel;
    st.rng = PathSampler(s.sobol, s.rng, (s.flags & PATH_USES_SOBOL) != 0u);
    st.ray = s.ray;
    st.bounce = s.bounce;
    st.throughput = s.throughput;
    st.sum = s.sum;
    st.bsdf_pdf = s.bsdf_pdf;
    st.absorption = s.absorption;
    st.eta_scale = s.eta_scale;
    st.albedo = s.albedo;
    st.normal = s.normal;
    st.depth = s.depth;
    st.rays = s.rays;
    st.cone_width = s.cone_width;
    st.cone_spread = s.cone_spread;
    st.pass_distance = s.pass_distance;
    st.channel = (s.flags >> PATH_CHANNEL_SHIFT) & 3u;
    st.done = (s.flags & PATH_DONE) != 0u;
    return st;
}
