//! Every Rust mirror of a WGSL struct has the size and member offsets naga computed for it.

use std::mem::{offset_of, size_of};

use bounce::gpu_types as g;
use bounce::kernel_features::{self as features, FeatureSet};
use bounce::kernel_variants::trace_kernel;
use bounce::kernels::{BindingKind, Kernel, BSDF_TEST, BVH_QUERY, SURFACE_TEST, TRACE};

/// Trace kernels that leave features out: each feature alone, and all of them (the
/// Lambertian, untextured, opaque kernel). Compiled at run time like a render's.
fn specialised_traces() -> Vec<&'static Kernel> {
    let all = FeatureSet::all();
    features::ALL
        .iter()
        .map(|f| FeatureSet(all.0 & !(1 << f.bit)))
        .chain([FeatureSet::EMPTY])
        .map(|set| trace_kernel(set).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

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
    // The build drops what a kernel does not use: the surface test kernel has no BVH, the
    // BVH query kernel no shading data or materials.
    let traces: Vec<&Kernel> = std::iter::once(&TRACE)
        .chain(specialised_traces())
        .collect();
    for kernel in traces.iter().copied().chain([&BVH_QUERY]) {
        mirror!(
            kernel,
            g::BvhPackedNode,
            "BvhPackedNode",
            [origin, info, planes, index]
        );
        mirror!(kernel, g::TriangleVerts, "TriangleVerts", [p0, p1, p2]);
    }
    for kernel in traces.iter().copied().chain([&SURFACE_TEST]) {
        mirror!(kernel, g::TriangleVerts, "TriangleVerts", [p0, p1, p2]);
        mirror!(kernel, g::TriangleShading, "TriangleShading", [n0, n1, n2]);
        mirror!(
            kernel,
            g::Material,
            "Material",
            [
                base_color,
                emission,
                specular,
                attenuation,
                sheen,
                metallic,
                roughness,
                ior,
                transmission,
                thickness,
                clearcoat,
                clearcoat_roughness,
                clearcoat_normal_scale,
                alpha_cutoff,
                flags,
                texture_mask,
                first_texture,
                anisotropy,
                diffuse_transmission,
                iridescence,
                dispersion
            ]
        );
    }
}

#[test]
fn surface_structs_match_wgsl() {
    let without_textures = FeatureSet(FeatureSet::all().0 & !(1 << features::TEXTURES.bit));
    let untextured = trace_kernel(without_textures).unwrap();
    // A variant keeps only what it can reach (src/shader_prune.rs): the one without textures
    // has no texture data left to lay out.
    for name in ["TextureRef", "TextureHeader", "TriangleTexcoords"] {
        assert!(
            untextured.struct_layout(name).is_none(),
            "{}: {name} survived",
            untextured.name
        );
    }
    for kernel in [&TRACE, &SURFACE_TEST] {
        mirror!(
            kernel,
            g::TextureRef,
            "TextureRef",
            [transform_u, texture, transform_v, flags]
        );
        mirror!(
            kernel,
            g::TextureHeader,
            "TextureHeader",
            [width, height, offset, flags]
        );
        mirror!(
            kernel,
            g::TriangleTexcoords,
            "TriangleTexcoords",
            [c0, c1, c2]
        );
        mirror!(kernel, g::TrianglePacked, "TrianglePacked", [c0, c1, c2]);
    }
    for kernel in [&TRACE, untextured, &SURFACE_TEST] {
        mirror!(
            kernel,
            g::Surface,
            "Surface",
            [
                base_color,
                alpha,
                emission,
                metallic,
                normal,
                roughness,
                specular_color,
                specular,
                attenuation_color,
                attenuation_distance,
                sheen_color,
                sheen_roughness,
                clearcoat_normal,
                clearcoat,
                ior,
                transmission,
                thickness,
                clearcoat_roughness,
                alpha_cutoff,
                flags,
                _pad0,
                _pad1,
                anisotropy_direction,
                anisotropy,
                diffuse_transmission_color,
                diffuse_transmission,
                iridescence,
                iridescence_ior,
                iridescence_thickness,
                _pad2
            ]
        );
    }
    mirror!(
        &SURFACE_TEST,
        g::SurfaceQuery,
        "SurfaceQuery",
        [prim, bary_u, bary_v, _pad]
    );
}

#[test]
fn surface_bindings_start_at_16() {
    // Bindings 14 and 15 are the environment map's; texture data follows (the vertex
    // attributes are in the shading table, binding 2).
    let names = [
        "texture_refs",
        "texture_headers",
        "texels_0",
        "texels_1",
        "texels_2",
        "texels_3",
    ];
    for (i, name) in names.iter().enumerate() {
        let b = TRACE.binding(name).unwrap_or_else(|| panic!("no {name}"));
        assert_eq!((b.group, b.binding), (0, 16 + i as u32), "{name}");
        assert_eq!(b.kind, BindingKind::ReadOnlyStorage, "{name}");
    }
    assert!(
        TRACE.bindings.len() <= 32,
        "lavapipe allows 32 storage buffers per stage"
    );
    let tables = TRACE
        .bindings
        .iter()
        .filter(|b| b.kind == BindingKind::Texture)
        .count();
    assert!(
        tables <= 4,
        "Vulkan guarantees 4 storage images per stage, not {tables}"
    );
    // Every specialisation keeps the interface (at most it reads fewer bindings), so one
    // binding code serves all of them, and each is a kernel of its own.
    let specialised = specialised_traces();
    for variant in &specialised {
        for b in variant.bindings {
            assert_eq!(TRACE.binding(b.name), Some(b), "{}", variant.name);
        }
        assert_eq!(
            variant.immediate_size, TRACE.immediate_size,
            "{}",
            variant.name
        );
        assert_eq!(variant.workgroup_size, TRACE.workgroup_size);
        assert_ne!(variant.spirv, TRACE.spirv, "{}", variant.name);
    }
    for (i, a) in specialised.iter().enumerate() {
        for b in &specialised[i + 1..] {
            assert_ne!(a.spirv, b.spirv, "{} and {} are the same", a.name, b.name);
        }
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
        [
            sample_index,
            row_start,
            paths_per_invocation,
            item_start,
            item_end,
            slot
        ]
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
    mirror!(
        &BVH_QUERY,
        g::QueryHit,
        "QueryHit",
        [t, u, v, prim, any, inst]
    );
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
            transmission,
            sheen_color,
            sheen_roughness,
            clearcoat_normal,
            clearcoat,
            clearcoat_roughness,
            eta,
            thin_walled,
            pass_through,
            anisotropy_direction,
            anisotropy,
            diffuse_transmission_color,
            diffuse_transmission,
            iridescence,
            iridescence_ior,
            iridescence_thickness,
            _pad
        ]
    );
}

#[test]
fn bindings_are_reflected() {
    let film = TRACE.binding("film").expect("film binding");
    assert_eq!(film.kind, BindingKind::Storage);
    let shading = TRACE.binding("tri_shading").expect("tri_shading binding");
    assert_eq!(shading.kind, BindingKind::Texture);
    let nodes = TRACE.binding("bvh_nodes").expect("bvh_nodes binding");
    assert_eq!(nodes.kind, BindingKind::Texture);
    assert_eq!(TRACE.workgroup_size, [64, 1, 1]);
}
