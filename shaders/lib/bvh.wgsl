#include "scene.wgsl"
#include "features.wgsl"
// BVH traversal and the watertight ray/triangle test: the GPU twin of src/bvh (ray.rs,
// triangle.rs, traverse.rs). Every arithmetic step follows the Rust code in the same order, so
// the CPU traversal is an oracle for this one. tri_verts is in BVH leaf order, so hits name
// leaf-order triangle indices.
//
// Alpha-tested triangles (glTF alphaMode MASK or BLEND; TriangleVerts.p0.w = 1) count as hit
// only where `alpha_accepts(prim, u, v, ray)` says so. That function comes from the kernel's
// other includes: surface.wgsl provides the real test (it reads the material's textures), and
// a kernel without surface bindings includes alpha_opaque.wgsl, which accepts every hit (the
// CPU oracle in src/bvh knows no alpha either). Opaque triangles (p0.w = 0) cost one compare
// of a value already loaded where the kernel has the test at all; FEATURE_ALPHA_TEST = false
// (features.wgsl) compiles it out, for scenes without alpha-tested triangles: a CPU device
// runs the masked alpha test (texture lookups included) for every candidate hit even when no
// lane needs it, so it must be absent.

// A ray segment: points origin + t * dir with 0 < t < tmax. dir need not be normalised.
struct Ray {
    origin: vec3f,
    dir: vec3f,
    tmax: f32,
}

// prim: the leaf-order index of the triangle hit, or BVH_MISS (then t is the ray's tmax).
// inst: the instance hit (top-level leaf order), NO_INSTANCE in a one-level scene. The hit
// point is (1 - u - v) * p0 + u * p1 + v * p2, in the instance's mesh space.
struct Hit {
    t: f32,
    u: f32,
    v: f32,
    prim: u32,
    inst: u32,
}

const BVH_MISS: u32 = 0xffffffffu;

// The vertices of the triangle hit, in world space (p0.w as stored).
fn hit_verts(hit: Hit) -> TriangleVerts {
    var v = triangle_verts(hit.prim);
    if FEATURE_INSTANCES && hit.inst != NO_INSTANCE {
        let record = instance_record(hit.inst);
        v.p0 = vec4f(instance_point(record, v.p0.xyz), v.p0.w);
        v.p1 = vec4f(instance_point(record, v.p1.xyz), v.p1.w);
        v.p2 = vec4f(instance_point(record, v.p2.xyz), v.p2.w);
    }
    return v;
}

// Entries in the traversal stack. The builder bounds paths to 60 nodes and nearest-first
// traversal defers at most one child per level, so the stack cannot overflow.
const BVH_STACK_SIZE: u32 = 64u;

// How many of the stack's top entries are kept in registers, as an array indexed by constants
// only (push and pop shift it): a CPU device runs a load or store at a varying index of a
// private array as one masked scalar access per lane, while the shifts are vector moves.
// Entries below them go to a private array, which only rays with more deferred children than
// this touch. (The shifts list the entries, so changing this is a type error until they
// match.) Measured on lavapipe against the whole stack in the private array: 2-4% faster on
// the Cornell box, the same on Sponza (deep trees, so spills); 8 was no faster than 4. Since
// leaves are postponed (below), 2 beats 4: 0.968 on the Cornell box, 0.99 on the outdoor
// scene and the blob field, Sponza the same; fewer live registers means less to save around
// each texel fetch, which lavapipe makes a function call.
const BVH_STACK_REGISTERS: u32 = 2u;

// A stack entry with this bit set is an instance to enter (its index in the other bits), not
// a node.
const BVH_INSTANCE_TAG: u32 = 0x80000000u;

// The `node` that says the current instance's tree is done: back to the top level.
const BVH_EXIT: u32 = 0xfffffffeu;

// Smallest positive normal f32 (2^-126): direction components below it count as zero, as GPUs
// flush such subnormals anyway; this keeps 1 / dir finite on all other axes.
const BVH_DIR_EPS: f32 = 0x1p-126f;

// Largest finite f32.
const BVH_FLT_MAX: f32 = 0x1.fffffep+127f;

// 1 + 2 gamma(3) with gamma(n) = n u / (1 - n u), u = 2^-24, rounded to f32 (= 1 + 3 * 2^-23):
// scaling the far slab distance by it makes the box test conservative (Ize 2013, "Robust BVH
// Ray Traversal", JCGT 2(2)).
const BVH_SLAB_SCALE: f32 = 0x1.000006p+0f;

// Per-ray constants of the slab and triangle tests (RayPre in src/bvh/ray.rs).
struct BvhRayPre {
    origin: vec3f,
    // 1 / dir, and 0 on axes parallel to the slabs.
    inv_dir: vec3f,
    // inv_dir < 0: the box's max plane is the near one.
    neg: vec3<bool>,
    // Axes where dir is (treated as) zero.
    par: vec3<bool>,
    // The permutation (kx, ky, kz) of Woop et al. 2013 as selects: component i reads axis 1
    // where k1[i], axis 2 where k2[i], else axis 0. Selects instead of dynamic vector indexing
    // in the per-triangle code.
    k1: vec3<bool>,
    k2: vec3<bool>,
    // Shear constants (Sx, Sy, Sz) of Woop et al. 2013.
    shear: vec3f,
    // False for a zero direction, which hits nothing.
    valid: bool,
}

// (v[kx], v[ky], v[kz]).
fn bvh_permute(v: vec3f, r: BvhRayPre) -> vec3f {
    return select(select(v.xxx, v.yyy, r.k1), v.zzz, r.k2);
}

fn bvh_ray_setup(ray: Ray) -> BvhRayPre {
    var r: BvhRayPre;
    r.origin = ray.origin;
    r.par = abs(ray.dir) < vec3f(BVH_DIR_EPS);
    r.valid = !all(r.par);
    let dir = select(ray.dir, vec3f(0.0), r.par);
    // Dividing by 1 on the parallel axes keeps infinities out of the computation.
    r.inv_dir = select(vec3f(1.0) / select(dir, vec3f(1.0), r.par), vec3f(0.0), r.par);
    r.neg = r.inv_dir < vec3f(0.0);

    // Woop, Benthin & Wald 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1): kz is the
    // dominant axis of dir; swapping kx and ky when dir[kz] < 0 keeps the winding.
    let ad = abs(dir);
    var kz = 2u;
    if ad.x >= ad.y && ad.x >= ad.z {
        kz = 0u;
    } else if ad.y >= ad.z {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    if dir[kz] < 0.0 {
        let tmp = kx;
        kx = ky;
        ky = tmp;
    }
    let k = vec3u(kx, ky, kz);
    r.k1 = k == vec3u(1u);
    r.k2 = k == vec3u(2u);
    let pd = bvh_permute(dir, r);
    let dz = select(1.0, pd.z, r.valid);
    r.shear = vec3f(pd.x / dz, pd.y / dz, 1.0 / dz);
    return r;
}

// Ize's robust slab test of one child box against (0, tmax): returns (tnear, tfar), the box is
// visited when tnear <= tfar. Near planes are picked by the sign of inv_dir, so an empty box
// (lo > hi) always misses; parallel axes compare the origin with the slab, so no 0 * inf NaN
// arises (SPIR-V FMax leaves NaN operands undefined).
fn bvh_slab(r: BvhRayPre, lo: vec3f, hi: vec3f, tmax: f32) -> vec2f {
    let t_lo = (lo - r.origin) * r.inv_dir;
    let t_hi = (hi - r.origin) * r.inv_dir;
    let near = select(t_lo, t_hi, r.neg);
    let far = select(t_hi, t_lo, r.neg);
    let inside = (lo <= r.origin) & (r.origin <= hi);
    let par_far = select(vec3f(-BVH_FLT_MAX), vec3f(BVH_FLT_MAX), inside);
    let n = select(near, vec3f(0.0), r.par);
    let f = select(far, par_far, r.par);
    let tnear = max(max(n.x, n.y), max(n.z, 0.0));
    let tfar = min(min(f.x, f.y), min(f.z, tmax)) * BVH_SLAB_SCALE;
    return vec2f(tnear, tfar);
}

// The watertight ray/triangle test (Woop et al. 2013, no f64 fallback: a zero edge function
// counts as inside). Returns (t, u, v) with 0 < t < tmax, or t = 0 for a miss.
fn bvh_triangle(r: BvhRayPre, p0: vec3f, p1: vec3f, p2: vec3f, tmax: f32) -> vec3f {
    let miss = vec3f(0.0);
    let a = bvh_permute(p0 - r.origin, r);
    let b = bvh_permute(p1 - r.origin, r);
    let c = bvh_permute(p2 - r.origin, r);
    let s = r.shear;
    let ax = a.x - s.x * a.z;
    let ay = a.y - s.y * a.z;
    let bx = b.x - s.x * b.z;
    let by = b.y - s.y * b.z;
    let cx = c.x - s.x * c.z;
    let cy = c.y - s.y * c.z;

    // Origin outside the sheared triangle's 2D bounds: outside. Rounding may zero (never flip)
    // edge functions, so without this a tiny triangle beside the ray could pass as a hit.
    let outside = min(min(ax, bx), cx) > 0.0 || max(max(ax, bx), cx) < 0.0
        || min(min(ay, by), cy) > 0.0 || max(max(ay, by), cy) < 0.0;
    let eu = cx * by - cy * bx;
    let ev = ax * cy - ay * cx;
    let ew = bx * ay - by * ax;
    let mixed = (eu < 0.0 || ev < 0.0 || ew < 0.0) && (eu > 0.0 || ev > 0.0 || ew > 0.0);
    let det = eu + ev + ew;
    let az = s.z * a.z;
    let bz = s.z * b.z;
    let cz = s.z * c.z;
    let tt = eu * az + ev * bz + ew * cz;
    // Acceptance conditions, so that a NaN from overflowing coordinates rejects.
    let in_range = select((tt < 0.0) && (tt > tmax * det), (tt > 0.0) && (tt < tmax * det), det > 0.0);
    // Branch-free: every test is computed and the verdict picked at the end (a CPU device
    // would pay for each early return with mask bookkeeping in every lane). Where det is 0
    // the quotients are not finite, and discarded.
    let t = tt / det;
    let hit = !outside && !mixed && det != 0.0 && in_range && t > 0.0 && t < tmax;
    return select(miss, vec3f(t, ev / det, ew / det), hit);
}

// The ray in the mesh space of the instance whose record starts at `record`, summed as BvhInstance::to_mesh_space sums it: the
// same t names the same point, so hits in different instances compare by t.
fn bvh_to_mesh(record: u32, ray: Ray) -> Ray {
    let r0 = instance_row(record, 0u);
    let r1 = instance_row(record, 1u);
    let r2 = instance_row(record, 2u);
    let o = ray.origin;
    let d = ray.dir;
    let origin = vec3f(
        r0.x * o.x + r0.y * o.y + r0.z * o.z + r0.w,
        r1.x * o.x + r1.y * o.y + r1.z * o.z + r1.w,
        r2.x * o.x + r2.y * o.y + r2.z * o.z + r2.w,
    );
    let dir = vec3f(
        r0.x * d.x + r0.y * d.y + r0.z * d.z,
        r1.x * d.x + r1.y * d.y + r1.z * d.z,
        r2.x * d.x + r2.y * d.y + r2.z * d.z,
    );
    return Ray(origin, dir, ray.tmax);
}

// Pushes `entry` on the traversal stack (top entries in registers, see BVH_STACK_REGISTERS);
// a full stack drops it, as on the CPU.
fn bvh_push(top: ptr<function, array<u32, BVH_STACK_REGISTERS>>, spill: ptr<function, array<u32, BVH_STACK_SIZE - BVH_STACK_REGISTERS>>, sp: ptr<function, u32>, entry: u32) {
    if *sp < BVH_STACK_SIZE {
        if *sp >= BVH_STACK_REGISTERS {
            (*spill)[*sp - BVH_STACK_REGISTERS] = (*top)[1];
        }
        *top = array<u32, 2>(entry, (*top)[0]);
        *sp += 1u;
    }
}

// Pops the traversal stack's top entry (given *sp > 0), refilling the registers from `spill`.
fn bvh_pop(top: ptr<function, array<u32, BVH_STACK_REGISTERS>>, spill: ptr<function, array<u32, BVH_STACK_SIZE - BVH_STACK_REGISTERS>>, sp: ptr<function, u32>) -> u32 {
    *sp -= 1u;
    let entry = (*top)[0];
    var refill = 0u;
    if *sp >= BVH_STACK_REGISTERS {
        refill = (*spill)[*sp - BVH_STACK_REGISTERS];
    }
    *top = array<u32, 2>((*top)[1], refill);
    return entry;
}

// Nearest-child-first traversal with a private stack: both child boxes are tested against the
// closest hit so far, leaf children are intersected at once (nearer first), the farther of two
// interior children is pushed. Of hits at exactly the same t the lowest leaf index wins, so the
// result does not depend on visiting order.
//
// The children are ordered with selects and the triangles of both leaf children run in one
// loop, rather than a loop over the two children with a triangle loop in each: a CPU device
// runs eight rays in lock step and pays for every loop and branch in the mask bookkeeping of
// all of them (15-20% of traversal time on lavapipe).
//
// Leaves are postponed: a ray whose node step found leaf children stops stepping until every
// ray of its group has leaves or is done, and then they all test triangles together. Without
// that, every step at which any one ray found a leaf ran the triangle loop (three texel
// fetches per triangle, each a function call on lavapipe) for the whole group. Measured on
// lavapipe against testing at once: 0.961 on the sky-lit outdoor scene, 0.974 on the Cornell
// box, 0.973 on the blob field, Sponza within noise. Each ray still tests its nodes and
// triangles in the order src/bvh/traverse.rs does, so every hit is the same.
fn bvh_traverse(ray: Ray, any_hit: bool) -> Hit {
    var best = Hit(ray.tmax, 0.0, 0.0, BVH_MISS, NO_INSTANCE);
    let world = bvh_ray_setup(ray);
    if !world.valid {
        return best;
    }
    // The ray as the current tree sees it: `world`, or moved into the instance `inst` while
    // traversing its mesh's tree (`in_mesh`). Stack entries below `stack_floor` are the top level's.
    var r = world;
    // A two-level scene's marker root (scene.wgsl): interior first child, empty second.
    var two_level = false;
    var records = 0u;
    if FEATURE_INSTANCES {
        two_level = (bvh_row(0u).w >> 24u) == 0xf0u;
        records = bvh_row(1u).w;
    }
    var in_mesh = false;
    var inst = NO_INSTANCE;
    var stack_floor = 0u;
    // The stack's top entries live in registers (top: the latest push), the rest in `spill`
    // (see BVH_STACK_REGISTERS).
    var top: array<u32, BVH_STACK_REGISTERS>;
    var spill: array<u32, BVH_STACK_SIZE - BVH_STACK_REGISTERS>;
    var sp = 0u;
    var node = 0u;
    loop {
        // Leaf children found by the last node step: (first triangle, count) of the nearer
        // and the farther one.
        var first_index = 0u;
        var len1 = 0u;
        var second_index = 0u;
        var len2 = 0u;
        // Descend through interior nodes until this ray has leaves to test or nothing left.
        // A ray with leaves waits here for the others, so that the triangle loop below runs
        // for as many rays at once as it can (Aila and Laine 2009, postponed leaves).
        while node != BVH_EMPTY && len1 + len2 == 0u {
            // Two levels: leaving a mesh's tree for the top level, or entering an instance.
            if FEATURE_INSTANCES && two_level {
                if node == BVH_EXIT {
                    r = world;
                    in_mesh = false;
                    inst = NO_INSTANCE;
                    node = BVH_EMPTY;
                    if sp > 0u {
                        node = bvh_pop(&top, &spill, &sp);
                    }
                    continue;
                }
                if (node & BVH_INSTANCE_TAG) != 0u {
                    inst = node & ~BVH_INSTANCE_TAG;
                    let record = records + inst * INSTANCE_ROWS;
                    r = bvh_ray_setup(bvh_to_mesh(record, ray));
                    in_mesh = true;
                    stack_floor = sp;
                    node = select(BVH_EXIT, instance_info(record).x, r.valid);
                    continue;
                }
            }
            let n = bvh_node(node);
            let sa = bvh_slab(r, n.a.lo, n.a.hi, best.t);
            let sb = bvh_slab(r, n.b.lo, n.b.hi, best.t);
            let hit_a = sa.x <= sa.y && n.a.index != BVH_EMPTY;
            let hit_b = sb.x <= sb.y && n.b.index != BVH_EMPTY;
            let swap = hit_b && (!hit_a || sb.x < sa.x);
            // The nearer child first: (index, count, hit) of both, as selects.
            first_index = select(n.a.index, n.b.index, swap);
            let first_count = select(n.a.count, n.b.count, swap);
            let first_hit = select(hit_a, hit_b, swap);
            second_index = select(n.b.index, n.a.index, swap);
            let second_count = select(n.b.count, n.a.count, swap);
            let second_hit = select(hit_b, hit_a, swap);
            len1 = select(0u, first_count, first_hit);
            len2 = select(0u, second_count, second_hit);
            // Interior children visited: the nearer next, the farther pushed.
            let first_inner = first_hit && first_count == 0u;
            let second_inner = second_hit && second_count == 0u;
            var next = select(BVH_EMPTY, first_index, first_inner);
            if second_inner {
                if next == BVH_EMPTY {
                    next = second_index;
                } else {
                    bvh_push(&top, &spill, &sp, second_index);
                }
            }
            // Inside an instance, the entries below `stack_floor` belong to the top level.
            var low = 0u;
            if FEATURE_INSTANCES {
                low = select(0u, stack_floor, in_mesh);
            }
            if next == BVH_EMPTY && sp > low {
                next = bvh_pop(&top, &spill, &sp);
            }
            if FEATURE_INSTANCES && two_level {
                if in_mesh && next == BVH_EMPTY {
                    // The mesh's tree is done (its leaves just found are tested first).
                    next = BVH_EXIT;
                }
                if !in_mesh && len1 + len2 > 0u {
                    // Top-level leaves are instances, one each: enter the nearer next, and
                    // defer the farther and the node that would have come next.
                    if next != BVH_EMPTY {
                        bvh_push(&top, &spill, &sp, next);
                    }
                    if len1 > 0u {
                        if len2 > 0u {
                            bvh_push(&top, &spill, &sp, second_index | BVH_INSTANCE_TAG);
                        }
                        next = first_index | BVH_INSTANCE_TAG;
                    } else {
                        next = second_index | BVH_INSTANCE_TAG;
                    }
                    len1 = 0u;
                    len2 = 0u;
                }
            }
            node = next;
        }
        let total = len1 + len2;
        if total == 0u {
            break;
        }
        for (var j = 0u; j < total; j++) {
            let k = select(second_index + (j - len1), first_index + j, j < len1);
            let tv = triangle_verts(k);
            let h = bvh_triangle(r, tv.p0.xyz, tv.p1.xyz, tv.p2.xyz, ray.tmax);
            // Of hits at the same t, the earliest in (instance, leaf) order.
            var earlier = k < best.prim;
            if FEATURE_INSTANCES {
                earlier = inst < best.inst || (inst == best.inst && k < best.prim);
            }
            var accept = h.x > 0.0 && (h.x < best.t || (h.x == best.t && earlier));
            if FEATURE_ALPHA_TEST {
                if accept && tv.p0.w != 0.0 {
                    accept = alpha_accepts(k, inst, h.y, h.z, ray);
                }
            }
            if accept {
                best = Hit(h.x, h.y, h.z, k, inst);
                if any_hit {
                    return best;
                }
            }
        }
    }
    return best;
}

// The closest hit with 0 < t < ray.tmax that the alpha test accepts.
fn trace_closest(ray: Ray) -> Hit {
    return bvh_traverse(ray, false);
}

// True when anything is hit with 0 < t < ray.tmax that the alpha test accepts (shadow rays);
// stops at the first such hit.
fn trace_any(ray: Ray) -> bool {
    return bvh_traverse(ray, true).prim != BVH_MISS;
}
