//! Render settings as checkpoint header pairs, in both directions: what `resume` needs to
//! render the same samples again. Run-time choices (time budget, batch size, submission
//! length, the full kernel) are not stored; the resuming command gives its own.

use std::path::PathBuf;
use std::str::FromStr;

use super::RecordError;
use crate::film::Aov;
use crate::render::{parse_rgb, CameraOverrides, RenderSettings, DEFAULT_MAX_SUBMISSION};
use crate::scene::EnvironmentSettings;

/// `settings` as header pairs, with the resolved image `size` standing for width and height.
pub fn settings_pairs(settings: &RenderSettings, size: (u32, u32)) -> Vec<(String, String)> {
    let s = settings;
    let env = s.environment.as_ref();
    let optional = |v: Option<f32>| v.map(|x| x.to_string()).unwrap_or_default();
    let [r, g, b] = s.background;
    let animation = s.animation.as_ref();
    let pairs: [(&str, String); 23] = [
        ("width", size.0.to_string()),
        ("height", size.1.to_string()),
        ("seed", s.seed.to_string()),
        ("max_bounces", s.max_bounces.to_string()),
        ("sampling", s.sampling.to_string()),
        ("sampler", s.sampler.to_string()),
        ("energy_compensation", s.energy_compensation.to_string()),
        ("texture_lod", s.texture_lod.to_string()),
        ("clamp", optional(s.clamp)),
        ("background", format!("{r},{g},{b}")),
        ("camera", s.camera.clone().unwrap_or_default()),
        ("camera_overrides", s.camera_overrides.to_header()),
        ("variant", s.variant.clone().unwrap_or_default()),
        (
            "animation",
            animation
                .map(|a| a.animation.clone().unwrap_or_else(|| "0".into()))
                .unwrap_or_default(),
        ),
        ("frame_time", optional(animation.map(|a| a.time))),
        (
            "env",
            env.map(|e| e.path.display().to_string())
                .unwrap_or_default(),
        ),
        (
            "env_rotate",
            env.map_or(0.0, |e| e.rotation_degrees).to_string(),
        ),
        (
            "env_intensity",
            env.map_or(1.0, |e| e.intensity).to_string(),
        ),
        ("env_visible", env.is_none_or(|e| e.visible).to_string()),
        (
            "aovs",
            s.aovs
                .iter()
                .map(|a| a.to_string())
                .collect::<Vec<_>>()
                .join(","),
        ),
        ("noise", optional(s.noise)),
        ("sample_start", s.sample_start.to_string()),
        ("spp", s.spp.to_string()),
    ];
    pairs.into_iter().map(|(k, v)| (k.to_owned(), v)).collect()
}

/// The settings [`settings_pairs`] wrote, from a header's `get`. Keys whose empty value means
/// "none" (clamp, camera, its overrides, the variant, the animation, env, aovs, noise) may
/// be absent; the
/// others must be there and well formed. Run-time choices take their defaults.
pub fn settings_from_pairs<'h>(
    get: impl Fn(&str) -> Option<&'h str>,
) -> Result<RenderSettings, RecordError> {
    let required = |key: &str| get(key).ok_or_else(|| RecordError::missing(key));
    let optional = |key: &str| get(key).unwrap_or("");
    let maybe = |key: &str| -> Result<Option<f32>, RecordError> {
        match optional(key) {
            "" => Ok(None),
            text => parse_value(key, text).map(Some),
        }
    };
    let aov_names = optional("aovs");
    let aovs = aov_names
        .split(',')
        .filter(|name| !name.is_empty())
        .map(str::parse::<Aov>)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|reason| RecordError::invalid("aovs", aov_names, reason))?;
    let background = required("background")?;
    let background = parse_rgb(background)
        .map_err(|reason| RecordError::invalid("background", background, reason))?;
    let overrides = optional("camera_overrides");
    let camera_overrides = CameraOverrides::parse(overrides)
        .map_err(|reason| RecordError::invalid("camera_overrides", overrides, reason))?;
    let environment = match optional("env") {
        "" => None,
        path => Some(EnvironmentSettings {
            path: PathBuf::from(path),
            rotation_degrees: required_value(&get, "env_rotate")?,
            intensity: required_value(&get, "env_intensity")?,
            visible: required_value(&get, "env_visible")?,
        }),
    };
    Ok(RenderSettings {
        width: Some(required_value(&get, "width")?),
        height: Some(required_value(&get, "height")?),
        spp: required_value(&get, "spp")?,
        sample_start: required_value(&get, "sample_start")?,
        time: None,
        noise: maybe("noise")?,
        aovs,
        max_bounces: required_value(&get, "max_bounces")?,
        sampling: required_value(&get, "sampling")?,
        sampler: required_value(&get, "sampler")?,
        clamp: maybe("clamp")?,
        seed: required_value(&get, "seed")?,
        background,
        environment,
        energy_compensation: required_value(&get, "energy_compensation")?,
        // Absent from checkpoints written before textures were filtered: they resume with
        // filtering, as their identity (which names it only when off) says.
        texture_lod: match optional("texture_lod") {
            "" => true,
            text => parse_value("texture_lod", text)?,
        },
        camera: Some(optional("camera").to_owned()).filter(|s| !s.is_empty()),
        camera_overrides,
        variant: Some(optional("variant").to_owned()).filter(|s| !s.is_empty()),
        animation: match optional("animation") {
            "" => None,
            name => {
                let time: f32 = required_value(&get, "frame_time")?;
                if !time.is_finite() {
                    let text = optional("frame_time");
                    return Err(RecordError::invalid(
                        "frame_time",
                        text,
                        "not a finite time",
                    ));
                }
                Some(crate::scene::AnimationChoice {
                    animation: Some(name.to_owned()),
                    time,
                })
            }
        },
        batch: None,
        full_kernel: false,
        max_submission: DEFAULT_MAX_SUBMISSION,
    })
}

/// The value of `key`, which must be present, parsed.
pub(super) fn required_value<'h, T: FromStr>(
    get: &impl Fn(&str) -> Option<&'h str>,
    key: &str,
) -> Result<T, RecordError>
where
    T::Err: std::fmt::Display,
{
    parse_value(key, get(key).ok_or_else(|| RecordError::missing(key))?)
}

/// Parses one header value, naming the key and the value when it is not well formed.
fn parse_value<T: FromStr>(key: &str, text: &str) -> Result<T, RecordError>
where
    T::Err: std::fmt::Display,
{
    text.parse()
        .map_err(|e: T::Err| RecordError::invalid(key, text, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{LookAt, SamplerKind, Sampling};
    use std::time::Duration;

    fn lookup<'p>(pairs: &'p [(String, String)]) -> impl Fn(&str) -> Option<&'p str> {
        move |key| {
            pairs
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
        }
    }

    /// Settings that differ from the defaults in every stored field.
    fn unusual() -> RenderSettings {
        RenderSettings {
            width: Some(33),
            height: Some(17),
            spp: 96,
            sample_start: 32,
            noise: Some(0.015),
            aovs: vec![Aov::Depth, Aov::Albedo],
            max_bounces: 5,
            sampling: Sampling::Light,
            clamp: Some(12.5),
            sampler: SamplerKind::Independent,
            seed: 7,
            background: [0.25, 0.5, 1.0e-7],
            environment: Some(EnvironmentSettings {
                path: PathBuf::from("dir with space/sky.exr"),
                rotation_degrees: -33.3,
                intensity: 2.5,
                visible: false,
            }),
            energy_compensation: false,
            texture_lod: false,
            camera: Some("Top view".into()),
            camera_overrides: CameraOverrides {
                look: Some(LookAt {
                    from: glam::Vec3::new(1.0, 2.0, 3.0),
                    at: glam::Vec3::new(0.1, -0.2, 0.3),
                    up: glam::Vec3::Y,
                }),
                yfov: Some(0.6),
                aperture: 0.05,
                focus_distance: Some(4.0),
            },
            animation: Some(crate::scene::AnimationChoice {
                animation: Some("Walk cycle".into()),
                time: 1.25,
            }),
            ..RenderSettings::default()
        }
    }

    #[test]
    fn stored_settings_read_back_the_same() {
        for settings in [RenderSettings::default(), unusual()] {
            let size = (settings.width.unwrap_or(64), settings.height.unwrap_or(48));
            let pairs = settings_pairs(&settings, size);
            let back = settings_from_pairs(lookup(&pairs)).unwrap();
            let expected = RenderSettings {
                width: Some(size.0),
                height: Some(size.1),
                ..settings.clone()
            };
            assert_eq!(back, expected);
        }
    }

    #[test]
    fn run_time_choices_are_not_stored() {
        let settings = RenderSettings {
            time: Some(Duration::from_secs(5)),
            batch: Some(3),
            full_kernel: true,
            max_submission: Duration::from_millis(7),
            ..RenderSettings::default()
        };
        let pairs = settings_pairs(&settings, (8, 8));
        // Nothing of them reaches the header...
        assert_eq!(pairs, settings_pairs(&RenderSettings::default(), (8, 8)));
        // ...and reading it back gives the defaults.
        let back = settings_from_pairs(lookup(&pairs)).unwrap();
        assert_eq!(back.time, None);
        assert_eq!(back.batch, None);
        assert!(!back.full_kernel);
        assert_eq!(back.max_submission, DEFAULT_MAX_SUBMISSION);
    }

    #[test]
    fn a_missing_or_malformed_value_is_named() {
        let pairs = settings_pairs(&unusual(), (33, 17));
        let without = |key: &str| -> Vec<(String, String)> {
            pairs.iter().filter(|(k, _)| k != key).cloned().collect()
        };
        let error = settings_from_pairs(lookup(&without("seed"))).unwrap_err();
        assert_eq!(error.to_string(), "the checkpoint has no \"seed\"");

        let mut bad = pairs.clone();
        for (k, v) in &mut bad {
            if k == "sampler" {
                *v = "halton".into();
            }
        }
        let error = settings_from_pairs(lookup(&bad)).unwrap_err().to_string();
        assert!(
            error.contains("\"sampler\"") && error.contains("halton"),
            "{error}"
        );

        // Keys whose empty value means none may be absent (older checkpoints lack some).
        let mut lean = without("camera_overrides");
        lean.retain(|(k, _)| k != "aovs" && k != "noise" && k != "clamp" && k != "env");
        let back = settings_from_pairs(lookup(&lean)).unwrap();
        assert_eq!(back.camera_overrides, CameraOverrides::default());
        assert!(back.aovs.is_empty() && back.environment.is_none());
        // Checkpoints from before texture filtering resume with it, as their identity says.
        assert!(
            settings_from_pairs(lookup(&without("texture_lod")))
                .unwrap()
                .texture_lod
        );
    }
}
