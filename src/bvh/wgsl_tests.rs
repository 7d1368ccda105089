//! Checks `shaders/lib/bvh.wgsl` against this module: it parses and validates with naga, its
//! constants are the Rust ones bit for bit, and scene.wgsl's decoded node layout is
//! `Child`/`Node`'s.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use naga::{Expression, Literal, Module, TypeInner};

use super::packed::{COUNT_EMPTY, MAX_COUNT};
use super::ray::{DIR_EPS, SLAB_SCALE};
use super::{Child, Node, EMPTY, STACK_SIZE};

const SCENE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/lib/scene.wgsl"
));
const BVH: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/lib/bvh.wgsl"));
/// The row addressing of the tables scene.wgsl reads nodes and vertices from.
const TABLE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/lib/table.wgsl"
));
/// The feature constants bvh.wgsl includes (the alpha test's).
const FEATURES: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/lib/features.wgsl"
));
/// The alpha test of kernels without surface bindings: every hit counts, as here.
const ALPHA_OPAQUE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/shaders/lib/alpha_opaque.wgsl"
));

/// A stand-in kernel that calls both entry points and writes their results, so that validation
/// covers everything they reach.
const KERNEL: &str = r#"
@group(0) @binding(4) var<storage, read_write> bvh_test_out: array<vec4f>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let ray = Ray(vec3f(f32(gid.x), 0.5, -1.0), vec3f(0.0, 0.1, 1.0), 1e30);
    let h = trace_closest(ray);
    let shadowed = trace_any(ray);
    bvh_test_out[gid.x] = vec4f(h.t, h.u + h.v, f32(h.prim), select(0.0, 1.0, shadowed));
}
"#;

/// table.wgsl + scene.wgsl + features.wgsl + bvh.wgsl (their `#include` lines dropped, as
/// the assembler replaces them with those files) + alpha_opaque.wgsl + the kernel, parsed and
/// validated.
fn module() -> Module {
    assert!(
        BVH.starts_with("#include \"scene.wgsl\"\n"),
        "bvh.wgsl must include scene.wgsl first"
    );
    let body = |source: &str| -> String {
        source
            .lines()
            .filter(|l| !l.starts_with("#include"))
            .map(|l| format!("{l}\n"))
            .collect()
    };
    let source = format!(
        "{TABLE}\n{}\n{FEATURES}\n{}\n{ALPHA_OPAQUE}\n{KERNEL}",
        body(SCENE),
        body(BVH)
    );
    let module = naga::front::wgsl::parse_str(&source)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    module
}

fn constant(module: &Module, name: &str) -> Literal {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no constant {name}"));
    match module.global_expressions[c.init] {
        Expression::Literal(l) => l,
        ref e => panic!("{name} is {e:?}"),
    }
}

#[test]
fn bvh_wgsl_validates() {
    let module = module();
    for f in [
        "trace_closest",
        "trace_any",
        "bvh_traverse",
        "bvh_triangle",
        "bvh_slab",
    ] {
        assert!(
            module
                .functions
                .iter()
                .any(|(_, g)| g.name.as_deref() == Some(f)),
            "missing {f}"
        );
    }
}

#[test]
fn wgsl_constants_match_rust() {
    let module = module();
    let f32_of = |name| match constant(&module, name) {
        Literal::F32(v) => v.to_bits(),
        l => panic!("{name} is {l:?}"),
    };
    assert_eq!(f32_of("BVH_SLAB_SCALE"), SLAB_SCALE.to_bits());
    assert_eq!(f32_of("BVH_DIR_EPS"), DIR_EPS.to_bits());
    assert_eq!(f32_of("BVH_FLT_MAX"), f32::MAX.to_bits());
    let u32_of = |name| match constant(&module, name) {
        Literal::U32(v) => v,
        l => panic!("{name} is {l:?}"),
    };
    assert_eq!(u32_of("BVH_MISS"), EMPTY);
    assert_eq!(u32_of("BVH_EMPTY"), EMPTY);
    assert_eq!(u32_of("BVH_STACK_SIZE") as usize, STACK_SIZE);
    assert_eq!(u32_of("BVH_COUNT_EMPTY"), COUNT_EMPTY);
    assert_eq!(u32_of("BVH_MAX_COUNT"), MAX_COUNT);
}

#[test]
fn node_layout_matches_scene_wgsl() {
    let module = module();
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let find = |name: &str| {
        module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no type {name}"))
    };
    let (child, ty) = find("BvhChild");
    assert_eq!(layouter[child].size as usize, size_of::<Child>());
    let TypeInner::Struct { members, .. } = &ty.inner else {
        panic!("BvhChild is not a struct");
    };
    let offsets: Vec<u32> = members.iter().map(|m| m.offset).collect();
    let rust = [
        std::mem::offset_of!(Child, min),
        std::mem::offset_of!(Child, index),
        std::mem::offset_of!(Child, max),
        std::mem::offset_of!(Child, count),
    ]
    .map(|o| o as u32);
    assert_eq!(offsets, rust);
    let (node, _) = find("BvhNode");
    assert_eq!(layouter[node].size as usize, size_of::<Node>());
}
