//! Every Rust mirror of a WGSL struct has the size and member offsets naga computed for it.

use std::mem::{offset_of, size_of};

use bounce::gpu_types as g;
use bounce::kernels::{Kernel, BSDF_TEST, BVH_QUERY, TRACE};

pub(crate) fn check(kernel: &Kernel, name: &str, size: usize, offsets: &[(&str, usize)]) {
    let layout = kernel
        .struct_layout(name)
        .unwrap_or_else(|| panic!("{}: no struct {name}", kernel.name));
    assert_eq!(layout.size as usize, size, "{name}: size");
    assert_eq!(
        layout.members.len(),
        offsets.len(),
        "{name}: member count (WGSL has {:?})",
        layout.members
    );
    for ((wgsl_name, wgsl_offset), (rust_name, rust_offset)) in layout.members.iter().zip(offsets) {
        assert_eq!(wgsl_name, rust_name, "{name}: member order");
        assert_eq!(
            *wgsl_offset as usize, *rust_offset,
            "{name}.{rust_name}: offset"
        );
    }
}

macro_rules! mirror {
    ($kernel:expr, $ty:ty, $wgsl:literal, [$($field:ident),*]) => {
        check(
            $kernel,
            $wgsl,
            size_of::<$ty>(),
            &[$((stringify!($field), offset_of!($ty, $field))),*],
        )
    };
}
pub(crate) use mirror;

#[test]
fn scene_structs_match_wgsl() {
    for kernel in [&TRACE, &BVH_QUERY] {
        mirror!(kernel, g::BvhChild, "BvhChild", [lo, index, hi, count]);
        mirror!(kernel, g::BvhNode, "BvhNode", [a, b]);
        mirror!(kernel, g::TriangleVerts, "TriangleVerts", [p0, p1, p2]);
        mirror!(kernel, g::TriangleShading, "TriangleShading", [n0, n1, n2]);
        mirror!(kernel, g::Material, "Material", [base_color, emission]);
    }
}

#[test]
fn trace_structs_match_wgsl() {
    mirror!(
        &TRACE,
        g::FrameParams,
        "FrameParams",
        [
            camera_origin,
            camera_right,
            camera_up,
            camera_forward,
            background,
            width,
            height,
            max_bounces,
            seed,
            flags,
            light_count,
            sampling,
            clamp,
            env
        ]
    );
    mirror!(
        &TRACE,
        g::Environment,
        "Environment",
        [
            width,
            height,
            rotation_cos,
            rotation_sin,
            pmf,
            _pad0,
            _pad1,
            _pad2
        ]
    );
    mirror!(
        &TRACE,
        g::Dispatch,
        "Dispatch",
        [sample_index, row_start, row_count, _pad]
    );
    assert_eq!(TRACE.immediate_size as usize, size_of::<g::Dispatch>());
}

#[test]
fn light_structs_match_wgsl() {
    mirror!(
        &TRACE,
        g::Light,
        "Light",
        [position, direction, emission, kind, triangle, cos_inner, cos_outer]
    );
    mirror!(&TRACE, g::AliasEntry, "AliasEntry", [threshold, other]);
}

#[test]
fn query_structs_match_wgsl() {
    mirror!(&BVH_QUERY, g::QueryRay, "QueryRay", [origin, dir]);
    mirror!(&BVH_QUERY, g::QueryHit, "QueryHit", [t, u, v, prim, any]);
    mirror!(&BVH_QUERY, g::QueryParams, "QueryParams", [count]);
    assert_eq!(
        BVH_QUERY.immediate_size as usize,
        size_of::<g::QueryParams>()
    );
}

#[test]
fn material_structs_match_wgsl() {
    mirror!(
        &BSDF_TEST,
        g::PbrParams,
        "PbrParams",
        [
            base_color,
            metallic,
            specular_color,
            specular,
            roughness,
            ior,
            energy_compensation,
            _pad
        ]
    );
}

#[test]
fn bindings_are_reflected() {
    let film = TRACE.binding("film").expect("film binding");
    assert!(film.writable);
    let nodes = TRACE.binding("bvh_nodes").expect("bvh_nodes binding");
    assert!(!nodes.writable);
    assert_eq!(TRACE.workgroup_size, [8, 8, 1]);
}
