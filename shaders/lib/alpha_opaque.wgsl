//! The alpha test of bvh.wgsl for kernels that trace without the surface bindings (textures,
//! UVs, colours): every candidate hit counts, as in the CPU traversal of src/bvh. A kernel
//! that includes surface.wgsl gets the real test (alpha.wgsl) and must not include this.

fn alpha_accepts(prim: u32, inst: u32, bary_u: f32, bary_v: f32, ray: Ray) -> bool {
    return true;
}
