//! Light transport with next-event estimation: punctual lights against their closed forms
//! (also through a diffusely transmitting floor, and out of an absorbing volume),
//! NEE+MIS, BSDF-only and light-only estimators agreeing, and NEE+MIS converging faster than
//! BSDF sampling alone (and at least as fast as Mitsuba 3) against the Cornell box reference,
//! and two million emissive triangles (more lights than one storage binding holds) lighting a
//! floor as the view-factor closed form says.

use std::f64::consts::PI;

use bounce::harness::gltf_doc::{write_value, Container, Doc, UNSIGNED_INT, UNSIGNED_SHORT};
use bounce::output::{read_exr, Image};
use bounce::render::{self, PreparedScene, RenderSettings, SamplerKind, Sampling};
use serde_json::json;

use crate::common;

const ALBEDO: f64 = 0.5;
const CAMERA_HEIGHT: f64 = 3.0;
const YFOV: f64 = 0.9;
const SIZE: u32 = 16;

/// A 20x20 m diffuse floor (albedo 0.5) at y = 0 seen straight down from y = 3, lit by `light`
/// on a node with `light_node` (translation, rotation).
fn floor_with_light(
    test: &str,
    light: serde_json::Value,
    light_node: serde_json::Value,
) -> PreparedScene {
    let material = common::lambertian_json([ALBEDO as f32; 3]);
    floor_of(test, material, light, light_node)
}

/// The floor of `floor_with_light` in `material` (which may use KHR_materials_specular and
/// KHR_materials_diffuse_transmission).
fn floor_of(
    test: &str,
    material: serde_json::Value,
    light: serde_json::Value,
    light_node: serde_json::Value,
) -> PreparedScene {
    let dir = common::temp_dir(test);
    let mut doc = Doc::default();
    let positions = doc.floats(
        &[
            [-10.0, 0.0, 10.0],
            [10.0, 0.0, 10.0],
            [10.0, 0.0, -10.0],
            [-10.0, 0.0, -10.0],
        ],
        true,
    );
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let mut node = json!({"extensions": {"KHR_lights_punctual": {"light": 0}}});
    node.as_object_mut()
        .unwrap()
        .extend(light_node.as_object().unwrap().clone());
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular", "KHR_materials_diffuse_transmission"],
        "extensions": {"KHR_lights_punctual": {"lights": [light]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0, "name": "floor"},
            {"camera": 0, "translation": [0.0, CAMERA_HEIGHT, 0.0], "rotation": [-half, 0.0, 0.0, half]},
            node
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": positions}, "indices": indices, "material": 0}]}],
        "materials": [material]
    });
    let path = write_value(&dir, "floor", &doc, &rest, Container::ExternalBin);
    PreparedScene::load(&path).unwrap()
}

/// A square of half width `half` in the plane y, counter-clockwise seen from +y when `up`
/// (its front face up), else from -y.
fn y_square(doc: &mut Doc, half: f32, y: f32, up: bool) -> usize {
    let mut corners = [
        [-half, y, half],
        [half, y, half],
        [half, y, -half],
        [-half, y, -half],
    ];
    if !up {
        corners.reverse();
    }
    doc.floats(&corners, true)
}

/// Smooth thin clear glass of colour `tint` (KHR_materials_transmission without a volume).
fn window_glass(tint: [f32; 3]) -> serde_json::Value {
    json!({
        "pbrMetallicRoughness": {"baseColorFactor": [tint[0], tint[1], tint[2], 1.0],
                                 "metallicFactor": 0.0, "roughnessFactor": 0.0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}
    })
}

/// One bounce only: what the floor reflects of the light directly.
fn render_direct(prepared: &PreparedScene) -> Image {
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: 32,
        max_bounces: 1,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

/// The floor point a camera ray through image position (x, y) (pixels, fractional) hits.
fn floor_point(x: f64, y: f64) -> (f64, f64) {
    let t = (YFOV / 2.0).tan();
    let u = (x / f64::from(SIZE) * 2.0 - 1.0) * t;
    let v = (y / f64::from(SIZE) * 2.0 - 1.0) * t;
    // Looking down -Y with up = -Z: image right is +X, image down is +Z.
    (u * CAMERA_HEIGHT, v * CAMERA_HEIGHT)
}

/// Every pixel's average lies between the extremes of `radiance` over its footprint (a jittered
/// mean is an average of values in that range), found on a fine grid with 0.2% slack.
fn check_against(image: &Image, radiance: impl Fn(f64, f64) -> f64) {
    for py in 0..SIZE {
        for px in 0..SIZE {
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for i in 0..=8 {
                for j in 0..=8 {
                    let (x, z) = floor_point(
                        f64::from(px) + f64::from(i) / 8.0,
                        f64::from(py) + f64::from(j) / 8.0,
                    );
                    let l = radiance(x, z);
                    lo = lo.min(l);
                    hi = hi.max(l);
                }
            }
            let value = f64::from(image.get(px, py)[0]);
            assert!(
                value >= lo * 0.998 - 1e-6 && value <= hi * 1.002 + 1e-6,
                "pixel ({px},{py}): {value} outside [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn a_point_light_over_a_diffuse_plane_gives_rho_i_cos_over_pi_r2() {
    let (intensity, h) = (3.0, 1.2);
    let prepared = floor_with_light(
        "point-light",
        json!({"type": "point", "intensity": intensity, "color": [1.0, 1.0, 1.0]}),
        json!({"translation": [0.3, h, -0.2]}),
    );
    let image = render_direct(&prepared);
    check_against(&image, |x, z| {
        let r2 = (x - 0.3).powi(2) + h * h + (z + 0.2).powi(2);
        let cos = h / r2.sqrt();
        ALBEDO / PI * intensity * cos / r2
    });
}

#[test]
fn a_directional_light_gives_rho_e_cos_over_pi_everywhere() {
    let irradiance = 2.0;
    // The node turned -60 degrees about X: its -Z becomes (0, -cos 30, -sin 30), 30 degrees off
    // the floor's normal.
    let angle: f64 = 30f64.to_radians();
    let half_turn = -(90f64.to_radians() - angle) / 2.0;
    let prepared = floor_with_light(
        "directional-light",
        json!({"type": "directional", "intensity": irradiance}),
        json!({"rotation": [half_turn.sin(), 0.0, 0.0, half_turn.cos()]}),
    );
    let direction = prepared.scene.lights[0].direction;
    let cos = f64::from(-direction.y);
    assert!(
        (cos - angle.cos()).abs() < 1e-5,
        "light direction {direction}"
    );
    let image = render_direct(&prepared);
    check_against(&image, |_, _| ALBEDO / PI * irradiance * cos);
}

#[test]
fn a_diffusely_transmitting_floor_passes_its_share_of_light_from_below() {
    // KHR_materials_diffuse_transmission without a specular layer: reflected light of colour
    // (1 - share) base, transmitted light of colour share x transmission colour (not tinted by
    // the base), each Lambertian. A directional light 30 degrees off the normal from below,
    // then from above; the camera is above.
    let (irradiance, share, base, tint) = (2.0, 0.3, 0.5, 0.9);
    let mut material = common::lambertian_json([base as f32, 0.4, 0.3]);
    material["extensions"]["KHR_materials_diffuse_transmission"] = json!({
        "diffuseTransmissionFactor": share,
        "diffuseTransmissionColorFactor": [tint, 0.6, 0.2]
    });
    let angle: f64 = 30f64.to_radians();
    for (from_below, expected) in [
        (true, share * tint / PI * irradiance * angle.cos()),
        (false, (1.0 - share) * base / PI * irradiance * angle.cos()),
    ] {
        // -Z turned onto (0, +-cos 30, -sin 30) about X.
        let turn = if from_below {
            (90f64.to_radians() + angle) / 2.0
        } else {
            -(90f64.to_radians() - angle) / 2.0
        };
        let prepared = floor_of(
            if from_below {
                "diffuse-transmission-below"
            } else {
                "diffuse-transmission-above"
            },
            material.clone(),
            json!({"type": "directional", "intensity": irradiance}),
            json!({"rotation": [turn.sin(), 0.0, 0.0, turn.cos()]}),
        );
        let direction = prepared.scene.lights[0].direction;
        assert!(
            (f64::from(direction.y.abs()) - angle.cos()).abs() < 1e-5
                && (direction.y > 0.0) == from_below,
            "light direction {direction}"
        );
        let image = render_direct(&prepared);
        check_against(&image, |_, _| expected);
    }
}

#[test]
fn light_leaving_a_volume_is_absorbed_only_inside_it() {
    // A slab 1 m thick between two 20x20 m faces (y = 0 facing up, y = -1 facing down) of a
    // white diffusely transmitting material (share 1, no specular layer) bounding an
    // absorbing volume (sigma = -ln(colour) / distance), lit from below by a directional
    // light, seen from above with two bounces: light reaches the camera only by entering the
    // top face (cosine-distributed), crossing the slab (e^(-sigma / mu)) and meeting the
    // light's next-event estimate at the bottom face, whose shadow ray leaves the volume.
    //   L = E / pi^2 * 2 pi * int_0^1 mu e^(-sigma / mu) dmu
    let (irradiance, color, distance) = (2.0f64, 0.5f64, 1.4f64);
    let sigma = -color.ln() / distance;
    let dir = common::temp_dir("volume-shadow-ray");
    let mut doc = Doc::default();
    let top = y_square(&mut doc, 10.0, 0.0, true);
    let bottom = y_square(&mut doc, 10.0, -1.0, false);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let mut wax = common::lambertian_json([0.3, 0.3, 0.3]);
    wax["extensions"]["KHR_materials_diffuse_transmission"] =
        json!({"diffuseTransmissionFactor": 1.0});
    wax["extensions"]["KHR_materials_volume"] = json!({
        "thicknessFactor": 1.0, "attenuationDistance": distance, "attenuationColor": [color, color, color]});
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular",
                           "KHR_materials_diffuse_transmission", "KHR_materials_volume"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": irradiance}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, CAMERA_HEIGHT, 0.0], "rotation": [-half, 0.0, 0.0, half]},
            // -Z turned onto +Y: the light travels up.
            {"rotation": [half, 0.0, 0.0, half], "extensions": {"KHR_lights_punctual": {"light": 0}}}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": top}, "indices": indices, "material": 0},
            {"attributes": {"POSITION": bottom}, "indices": indices, "material": 0}
        ]}],
        "materials": [wax]
    });
    let prepared = PreparedScene::load(&write_value(
        &dir,
        "slab",
        &doc,
        &rest,
        Container::ExternalBin,
    ))
    .unwrap();
    assert!(prepared.scene.lights[0].direction.y > 0.999);
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp: 64,
        max_bounces: 2,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    let image = render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0;
    // Composite Simpson; the integrand vanishes with all its derivatives at mu = 0.
    let n = 4096;
    let g = |mu: f64| {
        if mu > 0.0 {
            mu * (-sigma / mu).exp()
        } else {
            0.0
        }
    };
    let inner: f64 = (1..n)
        .map(|k| g(f64::from(k) / f64::from(n)) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    let integral = (inner + g(1.0)) / (3.0 * f64::from(n));
    let expected = irradiance / (PI * PI) * 2.0 * PI * integral;
    let values: Vec<f64> = (0..SIZE * SIZE)
        .map(|i| f64::from(image.get(i % SIZE, i / SIZE)[0]))
        .collect();
    let count = values.len() as f64;
    let mean = values.iter().sum::<f64>() / count;
    let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (count - 1.0)).sqrt();
    let error = spread / count.sqrt();
    println!("slab: {mean:.5} +- {error:.5}, closed form {expected:.5}");
    assert!(
        (mean - expected).abs() <= 5.0 * error + 1e-3 * expected,
        "slab radiance {mean} +- {error}, closed form {expected}"
    );
}

/// Unpolarised Fresnel reflectance of a smooth interface of relative index eta at cos theta.
fn fresnel(cos_i: f64, eta: f64) -> f64 {
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

#[test]
fn a_point_light_shines_through_a_thin_window() {
    // The floor of floor_with_light under a smooth thin glass pane at y = 4 (the camera at
    // y = 3 is below it), lit by a point light at y = 5 above it. Next-event estimation
    // passes the pane: rho / pi I cos / r^2 (1 - F(cos)), F the pane's Fresnel reflectance
    // (one interface, as the thin-walled model has it), exactly.
    let (intensity, light_y, ior) = (30.0, 5.0, 1.5);
    let dir = common::temp_dir("point-light-window");
    let mut doc = Doc::default();
    let floor = y_square(&mut doc, 10.0, 0.0, true);
    let pane = y_square(&mut doc, 40.0, 4.0, true);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_specular", "KHR_materials_transmission"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": intensity}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, CAMERA_HEIGHT, 0.0], "rotation": [-half, 0.0, 0.0, half]},
            {"translation": [0.4, light_y, -0.3], "extensions": {"KHR_lights_punctual": {"light": 0}}}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": floor}, "indices": indices, "material": 0},
            {"attributes": {"POSITION": pane}, "indices": indices, "material": 1}
        ]}],
        "materials": [common::lambertian_json([ALBEDO as f32; 3]), window_glass([1.0; 3])]
    });
    let path = write_value(&dir, "window", &doc, &rest, Container::ExternalBin);
    let prepared = PreparedScene::load(&path).unwrap();
    let image = render_direct(&prepared);
    check_against(&image, |x, z| {
        let r2 = (x - 0.4).powi(2) + light_y * light_y + (z + 0.3).powi(2);
        let cos = light_y / r2.sqrt();
        ALBEDO / PI * intensity * cos / r2 * (1.0 - fresnel(cos, ior))
    });
}

/// A room lit through a window: a 2x2 m lamp (emitting down) at y = 3.5 above a smooth thin
/// glass pane at y = 2.5 over a diffuse floor, seen from y = 1.2 under the pane; the film sums
/// of `sampling` with 4 bounces.
fn window_room(sampling: Sampling, spp: u32) -> bounce::film::FilmState {
    let dir = common::temp_dir(&format!("window-room-{sampling:?}"));
    let mut doc = Doc::default();
    let floor = y_square(&mut doc, 6.0, 0.0, true);
    let pane = y_square(&mut doc, 6.0, 2.5, true);
    let lamp = y_square(&mut doc, 1.0, 3.5, false);
    let indices = doc.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.3, 1.2, 0.2], "rotation": [-half, 0.0, 0.0, half]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 1.2, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": floor}, "indices": indices, "material": 0},
            {"attributes": {"POSITION": pane}, "indices": indices, "material": 1},
            {"attributes": {"POSITION": lamp}, "indices": indices, "material": 2}
        ]}],
        "materials": [
            common::lambertian_json([0.6, 0.5, 0.4]),
            window_glass([0.9, 0.95, 1.0]),
            {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]},
             "emissiveFactor": [1.0, 0.9, 0.8],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8.0}}}
        ]
    });
    let path = write_value(&dir, "room", &doc, &rest, Container::ExternalBin);
    let prepared = PreparedScene::load(&path).unwrap();
    let settings = RenderSettings {
        width: Some(SIZE),
        height: Some(SIZE),
        spp,
        max_bounces: 4,
        sampling,
        ..RenderSettings::default()
    };
    common::render_film(&prepared, &settings)
}

/// The image's mean radiance (red) and its standard error from the film's second moments,
/// and the mean per-sample variance.
fn mean_and_error(state: &bounce::film::FilmState) -> (f64, f64, f64) {
    let pixels = state.film.len() as f64;
    let (mut mean, mut variance_of_mean, mut sample_variance) = (0.0, 0.0, 0.0);
    for (sum, square) in state.film.iter().zip(&state.moments) {
        let n = f64::from(sum[3]);
        let m = f64::from(sum[0]) / n;
        let v = (f64::from(square[0]) / n - m * m).max(0.0) * n / (n - 1.0);
        mean += m / pixels;
        variance_of_mean += v / n / (pixels * pixels);
        sample_variance += v / pixels;
    }
    (mean, variance_of_mean.sqrt(), sample_variance)
}

#[test]
fn light_through_a_window_is_found_by_every_estimator_alike() {
    // BSDF sampling alone (paths pass the pane and find the lamp), light sampling alone
    // (shadow rays pass the pane) and their MIS combination estimate the same image; light
    // sampling and MIS with much less noise than BSDF sampling.
    let bsdf = mean_and_error(&window_room(Sampling::Bsdf, 256));
    let light = mean_and_error(&window_room(Sampling::Light, 64));
    let mis = mean_and_error(&window_room(Sampling::Mis, 64));
    for (name, r) in [("BSDF", bsdf), ("light", light), ("MIS", mis)] {
        println!(
            "{name:>5} sampling: mean {:.5} +- {:.5}, per-sample variance {:.4}",
            r.0, r.1, r.2
        );
    }
    assert!(mis.0 > 0.01, "the room is dark: {mis:?}");
    for (name, r) in [("BSDF", bsdf), ("light", light)] {
        let error = (r.1 * r.1 + mis.1 * mis.1).sqrt();
        assert!(
            (r.0 - mis.0).abs() <= 5.0 * error,
            "{name} sampling {} +- {}, MIS {} +- {}",
            r.0,
            r.1,
            mis.0,
            mis.1
        );
    }
    println!(
        "per-sample variance of MIS relative to BSDF sampling: {:.3}",
        mis.2 / bsdf.2
    );
}

#[test]
fn a_spot_light_follows_the_spec_cone_falloff() {
    let (intensity, h) = (4.0, 1.0);
    let (inner, outer): (f64, f64) = (0.3, 0.6);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    // Pointing straight down: rotate the node's -Z onto -Y.
    let prepared = floor_with_light(
        "spot-light",
        json!({"type": "spot", "intensity": intensity, "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}),
        json!({"translation": [0.0, h, 0.0], "rotation": [-half, 0.0, 0.0, half]}),
    );
    let image = render_direct(&prepared);
    check_against(&image, |x, z| {
        let r2 = x * x + h * h + z * z;
        let cos = h / r2.sqrt();
        // KHR_lights_punctual: a squared linear ramp in cos between the outer and inner cones.
        let t = ((cos - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0);
        ALBEDO / PI * intensity * cos / r2 * t * t
    });
    // The cone is visible: the centre is lit and the corners are dark.
    assert!(image.get(SIZE / 2, SIZE / 2)[0] > 0.1);
    assert_eq!(image.get(0, 0)[0], 0.0);
}

fn cornell(width: u32, spp: u32, seed: u32, sampling: Sampling) -> Image {
    cornell_with(width, spp, seed, sampling, SamplerKind::Sobol)
}

fn cornell_with(
    width: u32,
    spp: u32,
    seed: u32,
    sampling: Sampling,
    sampler: SamplerKind,
) -> Image {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let settings = RenderSettings {
        width: Some(width),
        height: Some(width),
        spp,
        seed,
        sampling,
        sampler,
        ..RenderSettings::default()
    };
    let context = common::gpu();
    render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
        .unwrap()
        .0
}

#[test]
fn mis_bsdf_only_and_light_only_converge_to_the_same_image() {
    let modes = [
        (Sampling::Mis, 128),
        (Sampling::Light, 128),
        (Sampling::Bsdf, 1024),
    ];
    common::assert_strategies_agree("Cornell box", &modes, |mode, spp, seed| {
        cornell(32, spp, seed, mode)
    });
}

#[test]
fn nee_with_mis_beats_bsdf_sampling_and_matches_mitsuba_at_64_spp() {
    let root = common::repo().join("tests/data");
    let (reference, _) = read_exr(&root.join("cornell-box-ref.exr")).unwrap();
    let (mitsuba, _) = read_exr(&root.join("cornell-box-mitsuba-64spp.exr")).unwrap();
    let mitsuba_error = common::rel_mse(&mitsuba, &reference, &reference);
    let error = |sampling, seed| {
        common::rel_mse(
            &cornell(reference.width, 64, seed, sampling),
            &reference,
            &reference,
        )
    };
    let mis = (error(Sampling::Mis, 31) + error(Sampling::Mis, 32)) / 2.0;
    let bsdf = (error(Sampling::Bsdf, 31) + error(Sampling::Bsdf, 32)) / 2.0;
    println!("relMSE at 64 spp: NEE+MIS {mis:.3e}, BSDF only {bsdf:.3e} ({:.1}x), Mitsuba 3 {mitsuba_error:.3e}", bsdf / mis);
    assert!(
        bsdf >= 5.0 * mis,
        "NEE+MIS {mis:.3e} is not 5x below BSDF sampling {bsdf:.3e}"
    );
    assert!(
        mis <= mitsuba_error,
        "NEE+MIS {mis:.3e} vs Mitsuba's own 64 spp {mitsuba_error:.3e}"
    );
}

#[test]
fn clamping_caps_each_sample_and_darkens_only_what_exceeds_it() {
    let prepared = PreparedScene::load(&common::scene_path("cornell-box.gltf")).unwrap();
    let render = |clamp| {
        let settings = RenderSettings {
            width: Some(16),
            height: Some(16),
            spp: 16,
            clamp,
            ..RenderSettings::default()
        };
        let context = common::gpu();
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
            .unwrap()
            .0
    };
    let free = render(None);
    let capped = render(Some(1.0));
    // The light itself (radiance 17) is seen directly: capped at 1 there, untouched in pixels
    // whose every sample stays under 1.
    let brightest = free.pixels.iter().map(|p| p[0]).fold(0.0, f32::max);
    assert!(brightest > 5.0, "the light should be visible: {brightest}");
    assert!(capped
        .pixels
        .iter()
        .all(|p| p[..3].iter().all(|c| *c <= 1.0 + 1e-6)));
    let unchanged = free
        .pixels
        .iter()
        .zip(&capped.pixels)
        .filter(|(f, c)| f[..3].iter().all(|v| *v < 0.5) && f == c)
        .count();
    assert!(unchanged > 0, "dim pixels should be untouched");
}

#[test]
fn sobol_points_beat_independent_samples_at_equal_spp() {
    let (reference, _) = read_exr(&common::repo().join("tests/data/cornell-box-ref.exr")).unwrap();
    let error = |sampler, seed| {
        let image = cornell_with(reference.width, 64, seed, Sampling::Mis, sampler);
        common::rel_mse(&image, &reference, &reference)
    };
    let sobol = (error(SamplerKind::Sobol, 41) + error(SamplerKind::Sobol, 42)) / 2.0;
    let independent =
        (error(SamplerKind::Independent, 41) + error(SamplerKind::Independent, 42)) / 2.0;
    println!(
        "relMSE at 64 spp: Sobol {sobol:.3e}, independent {independent:.3e} ({:.2}x)",
        independent / sobol
    );
    assert!(
        sobol < independent,
        "Sobol {sobol:.3e} vs independent {independent:.3e}"
    );
}

/// The view factor from a point to a w x l rectangle parallel to it at distance h, with one
/// corner straight above the point (Howell's catalogue of configuration factors, B-2).
fn corner_view_factor(w: f64, l: f64, h: f64) -> f64 {
    let (a, b) = (w / h, l / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
}

#[test]
fn two_million_emissive_triangles_light_a_floor_as_the_closed_form_says() {
    // A 100 m x 100 m ceiling of 1040 x 1040 quads (2,163,200 emissive triangles, radiance 1,
    // black, facing down) 1 m above a diffuse floor: the floor's radiance under its centre
    // is albedo * L * F, with F the ceiling's view factor from there. Their lights take
    // 132 MiB, more than one storage binding holds on lavapipe
    // (maxStorageBufferRange): the light table is not bounded by one.
    const QUADS: u32 = 1040;
    const HALF: f32 = 50.0;
    let dir = common::temp_dir("million-lights");
    let floor: [[f32; 3]; 4] = [
        [-60.0, 0.0, 60.0],
        [60.0, 0.0, 60.0],
        [60.0, 0.0, -60.0],
        [-60.0, 0.0, -60.0],
    ];
    let mut positions: Vec<[f32; 3]> = floor.to_vec();
    for j in 0..=QUADS {
        for i in 0..=QUADS {
            let x = -HALF + 2.0 * HALF * i as f32 / QUADS as f32;
            let z = -HALF + 2.0 * HALF * j as f32 / QUADS as f32;
            positions.push([x, 1.0, z]);
        }
    }
    let mut indices: Vec<u32> = vec![0, 1, 2, 0, 2, 3];
    let row = QUADS + 1;
    for j in 0..QUADS {
        for i in 0..QUADS {
            let v = 4 + j * row + i;
            // Clockwise seen from above: the front (counter-clockwise) face looks down.
            indices.extend([v, v + 1, v + row + 1, v, v + row + 1, v + row]);
        }
    }
    let mut doc = Doc::default();
    let positions = doc.floats(&positions, true);
    let floor_indices = doc.indices(&indices[..6], UNSIGNED_INT);
    let ceiling_indices = doc.indices(&indices[6..], UNSIGNED_INT);
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, 0.5, 0.0], "rotation": [-half, 0.0, 0.0, half]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.01}}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": positions}, "indices": floor_indices, "material": 0},
            {"attributes": {"POSITION": positions}, "indices": ceiling_indices, "material": 1}
        ]}],
        "materials": [
            common::lambertian_json([ALBEDO as f32; 3]),
            {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]}, "emissiveFactor": [1.0, 1.0, 1.0]}
        ]
    });
    let path = write_value(&dir, "ceiling", &doc, &rest, Container::ExternalBin);
    let prepared = PreparedScene::load(&path).unwrap();
    let lights = prepared.arrays.lights.lights.len();
    assert_eq!(
        lights,
        2 * (QUADS * QUADS) as usize,
        "every ceiling triangle is a light"
    );
    let light_bytes = std::mem::size_of_val(prepared.arrays.lights.lights.as_slice());
    assert!(light_bytes > 1 << 27, "{light_bytes} bytes of lights");

    let render = |seed| {
        let settings = RenderSettings {
            width: Some(SIZE),
            height: Some(SIZE),
            spp: 16,
            seed,
            ..RenderSettings::default()
        };
        let context = common::gpu();
        render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)
            .unwrap()
            .0
    };
    let (mean, sigma) = common::mean_and_sigma(&render(1), &render(2));
    let h = 1.0;
    let expected = ALBEDO * 4.0 * corner_view_factor(f64::from(HALF), f64::from(HALF), h);
    println!("2M emissive triangles: floor {mean} +- {sigma}, closed form {expected}");
    assert!(
        (mean - expected).abs() <= 4.0 * sigma + 1e-4,
        "floor radiance {mean} +- {sigma} vs {expected}"
    );
}
