//! A render's identity: every setting that decides what its samples are, as `key=value`
//! pairs. Two renders can be resumed into or merged with each other only when their
//! identities agree; the sample range and the budgets may differ.

use crate::render::{Camera, RenderSettings};
use crate::scene::Projection;

/// The identity pairs of `settings` with the resolved image `size` and `camera`.
pub fn identity_pairs(
    settings: &RenderSettings,
    size: (u32, u32),
    camera: &Camera,
) -> Vec<(String, String)> {
    let v = |x: glam::Vec3| format!("{},{},{}", x.x, x.y, x.z);
    let [r, g, b] = settings.background;
    let aovs: Vec<String> = settings.aovs.iter().map(|a| a.to_string()).collect();
    let projection = match camera.projection {
        Projection::Perspective { yfov } => format!("yfov={yfov}"),
        // The image keeps ymag; xmag only decides the default aspect ratio.
        Projection::Orthographic { ymag, .. } => format!("ymag={ymag}"),
    };
    // A lens is named only when there is one, so pinhole identities are what they were.
    let lens = if camera.aperture > 0.0 {
        format!(
            ";aperture={};focus={}",
            camera.aperture, camera.focus_distance
        )
    } else {
        String::new()
    };
    let mut pairs: Vec<(String, String)> = vec![
        ("size".into(), format!("{}x{}", size.0, size.1)),
        ("seed".into(), settings.seed.to_string()),
        ("max_bounces".into(), settings.max_bounces.to_string()),
        ("sampling".into(), settings.sampling.to_string()),
        ("sampler".into(), settings.sampler.to_string()),
        (
            "clamp".into(),
            settings.clamp.map(|c| c.to_string()).unwrap_or_default(),
        ),
        ("background".into(), format!("{r},{g},{b}")),
        (
            "energy_compensation".into(),
            settings.energy_compensation.to_string(),
        ),
        (
            "environment".into(),
            settings
                .environment
                .as_ref()
                .map(|e| e.identity())
                .unwrap_or_else(|| "none".into()),
        ),
        (
            "camera".into(),
            format!(
                "{};{};{};{projection};znear={}{lens}",
                v(camera.position),
                v(camera.forward),
                v(camera.up),
                camera.znear,
            ),
        ),
        ("aovs".into(), aovs.join(",")),
    ];
    // Named only when off, so identities of filtered renders are what they were.
    if !settings.texture_lod {
        pairs.push(("texture_lod".into(), "false".into()));
    }
    // Named only when chosen, so identities without a variant are what they were.
    // Spaces would split the pair in `identity_differences`, so they are escaped.
    if let Some(variant) = &settings.variant {
        let escaped = variant.replace('%', "%25").replace(' ', "%20");
        pairs.push(("variant".into(), escaped));
    }
    // Likewise the animation pose: by name (escaped the same way) and time.
    if let Some(choice) = &settings.animation {
        let name = choice.animation.as_deref().unwrap_or("0");
        let escaped = name.replace('%', "%25").replace(' ', "%20");
        pairs.push(("animation".into(), format!("{escaped}@{}", choice.time)));
    }
    pairs
}

/// One line "key=value key=value" of identity pairs, for file headers.
pub fn join_identity(pairs: &[(String, String)]) -> String {
    pairs
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Which identity keys differ between two `join_identity` strings, with both values.
pub fn identity_differences(a: &str, b: &str) -> Vec<String> {
    let parse = |s: &str| -> Vec<(String, String)> {
        s.split(' ')
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    };
    let (a, b) = (parse(a), parse(b));
    let mut out = Vec::new();
    for (k, va) in &a {
        match b.iter().find(|(kb, _)| kb == k) {
            Some((_, vb)) if vb == va => {}
            Some((_, vb)) => out.push(format!("{k}: {va} vs {vb}")),
            None => out.push(format!("{k}: {va} vs (absent)")),
        }
    }
    for (k, vb) in &b {
        if !a.iter().any(|(ka, _)| ka == k) {
            out.push(format!("{k}: (absent) vs {vb}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_differences_name_the_keys() {
        let a = "size=8x8 seed=1 aovs=";
        let b = "size=8x8 seed=2 aovs=";
        assert_eq!(identity_differences(a, b), vec!["seed: 1 vs 2".to_string()]);
        assert!(identity_differences(a, a).is_empty());
        assert_eq!(
            identity_differences("seed=1", "seed=1 aovs=depth"),
            vec!["aovs: (absent) vs depth".to_string()]
        );
    }

    /// The camera framing the unit cube, as the identity tests see it.
    fn unit_camera() -> Camera {
        let bounds = crate::scene::Bounds {
            min: glam::Vec3::ZERO,
            max: glam::Vec3::ONE,
        };
        Camera::framing(&bounds, 1.0, 0.7)
    }

    /// The identity of an 8x8 render of the unit cube with `settings`.
    fn joined(settings: &RenderSettings) -> String {
        join_identity(&identity_pairs(settings, (8, 8), &unit_camera()))
    }

    #[test]
    fn a_lens_is_named_only_when_there_is_one() {
        let settings = RenderSettings::default();
        let mut camera = unit_camera();
        let seen_by = |c: &Camera| join_identity(&identity_pairs(&settings, (8, 8), c));
        assert!(!seen_by(&camera).contains("aperture"));
        camera.aperture = 0.1;
        camera.focus_distance = 2.0;
        assert!(seen_by(&camera).contains(";aperture=0.1;focus=2 "));
    }

    #[test]
    fn unfiltered_textures_are_named_only_when_chosen() {
        let filtered = joined(&RenderSettings::default());
        assert!(!filtered.contains("texture_lod"));
        let raw = RenderSettings {
            texture_lod: false,
            ..RenderSettings::default()
        };
        assert_eq!(
            identity_differences(&filtered, &joined(&raw)),
            vec!["texture_lod: (absent) vs false".to_string()]
        );
    }

    #[test]
    fn a_variant_is_named_only_when_chosen_with_its_spaces_escaped() {
        let plain = joined(&RenderSettings::default());
        assert!(!plain.contains("variant"));
        let chosen = |name: &str| {
            joined(&RenderSettings {
                variant: Some(name.into()),
                ..RenderSettings::default()
            })
        };
        let peacock = chosen("Peacock Velvet");
        assert!(peacock.ends_with(" variant=Peacock%20Velvet"), "{peacock}");
        assert_eq!(
            identity_differences(&peacock, &chosen("Mango Velvet")),
            vec!["variant: Peacock%20Velvet vs Mango%20Velvet".to_string()]
        );
    }

    #[test]
    fn an_animation_pose_is_named_only_when_chosen_with_its_time() {
        let plain = joined(&RenderSettings::default());
        assert!(!plain.contains("animation"));
        let posed = |time: f32| {
            joined(&RenderSettings {
                animation: Some(crate::scene::AnimationChoice {
                    animation: Some("Walk cycle".into()),
                    time,
                }),
                ..RenderSettings::default()
            })
        };
        assert!(
            posed(1.0).ends_with(" animation=Walk%20cycle@1"),
            "{}",
            posed(1.0)
        );
        assert_eq!(
            identity_differences(&posed(1.0), &posed(1.5)),
            vec!["animation: Walk%20cycle@1 vs Walk%20cycle@1.5".to_string()]
        );
    }
}
