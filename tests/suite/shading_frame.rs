//! The shading-frame glue of shaders/lib/shading_frame.wgsl (what the trace kernel does between
//! a hit and the BSDF) through its test kernel shaders/shading_frame_test.wgsl, against closed
//! forms: the facing shading normal, directions put onto a side of the geometric surface,
//! Beer-Lambert absorption and the mapping of a Surface to PbrParams.

use std::mem::{offset_of, size_of};

use bounce::gpu::{BufferBinding, Pipeline};
use bounce::gpu_types::{PbrParams, Surface};
use bounce::kernels::SHADING_FRAME_TEST;
use bounce::shader_constants::MIN_COS_WO;

use crate::common;
use crate::layouts::{check, mirror};

/// Mirror of the kernel's `ShadingFrameQuery`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Query {
    surface: Surface,
    to_world_x: [f32; 4],
    to_world_y: [f32; 4],
    to_world_z: [f32; 4],
    normal: [f32; 4],
    wo: [f32; 4],
    wi: [f32; 4],
    n_geo: [f32; 4],
    front: u32,
    energy_compensation: u32,
    _pad0: u32,
    _pad1: u32,
}

/// Mirror of the kernel's `ShadingFrameResult`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct Output {
    params: PbrParams,
    facing_normal: [f32; 4],
    on_side: [f32; 4],
    absorption: [f32; 4],
}

impl Query {
    /// Identity frame, front face; every other input zero.
    fn new() -> Query {
        Query {
            to_world_x: [1.0, 0.0, 0.0, 1.0],
            to_world_y: [0.0, 1.0, 0.0, 0.0],
            to_world_z: [0.0, 0.0, 1.0, 0.0],
            front: 1,
            surface: Surface {
                attenuation_distance: f32::MAX,
                ..Surface::default()
            },
            ..Query::default()
        }
    }
}

fn run(queries: &[Query]) -> Vec<Output> {
    let context = common::gpu();
    let pipeline = Pipeline::new(&context, &SHADING_FRAME_TEST).unwrap();
    let input = context
        .upload("shading frame queries", bytemuck::cast_slice(queries))
        .unwrap();
    let size = (queries.len() * size_of::<Output>()) as u64;
    let output = context.zeroed("shading frame results", size).unwrap();
    let group = pipeline
        .bind(&[
            BufferBinding::whole("shading_frame_queries", &input),
            BufferBinding::whole("shading_frame_results", &output),
        ])
        .unwrap();
    let count = queries.len() as u32;
    let groups = count.div_ceil(SHADING_FRAME_TEST.workgroup_size[0]);
    pipeline
        .dispatch(&context, &group, bytemuck::bytes_of(&count), [groups, 1, 1])
        .unwrap();
    bytemuck::pod_collect_to_vec(&context.download(&output).unwrap()[..size as usize])
}

type V = [f64; 3];

fn v64(v: &[f32]) -> V {
    [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
}

fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn add(a: V, s: f64, b: V) -> V {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn normalize(a: V) -> V {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

fn distance(a: V, b: V) -> f64 {
    let d = add(a, -1.0, b);
    dot(d, d).sqrt()
}

fn f32x4(v: V, w: f32) -> [f32; 4] {
    [v[0] as f32, v[1] as f32, v[2] as f32, w]
}

/// Unit vectors spread over the sphere (a Fibonacci lattice), poles included.
fn sphere(n: usize) -> Vec<V> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * i as f64 / (n - 1) as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            normalize([r * phi.cos(), r * phi.sin(), z])
        })
        .collect()
}

#[test]
fn facing_shading_normal_is_a_unit_normal_on_the_side_of_wo() {
    let directions = sphere(40);
    let mut queries = Vec::new();
    for &n in &directions {
        for &wo in &directions {
            let mut q = Query::new();
            q.normal = f32x4(n, 0.0);
            q.wo = f32x4(wo, 0.0);
            queries.push(q);
        }
    }
    let out = run(&queries);
    let min_cos = f64::from(MIN_COS_WO);
    let (mut kept, mut tilted) = (0, 0);
    for (q, o) in queries.iter().zip(&out) {
        let (n, wo) = (v64(&q.normal), v64(&q.wo));
        let r = v64(&o.facing_normal);
        let what = format!("n {n:?} wo {wo:?}: {r:?}");
        assert!((dot(r, r).sqrt() - 1.0).abs() < 1e-5, "{what}: not unit");
        assert!(dot(r, wo) >= 0.99 * min_cos, "{what}: below wo's horizon");
        // The smallest tilt: n itself where wo is above its horizon (bit for bit), else n
        // moved towards wo until their cosine is MIN_COS_WO.
        let c = dot(n, wo);
        if c >= min_cos + 1e-6 {
            assert_eq!(o.facing_normal[..3], q.normal[..3], "{what}: changed");
            kept += 1;
        } else if c < min_cos - 1e-6 {
            let want = normalize(add(n, min_cos - c, wo));
            assert!(distance(r, want) < 1e-5, "{what}: want {want:?}");
            tilted += 1;
        }
    }
    assert!(kept > 500 && tilted > 500, "{kept} kept, {tilted} tilted");
}

#[test]
fn onto_side_puts_directions_on_the_requested_side() {
    let directions = sphere(30);
    let mut queries = Vec::new();
    for &n_geo in &directions {
        for &wi in &directions {
            for local_z in [1.0, -1.0] {
                let mut q = Query::new();
                q.wi = f32x4(wi, local_z);
                q.n_geo = f32x4(n_geo, 0.0);
                queries.push(q);
            }
        }
    }
    // Directions in the geometric plane, which mirroring leaves there.
    for local_z in [1.0, -1.0] {
        let mut q = Query::new();
        q.wi = [1.0, 0.0, 0.0, local_z];
        q.n_geo = [0.0, 0.0, 1.0, 0.0];
        queries.push(q);
    }
    let out = run(&queries);
    let (mut kept, mut mirrored) = (0, 0);
    for (q, o) in queries.iter().zip(&out) {
        let (wi, n_geo) = (v64(&q.wi), v64(&q.n_geo));
        let side = if q.wi[3] > 0.0 {
            n_geo
        } else {
            add([0.0; 3], -1.0, n_geo)
        };
        let r = v64(&o.on_side);
        let what = format!("wi {wi:?} n_geo {n_geo:?} local z {}: {r:?}", q.wi[3]);
        assert!((dot(r, r).sqrt() - 1.0).abs() < 1e-5, "{what}: not unit");
        assert!(dot(r, side) > 0.0, "{what}: on the wrong side");
        let c = dot(wi, side);
        if c > 1e-6 {
            assert_eq!(
                o.on_side[..3],
                q.wi[..3],
                "{what}: moved although on its side"
            );
            kept += 1;
        } else if c < -1e-6 {
            // Mirrored through the geometric plane.
            let want = add(wi, -2.0 * c, side);
            assert!(
                distance(r, want) < 1e-5,
                "{what}: want the mirror image {want:?}"
            );
            mirrored += 1;
        } else if c == 0.0 {
            // In the plane: tilted off it by 1e-4.
            let want = normalize(add(wi, 1e-4, side));
            assert!(distance(r, want) < 1e-6, "{what}: want {want:?}");
        }
    }
    assert!(
        kept > 500 && mirrored > 500,
        "{kept} kept, {mirrored} mirrored"
    );
}

#[test]
fn volume_absorption_is_beer_lambert() {
    // Attenuation colour, attenuation distance, and the coefficient where not -ln(colour) /
    // distance.
    type Case = ([f32; 3], f32, Option<[f64; 3]>);
    let cases: &[Case] = &[
        ([0.5, 0.25, 0.9], 2.0, None),
        ([0.1, 0.8, 1.0], 0.05, None),
        ([1.0, 1.0, 1.0], 3.0, Some([0.0; 3])),
        // Black is clamped to 1e-6: the light is absorbed almost entirely, not infinitely.
        (
            [0.0, 0.0, 0.5],
            1.0,
            Some([-(1e-6f64.ln()), -(1e-6f64.ln()), 2f64.ln()]),
        ),
        // No attenuation distance (MAX_FLOAT), or none that is valid: no absorption.
        ([0.5, 0.5, 0.5], f32::MAX, Some([0.0; 3])),
        ([0.5, 0.5, 0.5], 0.0, Some([0.0; 3])),
    ];
    let queries: Vec<Query> = cases
        .iter()
        .map(|&(color, distance, _)| {
            let mut q = Query::new();
            q.surface.attenuation_color = color;
            q.surface.attenuation_distance = distance;
            q
        })
        .collect();
    let out = run(&queries);
    for (&(color, distance, fixed), o) in cases.iter().zip(&out) {
        let sigma = v64(&o.absorption);
        let what = format!("colour {color:?} at {distance}: sigma {sigma:?}");
        if let Some(want) = fixed {
            for c in 0..3 {
                assert!(
                    (sigma[c] - want[c]).abs() <= 1e-5 * want[c].max(1.0),
                    "{what}"
                );
            }
            continue;
        }
        let d = f64::from(distance);
        for c in 0..3 {
            // Beer-Lambert: exp(-sigma d) of the light is left after the attenuation
            // distance, the attenuation colour itself, and its square root after half of it.
            let color = f64::from(color[c]);
            assert!(
                (sigma[c] + color.ln() / d).abs() <= 1e-6 * sigma[c].max(1.0),
                "{what}"
            );
            assert!(((-sigma[c] * d).exp() - color).abs() < 1e-6, "{what}");
            assert!(
                ((-sigma[c] * d / 2.0).exp() - color.sqrt()).abs() < 1e-6,
                "{what}"
            );
        }
    }
}

/// A surface with a distinct value in every field pbr_params reads.
fn surface() -> Surface {
    Surface {
        base_color: [0.8, 0.4, 0.2],
        metallic: 0.3,
        normal: [0.0, 0.0, 1.0],
        roughness: 0.45,
        specular_color: [0.9, 0.7, 0.5],
        specular: 0.6,
        attenuation_color: [1.0; 3],
        attenuation_distance: f32::MAX,
        sheen_color: [0.1, 0.2, 0.3],
        sheen_roughness: 0.35,
        clearcoat_normal: [0.0, 0.0, 1.0],
        clearcoat: 0.7,
        ior: 1.5,
        transmission: 0.25,
        thickness: 0.5,
        clearcoat_roughness: 0.15,
        anisotropy_direction: [1.0, 0.0, 0.0],
        anisotropy: 0.6,
        diffuse_transmission_color: [0.3, 0.5, 0.7],
        diffuse_transmission: 0.4,
        iridescence: 0.7,
        iridescence_ior: 1.35,
        iridescence_thickness: 420.0,
        ..Surface::default()
    }
}

/// A rotated orthonormal frame (columns: the local axes in world space), and world * frame.
fn frame() -> [V; 3] {
    let z = normalize([0.3, -0.4, 0.866]);
    let x = normalize(add([1.0, 0.0, 0.0], -z[0], z));
    let y = [
        z[1] * x[2] - z[2] * x[1],
        z[2] * x[0] - z[0] * x[2],
        z[0] * x[1] - z[1] * x[0],
    ];
    [x, y, z]
}

fn to_local(f: &[V; 3], w: V) -> V {
    [dot(w, f[0]), dot(w, f[1]), dot(w, f[2])]
}

fn query(s: Surface, f: &[V; 3], side: f32, front: bool, energy_compensation: bool) -> Query {
    let mut q = Query::new();
    q.surface = s;
    q.to_world_x = f32x4(f[0], side);
    q.to_world_y = f32x4(f[1], 0.0);
    q.to_world_z = f32x4(f[2], 0.0);
    q.front = u32::from(front);
    q.energy_compensation = u32::from(energy_compensation);
    q
}

fn close(got: &[f32], want: V, what: &str) {
    assert!(
        distance(v64(got), want) < 1e-5,
        "{what}: {got:?}, want {want:?}"
    );
}

#[test]
fn pbr_params_maps_a_surface_into_the_shading_frame() {
    let f = frame();
    let mut s = surface();
    // The coat normal leans off the shading normal; the anisotropy direction is not in the
    // surface (pbr_params projects it).
    s.clearcoat_normal = normalize(add(f[2], 0.3, f[0])).map(|c| c as f32);
    s.anisotropy_direction = normalize(add(add(f[0], 1.0, f[1]), 0.5, f[2])).map(|c| c as f32);
    let mut thin = s;
    thin.ior = 0.0;
    thin.thickness = 0.0;
    // Along the normal: no direction in the surface, so no anisotropy.
    thin.anisotropy_direction = f[2].map(|c| c as f32);
    let mut matched = s;
    matched.ior = 1.0;
    matched.anisotropy = 0.0;
    let queries = [
        query(s, &f, 1.0, true, true),
        query(s, &f, -1.0, false, false),
        query(thin, &f, 1.0, true, true),
        query(matched, &f, 1.0, true, true),
        query(matched, &f, -1.0, false, true),
    ];
    let out = run(&queries);
    for (i, (q, o)) in queries.iter().zip(&out).enumerate() {
        let (s, m) = (&q.surface, &o.params);
        let what = format!("query {i}");
        // Copied as they are (pbr_* clamp where they use them).
        assert_eq!(m.base_color, s.base_color, "{what}: base_color");
        assert_eq!(m.metallic, s.metallic, "{what}: metallic");
        assert_eq!(m.specular_color, s.specular_color, "{what}: specular_color");
        assert_eq!(m.specular, s.specular, "{what}: specular");
        assert_eq!(m.roughness, s.roughness, "{what}: roughness");
        assert_eq!(m.ior, s.ior, "{what}: ior");
        assert_eq!(m.transmission, s.transmission, "{what}: transmission");
        assert_eq!(m.sheen_color, s.sheen_color, "{what}: sheen_color");
        assert_eq!(
            m.sheen_roughness, s.sheen_roughness,
            "{what}: sheen_roughness"
        );
        assert_eq!(m.clearcoat, s.clearcoat, "{what}: clearcoat");
        assert_eq!(
            m.clearcoat_roughness, s.clearcoat_roughness,
            "{what}: clearcoat_roughness"
        );
        assert_eq!(
            m.energy_compensation, q.energy_compensation,
            "{what}: compensation"
        );
        assert_eq!(
            m.thin_walled,
            u32::from(s.thickness <= 0.0),
            "{what}: thin_walled"
        );
        assert_eq!(
            (m.diffuse_transmission, m.diffuse_transmission_color),
            (s.diffuse_transmission, s.diffuse_transmission_color),
            "{what}: diffuse transmission"
        );
        assert_eq!(
            (m.iridescence, m.iridescence_ior, m.iridescence_thickness),
            (s.iridescence, s.iridescence_ior, s.iridescence_thickness),
            "{what}: iridescence"
        );
        // Rough, anisotropic or thick: none passes light straight through.
        assert_eq!(m.pass_through, 0, "{what}: pass_through");
    }
    // Front face: the coat normal in local coordinates, eta = ior entering the volume, the
    // anisotropy direction projected into the surface.
    let m = &out[0].params;
    close(
        &m.clearcoat_normal,
        to_local(&f, v64(&s.clearcoat_normal)),
        "front coat normal",
    );
    assert!((m.eta - 1.5).abs() < 1e-6, "front eta {}", m.eta);
    let d = to_local(&f, v64(&s.anisotropy_direction));
    close(
        &m.anisotropy_direction,
        normalize([d[0], d[1], 0.0]),
        "anisotropy direction",
    );
    assert_eq!(m.anisotropy, 0.6);
    // Back face: the coat normal flipped with the side lies below the shading normal, so the
    // coat falls back on the shading normal; eta = 1 / ior leaving the volume.
    let m = &out[1].params;
    assert_eq!(m.clearcoat_normal, [0.0, 0.0, 1.0], "back coat normal");
    assert!((m.eta - 1.0 / 1.5).abs() < 1e-6, "back eta {}", m.eta);
    // ior 0 (a thin wall, f0 = 1): eta 1; a direction along the normal: isotropic.
    let m = &out[2].params;
    assert_eq!(m.eta, 1.0, "eta of ior 0");
    assert_eq!(m.anisotropy, 0.0, "anisotropy along the normal");
    assert_eq!(m.anisotropy_direction, [1.0, 0.0, 0.0]);
    // ior 1 is kept 1e-3 away from an index-matched interface, the same way on both sides so
    // entering and leaving cancel; anisotropy 0 stays isotropic.
    let (front, back) = (out[3].params.eta, out[4].params.eta);
    assert!((front - 1.001).abs() < 1e-6, "front eta of ior 1: {front}");
    assert!(
        (front * back - 1.0).abs() < 1e-6,
        "eta {front} in, {back} out"
    );
    assert_eq!(out[3].params.anisotropy, 0.0);
    assert_eq!(out[3].params.anisotropy_direction, [1.0, 0.0, 0.0]);
}

#[test]
fn only_smooth_isotropic_thin_transmissive_dielectric_walls_pass_light_through() {
    let f = frame();
    let mut wall = surface();
    wall.roughness = 0.0;
    wall.thickness = 0.0;
    wall.anisotropy = 0.0;
    let variant = |change: &dyn Fn(&mut Surface)| {
        let mut s = wall;
        change(&mut s);
        s
    };
    // roughness^2 at GGX_ALPHA_MIN still gives the narrowest lobe; just above it does not.
    let at_limit = (bounce::shader_constants::GGX_ALPHA_MIN).sqrt();
    let cases: [(Surface, u32, &str); 8] = [
        (wall, 1, "smooth thin glass"),
        (
            variant(&|s| s.roughness = at_limit * 0.999),
            1,
            "at the narrowest lobe",
        ),
        (variant(&|s| s.roughness = at_limit * 1.01), 0, "rough"),
        (variant(&|s| s.thickness = 0.5), 0, "a volume's boundary"),
        (variant(&|s| s.transmission = 0.0), 0, "not transmissive"),
        (variant(&|s| s.metallic = 1.0), 0, "metal"),
        (variant(&|s| s.anisotropy = 0.5), 0, "anisotropic"),
        (variant(&|s| s.sheen_color = [0.9; 3]), 1, "under a sheen"),
    ];
    let queries: Vec<Query> = cases
        .iter()
        .map(|(s, _, _)| query(*s, &f, -1.0, false, true))
        .collect();
    for ((_, expected, what), out) in cases.iter().zip(run(&queries)) {
        assert_eq!(out.params.pass_through, *expected, "{what}");
    }
}

#[test]
fn kernel_structs_match_wgsl() {
    let k = &SHADING_FRAME_TEST;
    mirror!(
        k,
        Query,
        "ShadingFrameQuery",
        [
            surface,
            to_world_x,
            to_world_y,
            to_world_z,
            normal,
            wo,
            wi,
            n_geo,
            front,
            energy_compensation,
            _pad0,
            _pad1
        ]
    );
    mirror!(
        k,
        Output,
        "ShadingFrameResult",
        [params, facing_normal, on_side, absorption]
    );
    assert_eq!(k.immediate_size, 4);
}
