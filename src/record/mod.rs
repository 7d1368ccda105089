//! The render record: what identifies a render and how it travels through its files. One
//! place owns the settings as header pairs in both directions, the header keys, the scene
//! fingerprint, the film state in a checkpoint and back, the check that a checkpoint may be
//! resumed, and sample ranges; `resume` and `merge` build on it.
//!
//! A render writes its record twice: as EXR attributes beside the image (read by `merge`,
//! which needs the fingerprint, the identity and the sample range) and as a checkpoint
//! header (read by `resume`, which needs every stored setting to render the same samples).

mod fingerprint;
mod identity;
pub mod keys;
mod sample_range;
mod settings_pairs;

pub use fingerprint::scene_fingerprint;
pub use identity::{identity_differences, identity_pairs, join_identity};
pub use sample_range::{coalesce, format_sample_ranges, parse_sample_range, parse_sample_ranges};
use settings_pairs::required_value;
pub use settings_pairs::{settings_from_pairs, settings_pairs};

use std::path::{Path, PathBuf};

use crate::denoise::DenoiseQuality;
use crate::film::checkpoint::Checkpoint;
use crate::film::{AovSums, FilmState};
use crate::output::{Metadata, PngSettings};
use crate::render::{Camera, RenderSettings};
use keys::checkpoint as ck;

/// Why a checkpoint's record could not be read, or may not be continued.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("the checkpoint has no {key:?}")]
    Missing { key: String },
    #[error("the checkpoint's {key:?} is not valid: {value:?} ({reason})")]
    Invalid {
        key: String,
        value: String,
        reason: String,
    },
    #[error("the checkpoint has no {name} buffer")]
    MissingBuffer { name: &'static str },
    #[error(
        "cannot resume {path}: it was made with different settings: {}",
        differences.join("; ")
    )]
    Differs {
        path: PathBuf,
        differences: Vec<String>,
    },
    #[error("{path} already has {done} spp, more than the target {target}")]
    PastTarget {
        path: PathBuf,
        done: u32,
        target: u32,
    },
}

impl RecordError {
    fn missing(key: &str) -> RecordError {
        RecordError::Missing { key: key.into() }
    }
    fn invalid(key: &str, value: &str, reason: impl Into<String>) -> RecordError {
        RecordError::Invalid {
            key: key.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

/// Everything a render's files record about it: the scene, the settings (with the image size
/// and camera they resolved to), and where its outputs go and how they are tone mapped.
#[derive(Clone, Debug)]
pub struct RenderRecord {
    /// The scene file, as the user named it (resume loads it again from here).
    pub scene_path: PathBuf,
    /// [`scene_fingerprint`] of the scene as loaded.
    pub scene_fingerprint: String,
    pub settings: RenderSettings,
    pub size: (u32, u32),
    pub camera: Camera,
    pub outputs: Vec<PathBuf>,
    pub png: PngSettings,
    /// The outputs also get the image denoised at this quality (`--denoise`): outside the
    /// settings identity, since it changes no sample.
    pub denoise: Option<DenoiseQuality>,
}

impl RenderRecord {
    /// The settings identity as one line ([`join_identity`] of [`identity_pairs`]).
    pub fn identity(&self) -> String {
        join_identity(&identity_pairs(&self.settings, self.size, &self.camera))
    }

    /// The EXR attributes of an output holding `state`: what `merge` reads.
    pub fn exr_metadata(&self, state: &FilmState) -> Metadata {
        let start = self.settings.sample_start;
        vec![
            (keys::VERSION_KEY.into(), env!("CARGO_PKG_VERSION").into()),
            (keys::SCENE_KEY.into(), self.scene_fingerprint.clone()),
            (keys::SETTINGS_KEY.into(), self.identity()),
            (
                keys::SAMPLE_RANGE_KEY.into(),
                format_sample_ranges(&[(
                    u64::from(start),
                    u64::from(start) + u64::from(state.samples_done),
                )]),
            ),
            (keys::SPP_KEY.into(), state.samples_done.to_string()),
        ]
    }

    /// The checkpoint of `state`: this record as its header, the film as its buffers.
    pub fn checkpoint(&self, state: &FilmState) -> Checkpoint {
        let mut header: Vec<(String, String)> = vec![
            (ck::VERSION.into(), env!("CARGO_PKG_VERSION").into()),
            (ck::SCENE.into(), self.scene_path.display().to_string()),
            (ck::SCENE_FINGERPRINT.into(), self.scene_fingerprint.clone()),
            (ck::IDENTITY.into(), self.identity()),
        ];
        header.extend(settings_pairs(&self.settings, self.size));
        header.extend([
            (ck::SAMPLES_DONE.into(), state.samples_done.to_string()),
            (ck::EXPOSURE.into(), self.png.exposure_ev.to_string()),
            (ck::TONEMAP.into(), self.png.tonemap.to_string()),
            (
                ck::DENOISE.into(),
                self.denoise
                    .map_or_else(|| ck::DENOISE_OFF.into(), |q| q.to_string()),
            ),
        ]);
        for (i, out) in self.outputs.iter().enumerate() {
            header.push((
                format!("{}{i}", ck::OUTPUT_PREFIX),
                out.display().to_string(),
            ));
        }
        let mut buffers = vec![
            (ck::FILM.to_string(), state.film.clone()),
            (ck::MOMENTS.to_string(), state.moments.clone()),
        ];
        if let Some(sums) = &state.aovs {
            buffers.push((ck::ALBEDO_DEPTH.into(), sums.albedo_depth.clone()));
            buffers.push((ck::NORMAL.into(), sums.normal.clone()));
        }
        Checkpoint {
            header,
            width: state.width,
            height: state.height,
            buffers,
        }
    }

    /// Refuses to continue the checkpoint `c` (read from `path`) with this record: another
    /// bounce version, other scene data, or settings that decide the samples differently.
    /// Every difference is named.
    pub fn check_resumable(&self, path: &Path, c: &Checkpoint) -> Result<(), RecordError> {
        let mut differences = Vec::new();
        let version = env!("CARGO_PKG_VERSION");
        if c.get(ck::VERSION) != Some(version) {
            differences.push(format!(
                "bounce version: {} vs {version}",
                c.get(ck::VERSION).unwrap_or("?"),
            ));
        }
        if c.get(ck::SCENE_FINGERPRINT) != Some(self.scene_fingerprint.as_str()) {
            differences.push(format!(
                "the scene data changed ({} was rendered from {})",
                path.display(),
                c.get(ck::SCENE).unwrap_or("?")
            ));
        }
        differences.extend(identity_differences(
            c.get(ck::IDENTITY).unwrap_or(""),
            &self.identity(),
        ));
        // Outside the identity but deciding which samples the film holds.
        let stored = |key: &str| c.get(key).unwrap_or("").to_string();
        let noise = self
            .settings
            .noise
            .map(|n| n.to_string())
            .unwrap_or_default();
        if stored("noise") != noise {
            differences.push(format!("noise: {:?} vs {noise:?}", stored("noise")));
        }
        if stored("sample_start") != self.settings.sample_start.to_string() {
            differences.push(format!(
                "sample range start: {} vs {}",
                stored("sample_start"),
                self.settings.sample_start
            ));
        }
        if differences.is_empty() {
            Ok(())
        } else {
            Err(RecordError::Differs {
                path: path.to_path_buf(),
                differences,
            })
        }
    }
}

/// What a checkpoint says to render: the record it was written with, the scene fingerprint
/// aside (the scene is loaded again and fingerprinted then).
#[derive(Clone, Debug)]
pub struct StoredRender {
    pub scene_path: PathBuf,
    pub settings: RenderSettings,
    pub outputs: Vec<PathBuf>,
    pub png: PngSettings,
    pub denoise: Option<DenoiseQuality>,
}

impl StoredRender {
    pub fn from_checkpoint(c: &Checkpoint) -> Result<StoredRender, RecordError> {
        let get = |key: &str| c.get(key);
        let scene = get(ck::SCENE).ok_or_else(|| RecordError::missing(ck::SCENE))?;
        Ok(StoredRender {
            scene_path: PathBuf::from(scene),
            settings: settings_from_pairs(get)?,
            outputs: c
                .header
                .iter()
                .filter(|(k, _)| k.starts_with(ck::OUTPUT_PREFIX))
                .map(|(_, v)| PathBuf::from(v))
                .collect(),
            png: PngSettings {
                exposure_ev: required_value(&get, ck::EXPOSURE)?,
                tonemap: required_value(&get, ck::TONEMAP)?,
            },
            denoise: match get(ck::DENOISE) {
                None | Some(ck::DENOISE_OFF) => None,
                Some(_) => Some(required_value(&get, ck::DENOISE)?),
            },
        })
    }
}

/// The film state stored in checkpoint `c`, for a render with or without AOVs and adaptive
/// sampling (as its settings say).
pub fn film_state(c: &Checkpoint, aovs: bool, adaptive: bool) -> Result<FilmState, RecordError> {
    let buffer = |name: &'static str| -> Result<Vec<[f32; 4]>, RecordError> {
        Ok(c.buffer(name)
            .ok_or(RecordError::MissingBuffer { name })?
            .to_vec())
    };
    let samples_done: u32 = required_value(&|key: &str| c.get(key), ck::SAMPLES_DONE)?;
    let film = buffer(ck::FILM)?;
    // A pixel adaptive sampling retired has fewer samples than the passes run.
    let active = adaptive.then(|| {
        film.iter()
            .map(|p| u32::from(p[3] >= samples_done as f32))
            .collect()
    });
    Ok(FilmState {
        width: c.width,
        height: c.height,
        samples_done,
        film,
        moments: buffer(ck::MOMENTS)?,
        aovs: if aovs {
            Some(AovSums {
                albedo_depth: buffer(ck::ALBEDO_DEPTH)?,
                normal: buffer(ck::NORMAL)?,
            })
        } else {
            None
        },
        active,
    })
}

#[cfg(test)]
mod tests;
