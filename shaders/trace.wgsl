//! The path tracing kernel: a dispatch adds one sample to the running sums of every pixel of a
//! band in the film (the invocations take pixels from a queue, see `main`), each invocation
//! running its paths to their ends; a batch of k samples is k dispatches. (A loop over samples
//! inside the invocation made results depend on the batch size: the compiler may generate
//! different code for different iterations, and path tracing amplifies any rounding
//! difference.) What a path does at each vertex is lib/path.wgsl's: next-event estimation
//! combined with a sample of the glTF material by multiple importance sampling, volumes,
//! the environment on escape, Russian roulette, and the sums (radiance, second moments, AOVs)
//! it adds to. The wavefront kernels (wavefront_*.wgsl) run the same paths in stages, to
//! measure that shape against this one.
#include "lib/path.wgsl"

// What changes between dispatches: the sample the pixels take, the band (its first row; the
// per-pixel film bindings start there) and the band's pixels this dispatch covers.
struct Dispatch {
    sample_index: u32,
    row_start: u32,
    // The most paths one invocation takes from the queue (see main).
    paths_per_invocation: u32,
    // The items (pixels of the band, in row order) this dispatch covers, [item_start,
    // item_end): the whole band, or a part of it where one sample of the band would take too
    // long for one submission (src/render/session.rs).
    item_start: u32,
    item_end: u32,
    // The work_queue counter this dispatch counts in: consecutive dispatches of a band
    // alternate (see `next_item`).
    slot: u32,
}

// Items of the band handed out so far, in two counters that a band's dispatches use in turn
// (see `next_item`); zero before the band's first dispatch.
@group(1) @binding(4) var<storage, read_write> work_queue: array<atomic<u32>, 2>;
var<immediate> dispatch: Dispatch;

// Traces the path's ray and scatters at what it hits, tracing the shadow ray of its light
// sample there and then.
fn path_bounce(state: PathState) -> PathState {
    var next = path_scatter(state, trace_closest(state.ray));
    if next.shadow.pending {
        let arrives = trace_shadow(next.shadow.ray);
        next.state.sum += next.shadow.contribution * arrives.xyz;
        next.state.rays += u32(arrives.w);
    }
    return next.state;
}

// The item (pixel of the band, in row order) of this dispatch's range that the band's queue
// hands out next and that takes samples, or `end` when every one has been handed out. The
// band's dispatch i counts in work_queue[i mod 2] (`dispatch.slot`) and zeroes the other
// counter, which dispatch i - 1 used and dispatch i + 1 will (each dispatch is ordered after
// the one before, and every one covers at least one item).
fn next_item(slot: u32, end: u32) -> u32 {
    var item = end;
    var searching = true;
    while searching {
        let taken = atomicAdd(&work_queue[slot], 1u);
        if taken == 0u {
            atomicStore(&work_queue[slot ^ 1u], 0u);
        }
        item = dispatch.item_start + taken;
        if item >= end {
            item = end;
            searching = false;
        } else {
            let pixel_index = (dispatch.row_start + item / frame.width) * frame.width + item % frame.width;
            searching = FEATURE_ADAPTIVE && (frame.flags & FLAG_ADAPTIVE) != 0u && active_mask[pixel_index] == 0u;
        }
    }
    return item;
}

// Paths are handed out from a queue: an invocation whose path ends takes the band's next
// pixel and starts its path, until every pixel of the dispatch's range has had its one
// sample. A CPU
// device runs eight invocations in lock step, and a batch of paths that start together lasts
// as long as its longest; with the queue no lane idles for long while another's path goes on
// (path regeneration, Novak et al. 2010). Each pixel's path is computed by the same code
// whichever invocation takes it, so the image does not depend on the order. An invocation
// takes its next path on the turn after its path ended. (Letting finished lanes wait for
// every other turn, so that the masked start and film code runs for several lanes at once,
// measured on lavapipe: 4% faster on the sky-lit outdoor scene and about 6% on the blob
// field, whose paths are short, but 9% slower on the Cornell box and 5% on Sponza. Switching
// between the two by each invocation's mean path length so far measured within noise of
// this on both the Cornell box and the blob field.)
@compute @workgroup_size(64, 1, 1)
fn main() {
    let end = dispatch.item_end;
    let slot = dispatch.slot;
    var st: PathState;
    var live = false;
    var rays = 0u;
    var taken = 0u;
    loop {
        if !live {
            // Every path taken before this turn has ended; the last one is not yet in the film.
            if taken > 0u {
                add_sample(st);
                rays += st.rays;
            }
            // Where the device stops long loops, one path per invocation (the host sets the
            // limit, see src/render/loop_probe.rs); else as many as the queue holds.
            if taken == dispatch.paths_per_invocation {
                break;
            }
            // The next pixel that takes samples, or none left: this invocation is done.
            let item = next_item(slot, end);
            if item >= end {
                break;
            }
            taken += 1u;
            let pixel = vec2u(item % frame.width, dispatch.row_start + item / frame.width);
            st = path_start(pixel, dispatch.sample_index);
            live = true;
        }
        if live {
            st = path_bounce(st);
            live = !st.done;
        }
    }
    count_rays(rays);
}
