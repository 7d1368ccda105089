//! The alpha test of glTF alphaMode (glTF 2.0 §3.9.4) during BVH traversal, for closest-hit
//! and shadow rays alike. MASK: a candidate hit counts where alpha >= alphaCutoff, elsewhere
//! the ray passes through. BLEND: stochastic transparency (Enderton et al. 2010, "Stochastic
//! Transparency"): a candidate counts with probability alpha, decided by a hash of the ray and
//! the triangle, so the expected image is alpha-blended, a sample never depends on how
//! samples were batched, and the closest-hit and shadow tests of one ray agree. Alpha is
//! baseColorFactor.a × baseColorTexture.a × COLOR_0.a, as in `surface_at`.
//!
//! Part of surface.wgsl (which includes it): it uses that file's UV and colour helpers and
//! needs its bindings. Kernels without them include alpha_opaque.wgsl instead.
#include "bvh.wgsl"
#include "rng.wgsl"

// The coverage of leaf-order triangle prim (of material index m) at barycentrics
// (bary_u, bary_v): the same product, in the same order, as Surface.alpha, but always of the
// texture's base level.
fn alpha_at(m: u32, prim: u32, bary_u: f32, bary_v: f32) -> f32 {
    var alpha = materials[m].base_color.w;
    if FEATURE_TEXTURES {
        let mask = materials[m].texture_mask;
        let bary = vec3f(1.0 - bary_u - bary_v, bary_u, bary_v);
        if ((mask >> SLOT_BASE_COLOR) & 1u) != 0u {
            let first = materials[m].first_texture;
            // The base level: a filtered alpha would thin out or thicken cut-outs.
            alpha *= sample_slot(mask, first, SLOT_BASE_COLOR, hit_uvs(triangle_uv_sets(prim), bary), no_footprint()).a;
        }
        if ((mask >> SLOT_VERTEX_COLOR) & 1u) != 0u {
            alpha *= hit_color(prim, bary).a;
        }
    }
    return alpha;
}

// Uniform in [0, 1) from the ray's origin and direction bits and the triangle: chained PCG
// hashes (as rng_for_sample), top 24 bits. tmax is left out so that a shadow ray and a
// closest-hit ray along the same line decide alike. Distinct samples trace distinct rays
// (jittered camera rays, sampled directions), so their decisions are independent. Instances of
// one mesh share its triangles, so the instance is hashed too: a ray through two copies
// decides for each, as it would for two flattened copies.
fn alpha_hash(ray: Ray, prim: u32, inst: u32) -> f32 {
    let o = bitcast<vec3u>(ray.origin);
    let d = bitcast<vec3u>(ray.dir);
    var h = pcg_hash(prim);
    if inst != NO_INSTANCE {
        h = pcg_hash(h ^ inst);
    }
    h = pcg_hash(h ^ o.x);
    h = pcg_hash(h ^ o.y);
    h = pcg_hash(h ^ o.z);
    h = pcg_hash(h ^ d.x);
    h = pcg_hash(h ^ d.y);
    h = pcg_hash(h ^ d.z);
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

// Whether the candidate hit of `ray` on alpha-tested triangle prim of instance inst
// (NO_INSTANCE: none) at (bary_u, bary_v) counts (the hook of bvh.wgsl). Only called for
// triangles the host marked alpha-tested.
fn alpha_accepts(prim: u32, inst: u32, bary_u: f32, bary_v: f32, ray: Ray) -> bool {
    let m = triangle_material(prim);
    let mode = (materials[m].flags >> MATERIAL_ALPHA_SHIFT) & 3u;
    if mode == ALPHA_MASK {
        return alpha_at(m, prim, bary_u, bary_v) >= materials[m].alpha_cutoff;
    }
    if mode == ALPHA_BLEND {
        return alpha_hash(ray, prim, inst) < alpha_at(m, prim, bary_u, bary_v);
    }
    return true;
}

// What a point sampled on alpha-tested triangle prim contributes as an emitter, relative to an
// opaque one: 1 or 0 by the MASK test, alpha for BLEND, the mean of what a ray that meets the
// point sees (next-event estimation then agrees with BSDF samples that find the emitter).
fn alpha_coverage(prim: u32, bary_u: f32, bary_v: f32) -> f32 {
    let m = triangle_material(prim);
    let mode = (materials[m].flags >> MATERIAL_ALPHA_SHIFT) & 3u;
    let alpha = alpha_at(m, prim, bary_u, bary_v);
    if mode == ALPHA_MASK {
        return select(0.0, 1.0, alpha >= materials[m].alpha_cutoff);
    }
    if mode == ALPHA_BLEND {
        return clamp(alpha, 0.0, 1.0);
    }
    return 1.0;
}
