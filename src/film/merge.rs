//! Merging partial renders: EXRs of disjoint sample ranges of one render, combined into their sample-weighted average.
//!
//! `bounce render --sample-range START..END` writes an EXR whose layers hold each
//! pixel's average over samples `START..END` (end exclusive), with header
//! attributes naming the scene, the settings and the range. Because every pixel's
//! estimate is a plain mean, the mean over the union of several disjoint ranges is
//! the per-pixel average of the parts weighted by their sample counts:
//! `(Σ nᵢ·xᵢ) / Σ nᵢ`. Counts come from the per-pixel sample counts where the
//! renderer sampled pixels unevenly (the file's `samples` channel, which this module
//! calls the `samples` layer, channel `Y`: files are read and written through
//! `output::aov_names`), and from `bounce:spp` otherwise.
//!
//! The sums are taken in `f64`, input by input in increasing sample-range order,
//! so the result does not depend on the order the inputs were given in.
//!
//! A part's `denoised` layer is left out: denoising is not linear, so the average of
//! denoised parts is not the denoised average. [`merge_denoised`] denoises the merged image.

use std::path::{Path, PathBuf};

use crate::denoise::{DenoiseError, Denoiser, DENOISED_LAYER};
use crate::output::{
    read_film_exr, read_film_exr_info, write_film_exr, ExrInfo, Layer, Metadata, OutputError,
};
use crate::record::keys::{
    SAMPLES_CHANNEL, SAMPLES_LAYER, SAMPLE_RANGE_KEY, SCENE_KEY, SETTINGS_KEY, SPP_KEY,
};
use crate::record::{coalesce, format_sample_ranges, parse_sample_ranges};

/// What a merge combined.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MergeSummary {
    /// How many files were merged.
    pub inputs: usize,
    /// The union of their sample ranges, sorted, adjacent ranges coalesced.
    pub ranges: Vec<(u64, u64)>,
    /// The total of their `bounce:spp`.
    pub spp: u64,
}

/// Why partial renders could not be merged. Each message names the files concerned.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("merging needs at least 2 partial renders, got {count}")]
    TooFewInputs { count: usize },

    #[error("the output {output} is also an input; write the merged render to a new file")]
    OutputIsInput { output: PathBuf },

    /// Reading an input or writing the output failed.
    #[error(transparent)]
    Image(#[from] OutputError),

    #[error("{path}: has no {key} attribute, so it is not a partial render (a render of one sample range)")]
    MissingKey { path: PathBuf, key: &'static str },

    #[error("{path}: {key} is {value:?}: {reason}")]
    Malformed {
        path: PathBuf,
        key: &'static str,
        value: String,
        reason: String,
    },

    #[error("{first} and {second} both contain samples {start}..{end}; each sample may be merged only once")]
    Overlap {
        first: PathBuf,
        second: PathBuf,
        start: u64,
        end: u64,
    },

    #[error("{first} and {second} are renders of different {}: {key} is {first_value:?} in the first and {second_value:?} in the second", compared(.key))]
    Mismatch {
        key: &'static str,
        first: PathBuf,
        first_value: String,
        second: PathBuf,
        second_value: String,
    },

    #[error("{first} is {}x{} pixels but {second} is {}x{}", .first_size.0, .first_size.1, .second_size.0, .second_size.1)]
    SizeMismatch {
        first: PathBuf,
        first_size: (u32, u32),
        second: PathBuf,
        second_size: (u32, u32),
    },

    #[error("{first} has the layers {first_layers} but {second} has {second_layers}")]
    LayerMismatch {
        first: PathBuf,
        first_layers: String,
        second: PathBuf,
        second_layers: String,
    },

    #[error("{path}: the {SAMPLES_LAYER} layer {reason}")]
    BadSamples { path: PathBuf, reason: String },

    #[error("{path}: changed while it was being merged")]
    Changed { path: PathBuf },

    #[error("denoising the merged render: {0}")]
    Denoise(#[from] DenoiseError),
}

/// What a mismatch of `key` means, for its message.
fn compared(key: &str) -> &'static str {
    if key == SCENE_KEY {
        "scenes"
    } else {
        "settings"
    }
}

/// One input, from its header.
struct Part {
    path: PathBuf,
    info: ExrInfo,
    ranges: Vec<(u64, u64)>,
    spp: u64,
}

/// Merges the partial renders `inputs` into `output` (written atomically): each
/// layer's channels become the per-pixel average of the inputs weighted by their
/// sample counts, the metadata the inputs' common metadata with the union of
/// their ranges and the total spp, and a `samples` layer the summed counts when
/// any input had one.
///
/// Refused before anything is written: fewer than 2 inputs, an output path that
/// is one of the inputs, an input without a well-formed `bounce:sample_range` or
/// without `bounce:scene` and `bounce:settings`, overlapping ranges, a scene,
/// settings, size or set of layers that differs between inputs, and a malformed
/// `bounce:spp` or `samples` layer. An input without `bounce:spp` counts the
/// samples of its ranges.
pub fn merge(inputs: &[PathBuf], output: &Path) -> Result<MergeSummary, MergeError> {
    merge_into(inputs, output, None)
}

/// [`merge`], with the merged beauty denoised into a `denoised` layer (guided by the merged
/// albedo and normal layers where the parts have them).
pub fn merge_denoised(
    inputs: &[PathBuf],
    output: &Path,
    denoiser: &Denoiser,
) -> Result<MergeSummary, MergeError> {
    merge_into(inputs, output, Some(denoiser))
}

fn merge_into(
    inputs: &[PathBuf],
    output: &Path,
    denoiser: Option<&Denoiser>,
) -> Result<MergeSummary, MergeError> {
    if inputs.len() < 2 {
        return Err(MergeError::TooFewInputs {
            count: inputs.len(),
        });
    }
    let output_identity = identity(output);
    if inputs
        .iter()
        .any(|input| identity(input) == output_identity)
    {
        return Err(MergeError::OutputIsInput {
            output: output.to_path_buf(),
        });
    }

    let mut parts = inputs
        .iter()
        .map(|path| read_part(path))
        .collect::<Result<Vec<Part>, MergeError>>()?;
    check_compatible(&parts)?;
    let ranges = union_of_ranges(&parts)?;
    // Accumulate in sample order, whatever order the inputs came in. The ranges
    // are disjoint and non-empty, so every part has a distinct first sample.
    parts.sort_by_key(|part| part.ranges.first().map_or(0, |range| range.0));

    let mut merged = accumulate(&parts)?;
    let spp = parts
        .iter()
        .fold(0u64, |total, part| total.saturating_add(part.spp));
    let mut metadata = common_metadata(&parts);
    metadata.push((SAMPLE_RANGE_KEY.to_owned(), format_sample_ranges(&ranges)));
    metadata.push((SPP_KEY.to_owned(), spp.to_string()));
    let info = &parts[0].info;
    if let Some(denoiser) = denoiser {
        let denoised = denoiser.denoised_layer(info.width, info.height, &merged)?;
        merged.push(denoised);
    }
    write_film_exr(output, info.width, info.height, merged, &metadata)?;
    Ok(MergeSummary {
        inputs: parts.len(),
        ranges,
        spp,
    })
}

/// What names the same file as `path`: its canonical form, or for a file that
/// does not exist yet, its canonical directory joined with its name.
fn identity(path: &Path) -> PathBuf {
    if let Ok(canonical) = path.canonicalize() {
        return canonical;
    }
    let parent = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Reads an input's header and the merge attributes in it.
fn read_part(path: &Path) -> Result<Part, MergeError> {
    let info = read_film_exr_info(path)?;
    let get = |key: &'static str| {
        info.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .ok_or(MergeError::MissingKey {
                path: path.to_path_buf(),
                key,
            })
    };
    let range_text = get(SAMPLE_RANGE_KEY)?;
    get(SCENE_KEY)?;
    get(SETTINGS_KEY)?;
    let ranges = parse_sample_ranges(&range_text).map_err(|reason| MergeError::Malformed {
        path: path.to_path_buf(),
        key: SAMPLE_RANGE_KEY,
        value: range_text.clone(),
        reason,
    })?;
    let spp = match get(SPP_KEY) {
        Ok(text) => text.parse::<u64>().map_err(|_| MergeError::Malformed {
            path: path.to_path_buf(),
            key: SPP_KEY,
            value: text.clone(),
            reason: "not a whole number of samples".into(),
        })?,
        Err(_) => ranges.iter().map(|(start, end)| end - start).sum(),
    };
    if let Some((_, channels)) = info.layers.iter().find(|(name, _)| name == SAMPLES_LAYER) {
        if channels.as_slice() != [SAMPLES_CHANNEL] {
            return Err(MergeError::BadSamples {
                path: path.to_path_buf(),
                reason: format!(
                    "must have the one channel {SAMPLES_CHANNEL}, not {}",
                    channels.join(", ")
                ),
            });
        }
    }
    Ok(Part {
        path: path.to_path_buf(),
        info,
        ranges,
        spp,
    })
}

/// Refuses inputs that are not parts of one render: scene, settings, size and
/// layers (other than `samples`, which any input may or may not have) must match.
fn check_compatible(parts: &[Part]) -> Result<(), MergeError> {
    let first = &parts[0];
    let value = |part: &Part, key: &str| {
        part.info
            .metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    };
    for part in &parts[1..] {
        for key in [SCENE_KEY, SETTINGS_KEY] {
            let (first_value, second_value) = (value(first, key), value(part, key));
            if first_value != second_value {
                return Err(MergeError::Mismatch {
                    key,
                    first: first.path.clone(),
                    first_value,
                    second: part.path.clone(),
                    second_value,
                });
            }
        }
        let size = |part: &Part| (part.info.width, part.info.height);
        if size(part) != size(first) {
            return Err(MergeError::SizeMismatch {
                first: first.path.clone(),
                first_size: size(first),
                second: part.path.clone(),
                second_size: size(part),
            });
        }
        if value_layers(&part.info) != value_layers(&first.info) {
            return Err(MergeError::LayerMismatch {
                first: first.path.clone(),
                first_layers: describe_layers(&first.info),
                second: part.path.clone(),
                second_layers: describe_layers(&part.info),
            });
        }
    }
    Ok(())
}

/// The layers that hold averages (all but `samples`, and `denoised`, which is not an
/// average of samples), with their channels.
fn value_layers(info: &ExrInfo) -> Vec<&(String, Vec<String>)> {
    info.layers
        .iter()
        .filter(|(name, _)| name != SAMPLES_LAYER && name != DENOISED_LAYER)
        .collect()
}

/// "main (R, G, B, A), albedo (R, G, B)".
fn describe_layers(info: &ExrInfo) -> String {
    let layers: Vec<String> = value_layers(info)
        .iter()
        .map(|(name, channels)| {
            let name = if name.is_empty() { "main" } else { name };
            format!("{name} ({})", channels.join(", "))
        })
        .collect();
    if layers.is_empty() {
        "none".to_owned()
    } else {
        layers.join(", ")
    }
}

/// The union of all parts' ranges, after refusing any overlap between two parts.
fn union_of_ranges(parts: &[Part]) -> Result<Vec<(u64, u64)>, MergeError> {
    let mut all: Vec<(u64, u64, usize)> = parts
        .iter()
        .enumerate()
        .flat_map(|(index, part)| part.ranges.iter().map(move |&(s, e)| (s, e, index)))
        .collect();
    all.sort_unstable();
    // The range reaching furthest so far, and the part it came from.
    let mut furthest: Option<(u64, usize)> = None;
    for &(start, end, index) in &all {
        if let Some((reach, owner)) = furthest {
            if start < reach {
                return Err(MergeError::Overlap {
                    first: parts[owner].path.clone(),
                    second: parts[index].path.clone(),
                    start,
                    end: end.min(reach),
                });
            }
        }
        match furthest {
            Some((reach, _)) if reach >= end => {}
            _ => furthest = Some((end, index)),
        }
    }
    Ok(coalesce(all.iter().map(|&(s, e, _)| (s, e))))
}

/// The metadata entries every part has with the same value, except the ones the
/// merge recomputes.
fn common_metadata(parts: &[Part]) -> Metadata {
    parts[0]
        .info
        .metadata
        .iter()
        .filter(|(key, _)| key != SAMPLE_RANGE_KEY && key != SPP_KEY)
        .filter(|entry| parts[1..].iter().all(|p| p.info.metadata.contains(entry)))
        .cloned()
        .collect()
}

/// The sample-weighted average of every value layer, and the summed `samples`
/// layer when any part had one.
fn accumulate(parts: &[Part]) -> Result<Vec<Layer>, MergeError> {
    let first = &parts[0].info;
    let pixels = first.width as usize * first.height as usize;
    let targets: Vec<(String, Vec<String>)> = value_layers(first).into_iter().cloned().collect();
    let mut sums: Vec<Vec<Vec<f64>>> = targets
        .iter()
        .map(|(_, channels)| vec![vec![0.0f64; pixels]; channels.len()])
        .collect();
    let mut counts = vec![0.0f64; pixels];
    let mut any_samples_layer = false;

    for part in parts {
        let (width, height, layers, _) = read_film_exr(&part.path)?;
        let changed = || MergeError::Changed {
            path: part.path.clone(),
        };
        if (width, height) != (first.width, first.height) {
            return Err(changed());
        }
        let weights = part_weights(part, &layers, pixels)?;
        any_samples_layer |= layers.iter().any(|layer| layer.name == SAMPLES_LAYER);
        for ((layer_name, channels), layer_sums) in targets.iter().zip(&mut sums) {
            let layer = layers
                .iter()
                .find(|layer| &layer.name == layer_name)
                .ok_or_else(changed)?;
            for (channel, sum) in channels.iter().zip(layer_sums.iter_mut()) {
                let values = layer.channel(channel).ok_or_else(changed)?;
                if values.len() != pixels {
                    return Err(changed());
                }
                for ((sum, &value), &weight) in sum.iter_mut().zip(values).zip(&weights) {
                    // A pixel without samples in this part has no estimate (its
                    // value may be 0/0); skipping it keeps a NaN out of the sum.
                    if weight > 0.0 {
                        *sum += weight * f64::from(value);
                    }
                }
            }
        }
        for (count, weight) in counts.iter_mut().zip(&weights) {
            *count += weight;
        }
    }

    let mut merged: Vec<Layer> = targets
        .into_iter()
        .zip(sums)
        .map(|((name, channels), layer_sums)| Layer {
            name,
            channels: channels
                .into_iter()
                .zip(layer_sums)
                .map(|(channel, sum)| {
                    let average = sum
                        .iter()
                        .zip(&counts)
                        // No samples anywhere: no estimate; black rather than NaN.
                        .map(|(&s, &n)| if n > 0.0 { (s / n) as f32 } else { 0.0 })
                        .collect();
                    (channel, average)
                })
                .collect(),
        })
        .collect();
    if any_samples_layer {
        merged.push(Layer {
            name: SAMPLES_LAYER.to_owned(),
            channels: vec![(
                SAMPLES_CHANNEL.to_owned(),
                counts.iter().map(|&n| n as f32).collect(),
            )],
        });
    }
    Ok(merged)
}

/// Each pixel's sample count in `part`: its `samples` layer, else its spp.
fn part_weights(part: &Part, layers: &[Layer], pixels: usize) -> Result<Vec<f64>, MergeError> {
    let Some(layer) = layers.iter().find(|layer| layer.name == SAMPLES_LAYER) else {
        return Ok(vec![part.spp as f64; pixels]);
    };
    let bad = |reason: String| MergeError::BadSamples {
        path: part.path.clone(),
        reason,
    };
    let counts = layer
        .channel(SAMPLES_CHANNEL)
        .ok_or_else(|| bad(format!("has no channel {SAMPLES_CHANNEL}")))?;
    counts
        .iter()
        .enumerate()
        .map(|(index, &count)| {
            if count.is_finite() && count >= 0.0 {
                Ok(f64::from(count))
            } else {
                Err(bad(format!(
                    "gives pixel {index} a sample count of {count}; counts are finite and not negative"
                )))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::{read_exr_layers, write_exr_layers};

    const W: u32 = 4;
    const H: u32 = 3;
    const N: usize = (W * H) as usize;

    use crate::harness::temp_dir as test_dir;

    fn metadata(range: &str, spp: u64) -> Metadata {
        vec![
            ("bounce:version".into(), "0.1.0".into()),
            (SCENE_KEY.into(), "9f3a00c2d1e4b577".into()),
            (
                SETTINGS_KEY.into(),
                "size=4x3 seed=7 bounces=8 background=0,0,0 camera=0".into(),
            ),
            (SAMPLE_RANGE_KEY.into(), range.into()),
            (SPP_KEY.into(), spp.to_string()),
        ]
    }

    fn set(metadata: &mut Metadata, key: &str, value: &str) {
        metadata.retain(|(k, _)| k != key);
        metadata.push((key.to_owned(), value.to_owned()));
    }

    fn channel(name: &str, value: impl Fn(usize) -> f32) -> (String, Vec<f32>) {
        (name.to_owned(), (0..N).map(value).collect())
    }

    /// Main RGBA and an albedo AOV, every value derived from `scale`.
    fn render_layers(scale: f32) -> Vec<Layer> {
        vec![
            Layer {
                name: String::new(),
                channels: vec![
                    channel("R", |i| scale * (i + 1) as f32),
                    channel("G", |i| scale * 0.1 * i as f32),
                    channel("B", |_| scale),
                    channel("A", |_| 1.0),
                ],
            },
            Layer {
                name: "albedo".into(),
                channels: vec![channel("R", |i| scale / (i + 1) as f32)],
            },
        ]
    }

    #[test]
    fn parts_of_either_naming_merge_into_the_names_other_tools_read() {
        // A part written by an older bounce (albedo.R) and one by this one (Albedo.R).
        let dir = test_dir("names");
        // Both with a depth AOV: `depth.Z` in the old naming, the main layer's `Z` in the new.
        let with_depth = |scale: f32| {
            let mut layers = render_layers(scale);
            layers.push(Layer {
                name: "depth".into(),
                channels: vec![channel("Z", |i| scale * i as f32)],
            });
            layers
        };
        let old = write(&dir, "old.exr", &with_depth(1.0), &metadata("0..32", 32));
        let new = dir.join("new.exr");
        write_film_exr(&new, W, H, with_depth(4.0), &metadata("32..96", 64)).unwrap();
        let raw = |path: &Path| -> Vec<String> {
            let (_, _, layers, _) = read_exr_layers(path).unwrap();
            layers
                .iter()
                .flat_map(|l| l.channels.iter().map(|(c, _)| format!("{}.{c}", l.name)))
                .collect()
        };
        let file_names = [".R", ".G", ".B", ".A", ".Z", "Albedo.R"];
        assert_eq!(raw(&new), file_names);
        let out = dir.join("merged.exr");
        merge(&[old, new], &out).unwrap();
        assert_eq!(raw(&out), file_names);
        let (_, _, layers, _) = read_film_exr(&out).unwrap();
        assert_eq!(value(&layers, "", "B"), vec![3.0; N]);
        // (32·x + 64·4x) / 96 = 3x, here for depth.
        let depth: Vec<f32> = (0..N).map(|i| 3.0 * i as f32).collect();
        assert_eq!(value(&layers, "depth", "Z"), depth);
    }

    #[test]
    fn a_denoised_layer_in_a_part_is_not_averaged_into_the_merge() {
        let dir = test_dir("denoised-parts");
        let mut denoised = render_layers(1.0);
        denoised.push(Layer {
            name: DENOISED_LAYER.into(),
            channels: vec![
                channel("R", |_| 9.0),
                channel("G", |_| 9.0),
                channel("B", |_| 9.0),
            ],
        });
        let a = write(&dir, "a.exr", &denoised, &metadata("0..32", 32));
        let b = write(&dir, "b.exr", &render_layers(4.0), &metadata("32..96", 64));
        let out = dir.join("merged.exr");
        merge(&[a, b], &out).unwrap();
        let (_, _, layers, _) = read_film_exr(&out).unwrap();
        let names: Vec<&str> = layers.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["", "albedo"]);
        assert_eq!(value(&layers, "", "B"), vec![3.0; N]);
    }

    fn write(dir: &Path, name: &str, layers: &[Layer], metadata: &Metadata) -> PathBuf {
        let path = dir.join(name);
        write_exr_layers(&path, W, H, layers, metadata).unwrap();
        path
    }

    fn value(layers: &[Layer], layer: &str, channel: &str) -> Vec<f32> {
        layers
            .iter()
            .find(|l| l.name == layer)
            .and_then(|l| l.channel(channel))
            .unwrap()
            .to_vec()
    }

    fn get<'m>(metadata: &'m Metadata, key: &str) -> Option<&'m str> {
        metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    #[test]
    fn two_parts_merge_to_the_sample_weighted_average() {
        let dir = test_dir("halves");
        let mut first_meta = metadata("0..32", 32);
        first_meta.push(("bounce:device".into(), "NVIDIA H100".into()));
        let mut second_meta = metadata("32..96", 64);
        second_meta.push(("bounce:device".into(), "llvmpipe".into()));
        let a = write(&dir, "a.exr", &render_layers(1.0), &first_meta);
        let b = write(&dir, "b.exr", &render_layers(4.0), &second_meta);
        let out = dir.join("merged.exr");
        let summary = merge(&[a, b], &out).unwrap();
        assert_eq!(
            summary,
            MergeSummary {
                inputs: 2,
                ranges: vec![(0, 96)],
                spp: 96
            }
        );

        let (width, height, layers, merged_meta) = read_film_exr(&out).unwrap();
        assert_eq!((width, height), (W, H));
        // (32·x + 64·4x) / 96 = 3x: exact where 3x is representable.
        assert_eq!(value(&layers, "", "B"), vec![3.0; N]);
        assert_eq!(value(&layers, "", "A"), vec![1.0; N]);
        for (layer, channel) in [("", "R"), ("", "G"), ("albedo", "R")] {
            let (x, y) = (
                value(&render_layers(1.0), layer, channel),
                value(&render_layers(4.0), layer, channel),
            );
            let expected: Vec<f32> = x
                .iter()
                .zip(&y)
                .map(|(&x, &y)| ((32.0 * f64::from(x) + 64.0 * f64::from(y)) / 96.0) as f32)
                .collect();
            assert_eq!(
                value(&layers, layer, channel),
                expected,
                "{layer}.{channel}"
            );
        }
        assert!(
            layers.iter().all(|l| l.name != SAMPLES_LAYER),
            "no input had counts"
        );
        assert_eq!(get(&merged_meta, SAMPLE_RANGE_KEY), Some("0..96"));
        assert_eq!(get(&merged_meta, SPP_KEY), Some("96"));
        assert_eq!(get(&merged_meta, SCENE_KEY), get(&first_meta, SCENE_KEY));
        assert_eq!(
            get(&merged_meta, SETTINGS_KEY),
            get(&first_meta, SETTINGS_KEY)
        );
        assert_eq!(get(&merged_meta, "bounce:version"), Some("0.1.0"));
        // Not common to the inputs, so not true of the merged render.
        assert_eq!(get(&merged_meta, "bounce:device"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn per_pixel_counts_from_a_samples_layer_are_used_and_summed() {
        let dir = test_dir("counts");
        // Adaptive part: pixel i got i samples (pixel 0 none: its value is 0/0).
        let mut adaptive = render_layers(2.0);
        for (_, values) in &mut adaptive[0].channels {
            values[0] = f32::NAN;
        }
        adaptive.push(Layer {
            name: SAMPLES_LAYER.into(),
            channels: vec![channel(SAMPLES_CHANNEL, |i| i as f32)],
        });
        // The adaptive part under the file names (its counts in the main layer's `samples`
        // channel), the even one under the old names.
        let a = dir.join("adaptive.exr");
        write_film_exr(&a, W, H, adaptive.clone(), &metadata("0..16", 16)).unwrap();
        let b = write(
            &dir,
            "even.exr",
            &render_layers(5.0),
            &metadata("16..24", 8),
        );
        let out = dir.join("merged.exr");
        assert_eq!(merge(&[b, a], &out).unwrap().spp, 24);
        let raw = read_exr_layers(&out).unwrap().2;
        let main: Vec<&str> = raw[0].channels.iter().map(|(c, _)| c.as_str()).collect();
        assert_eq!(main, ["R", "G", "B", "A", "samples"]);
        let (_, _, layers, _) = read_film_exr(&out).unwrap();

        let expected_counts: Vec<f32> = (0..N).map(|i| i as f32 + 8.0).collect();
        assert_eq!(
            value(&layers, SAMPLES_LAYER, SAMPLES_CHANNEL),
            expected_counts
        );
        let (x, y) = (
            value(&adaptive, "", "R"),
            value(&render_layers(5.0), "", "R"),
        );
        let merged = value(&layers, "", "R");
        // Pixel 0: only the even part's 8 samples count, and the NaN stays out.
        assert_eq!(merged[0], y[0]);
        for i in 1..N {
            let n = i as f64;
            let expected = ((n * f64::from(x[i]) + 8.0 * f64::from(y[i])) / (n + 8.0)) as f32;
            assert_eq!(merged[i], expected, "pixel {i}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ranges_of_files_are_unioned_sorted_and_coalesced() {
        // An already merged file with a gap, the part that fills it, and one beyond.
        let dir = test_dir("union");
        let a = write(
            &dir,
            "a.exr",
            &render_layers(1.0),
            &metadata("0..32,64..96", 64),
        );
        let b = write(&dir, "b.exr", &render_layers(2.0), &metadata("32..64", 32));
        let c = write(
            &dir,
            "c.exr",
            &render_layers(3.0),
            &metadata("128..160", 32),
        );
        let out = dir.join("merged.exr");
        let summary = merge(&[a, b, c], &out).unwrap();
        assert_eq!(summary.ranges, [(0, 96), (128, 160)]);
        assert_eq!(summary.spp, 128);
        let merged_meta = read_film_exr(&out).unwrap().3;
        assert_eq!(get(&merged_meta, SAMPLE_RANGE_KEY), Some("0..96,128..160"));
        assert_eq!(get(&merged_meta, SPP_KEY), Some("128"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn three_inputs_in_any_order_give_identical_bytes() {
        let dir = test_dir("order");
        // Pixel 0 holds 1e20, 1 and -1e20 (equal weights): summed in range order
        // the 1 is absorbed, in another order it survives, so the bytes would
        // show any dependence on the input order.
        let part = |scale: f32, big: f32| {
            let mut layers = render_layers(scale);
            layers[0].channels[0].1[0] = big;
            layers
        };
        let inputs = [
            write(&dir, "p0.exr", &part(1.0, 1e20), &metadata("0..8", 8)),
            write(&dir, "p1.exr", &part(0.3, 1.0), &metadata("8..16", 8)),
            write(&dir, "p2.exr", &part(7.0, -1e20), &metadata("16..24", 8)),
        ];
        let orders = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let mut outputs = Vec::new();
        for (n, order) in orders.iter().enumerate() {
            let out = dir.join(format!("merged{n}.exr"));
            let list: Vec<PathBuf> = order.iter().map(|&i| inputs[i].clone()).collect();
            merge(&list, &out).unwrap();
            outputs.push(std::fs::read(&out).unwrap());
        }
        assert!(outputs.iter().all(|bytes| *bytes == outputs[0]));
        let (_, _, layers, _) = read_film_exr(&dir.join("merged0.exr")).unwrap();
        let expected = ((8.0 * 1e20f64 + 8.0 * 1.0) + 8.0 * -1e20) / 24.0;
        assert_eq!(value(&layers, "", "R")[0], expected as f32);
        assert_eq!(expected, 0.0, "the 1 is absorbed in range order");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Merges `a` and `b` into a fresh output and returns the error message,
    /// checking that no output was written.
    fn refusal(dir: &Path, a: &Path, b: &Path) -> String {
        let out = dir.join("out.exr");
        let message = merge(&[a.to_path_buf(), b.to_path_buf()], &out)
            .unwrap_err()
            .to_string();
        assert!(!out.exists(), "{message}");
        message
    }

    #[test]
    fn incompatible_inputs_are_refused_naming_the_files_and_the_difference() {
        let dir = test_dir("refusals");
        let layers = render_layers(1.0);
        let a = write(&dir, "a.exr", &layers, &metadata("0..32", 32));

        let b = write(&dir, "b.exr", &layers, &metadata("16..48", 32));
        let message = refusal(&dir, &a, &b);
        assert!(
            message.contains("a.exr") && message.contains("b.exr") && message.contains("16..32"),
            "{message}"
        );

        let mut other_scene = metadata("32..64", 32);
        set(&mut other_scene, SCENE_KEY, "0000000000000001");
        let c = write(&dir, "c.exr", &layers, &other_scene);
        let message = refusal(&dir, &a, &c);
        assert!(
            message.contains(SCENE_KEY)
                && message.contains("9f3a00c2d1e4b577")
                && message.contains("0000000000000001")
                && message.contains("c.exr"),
            "{message}"
        );

        let mut other_settings = metadata("32..64", 32);
        set(&mut other_settings, SETTINGS_KEY, "size=4x3 seed=8");
        let d = write(&dir, "d.exr", &layers, &other_settings);
        let message = refusal(&dir, &a, &d);
        assert!(
            message.contains(SETTINGS_KEY)
                && message.contains("seed=7")
                && message.contains("seed=8"),
            "{message}"
        );

        let e = dir.join("e.exr");
        let wide: Vec<Layer> = layers
            .iter()
            .map(|l| Layer {
                name: l.name.clone(),
                channels: l
                    .channels
                    .iter()
                    .map(|(c, _)| (c.clone(), vec![0.5; 2 * N]))
                    .collect(),
            })
            .collect();
        write_exr_layers(&e, 2 * W, H, &wide, &metadata("32..64", 32)).unwrap();
        let message = refusal(&dir, &a, &e);
        assert!(
            message.contains("4x3") && message.contains("8x3"),
            "{message}"
        );

        let mut fewer = layers.clone();
        fewer.pop();
        let f = write(&dir, "f.exr", &fewer, &metadata("32..64", 32));
        let message = refusal(&dir, &a, &f);
        assert!(
            message.contains("albedo (R)") && message.contains("f.exr"),
            "{message}"
        );

        let mut no_range = metadata("0..1", 1);
        no_range.retain(|(k, _)| k != SAMPLE_RANGE_KEY);
        let g = write(&dir, "g.exr", &layers, &no_range);
        let message = refusal(&dir, &a, &g);
        assert!(
            message.contains("g.exr") && message.contains(SAMPLE_RANGE_KEY),
            "{message}"
        );

        let h = write(&dir, "h.exr", &layers, &metadata("64..", 32));
        let message = refusal(&dir, &a, &h);
        assert!(
            message.contains("h.exr") && message.contains("\"64..\""),
            "{message}"
        );

        let mut bad_counts = layers.clone();
        bad_counts.push(Layer {
            name: SAMPLES_LAYER.into(),
            channels: vec![channel(SAMPLES_CHANNEL, |i| 1.0 - i as f32)],
        });
        let k = write(&dir, "k.exr", &bad_counts, &metadata("32..64", 32));
        let message = refusal(&dir, &a, &k);
        assert!(
            message.contains("k.exr") && message.contains("sample count of -1"),
            "{message}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn too_few_inputs_and_an_output_that_is_an_input_are_refused() {
        let dir = test_dir("paths");
        let a = write(&dir, "a.exr", &render_layers(1.0), &metadata("0..32", 32));
        let b = write(&dir, "b.exr", &render_layers(2.0), &metadata("32..64", 32));
        let message = merge(std::slice::from_ref(&a), &dir.join("out.exr"))
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("at least 2") && message.contains("got 1"),
            "{message}"
        );
        let before = std::fs::read(&b).unwrap();
        // The same file spelled differently is still the same file.
        let same = dir.join(".").join("b.exr");
        let error = merge(&[a, b.clone()], &same).unwrap_err();
        assert!(
            matches!(error, MergeError::OutputIsInput { .. }),
            "{error:?}"
        );
        assert!(error.to_string().contains("b.exr"), "{error}");
        assert_eq!(std::fs::read(&b).unwrap(), before);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
