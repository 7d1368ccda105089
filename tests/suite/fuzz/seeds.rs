//! The fuzzer's seeds and how a case is made from one: glTF documents (external buffers and
//! images inlined as data URIs so a mutated document stands alone), GLB files split into
//! their JSON and BIN chunks, and small environment maps, checkpoints and merge parts
//! written here with bounce's own writers.

use std::path::{Path, PathBuf};

use bounce::film::checkpoint::{fingerprint_bytes, write_checkpoint, Checkpoint};
use bounce::harness::gltf_doc::base64;
use bounce::output::{write_exr_layers, Layer};
use serde_json::Value;

use super::mutate::{self, Rng};
use super::Target;
use crate::common;

/// Seeds larger than this are left out: a case must stay quick.
const MAX_SEED_BYTES: u64 = 1 << 20;

pub enum Seed {
    /// A .gltf document, resources inlined.
    Gltf(Value),
    /// A .glb: its JSON chunk and its BIN chunk, if any.
    Glb(Value, Option<Vec<u8>>),
    /// Bytes mutated as bytes, read as `Target` from a file with the extension: a scene that
    /// is not valid JSON, or a state file.
    Raw(Target, &'static str, Vec<u8>),
}

pub struct Seeds {
    /// Scenes that load as they are (bundled, sample models): mutations reach deep.
    scenes: Vec<Seed>,
    /// The glTF-Validator corpus: each already breaks one rule.
    invalid: Vec<Seed>,
    others: Vec<Seed>,
    /// An intact partial render (samples 0..2) that mutated merge parts are merged with.
    pub good_part: PathBuf,
}

impl Seeds {
    pub fn collect(dir: &Path) -> Seeds {
        let mut roots = vec![common::repo().join("scenes")];
        roots.extend(common::gltf_assets());
        let scenes: Vec<Seed> = roots.iter().flat_map(|r| scene_seeds(r)).collect();
        let invalid = std::env::var_os("BOUNCE_GLTF_INVALID")
            .map(PathBuf::from)
            .unwrap_or_else(|| common::repo().join("../shared/gltf-invalid"));
        let invalid = scene_seeds(&invalid);
        assert!(scenes.len() >= 5, "too few scene seeds: {}", scenes.len());
        let (others, good_part) = state_seeds(dir);
        Seeds {
            scenes,
            invalid,
            others,
            good_part,
        }
    }

    pub fn len(&self) -> usize {
        self.scenes.len() + self.invalid.len() + self.others.len()
    }

    /// Four cases in ten start from a scene that loads, two from the validator corpus
    /// (when it is there), the rest from the state files.
    pub fn pick(&self, rng: &mut Rng) -> &Seed {
        match rng.below(10) {
            0..4 => rng.pick(&self.scenes),
            4..6 if !self.invalid.is_empty() => rng.pick(&self.invalid),
            _ => rng.pick(&self.others),
        }
    }

    /// A mutated copy of `seed`: what it is read as, where it goes, and its bytes.
    pub fn mutated(&self, seed: &Seed, rng: &mut Rng, dir: &Path) -> (Target, PathBuf, Vec<u8>) {
        match seed {
            Seed::Gltf(json) => {
                let bytes = if rng.below(2) == 0 {
                    let mut json = json.clone();
                    mutate::json(rng, &mut json);
                    serde_json::to_vec(&json).unwrap()
                } else {
                    let mut bytes = serde_json::to_vec(json).unwrap();
                    mutate::bytes(rng, &mut bytes);
                    bytes
                };
                (Target::Scene, dir.join("case.gltf"), bytes)
            }
            Seed::Glb(json, bin) => {
                let bytes = if rng.below(2) == 0 {
                    let mut json = json.clone();
                    mutate::json(rng, &mut json);
                    glb(&json, bin.as_deref())
                } else {
                    let mut bytes = glb(json, bin.as_deref());
                    mutate::bytes(rng, &mut bytes);
                    bytes
                };
                (Target::Scene, dir.join("case.glb"), bytes)
            }
            Seed::Raw(target, ext, bytes) => {
                let mut bytes = bytes.clone();
                mutate::bytes(rng, &mut bytes);
                if *target == Target::Checkpoint && rng.below(2) == 0 {
                    // A new checksum over the damage, to reach the checks behind it.
                    reseal(&mut bytes);
                }
                (*target, dir.join(format!("case.{ext}")), bytes)
            }
        }
    }
}

/// Replaces a checkpoint's trailing checksum with that of its (mutated) contents.
fn reseal(bytes: &mut [u8]) {
    if bytes.len() >= 8 {
        let body = bytes.len() - 8;
        let checksum = fingerprint_bytes(&bytes[..body]);
        bytes[body..].copy_from_slice(&checksum.to_le_bytes());
    }
}

fn scene_seeds(root: &Path) -> Vec<Seed> {
    files_under(root)
        .iter()
        .filter_map(|p| scene_seed(p))
        .collect()
}

fn files_under(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

fn scene_seed(path: &Path) -> Option<Seed> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    if !matches!(ext.as_str(), "gltf" | "glb") {
        return None;
    }
    if std::fs::metadata(path).ok()?.len() > MAX_SEED_BYTES {
        return None;
    }
    let bytes = std::fs::read(path).ok()?;
    if ext == "glb" {
        return Some(match split_glb(&bytes) {
            Some((json, bin)) => Seed::Glb(json, bin),
            None => Seed::Raw(Target::Scene, "glb", bytes),
        });
    }
    let Ok(mut json) = serde_json::from_slice::<Value>(&bytes) else {
        return Some(Seed::Raw(Target::Scene, "gltf", bytes));
    };
    inline_resources(&mut json, path.parent()?)?;
    Some(Seed::Gltf(json))
}

/// Replaces the file URIs of buffers and images with data URIs; `None` when the resources
/// are too large for a quick case (missing ones stay as they are: the reader reports them).
fn inline_resources(json: &mut Value, dir: &Path) -> Option<()> {
    let mut total = 0u64;
    for list in ["buffers", "images"] {
        let Some(items) = json.get_mut(list).and_then(Value::as_array_mut) else {
            continue;
        };
        for item in items {
            let Some(uri) = item.get("uri").and_then(Value::as_str) else {
                continue;
            };
            if uri.starts_with("data:") {
                continue;
            }
            let Ok(bytes) = std::fs::read(dir.join(uri)) else {
                continue;
            };
            total += bytes.len() as u64;
            if total > MAX_SEED_BYTES {
                return None;
            }
            item["uri"] = format!("data:application/octet-stream;base64,{}", base64(&bytes)).into();
        }
    }
    Some(())
}

/// A GLB's JSON chunk (parsed) and its BIN chunk; `None` if it is not a well-formed GLB.
fn split_glb(bytes: &[u8]) -> Option<(Value, Option<Vec<u8>>)> {
    let u32_at = |at: usize| Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?));
    if bytes.get(..4)? != b"glTF" {
        return None;
    }
    let json_len = u32_at(12)? as usize;
    let json = serde_json::from_slice(bytes.get(20..20 + json_len)?).ok()?;
    let bin_at = 20 + json_len;
    let bin = match u32_at(bin_at) {
        Some(len) => Some(bytes.get(bin_at + 8..bin_at + 8 + len as usize)?.to_vec()),
        None => None,
    };
    Some((json, bin))
}

/// A GLB file of `json` and `bin`, each chunk padded to 4 bytes as the format asks.
fn glb(json: &Value, bin: Option<&[u8]>) -> Vec<u8> {
    let mut json = serde_json::to_vec(json).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut chunks = Vec::new();
    chunks.extend((json.len() as u32).to_le_bytes());
    chunks.extend(b"JSON");
    chunks.extend(&json);
    if let Some(bin) = bin {
        let mut bin = bin.to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        chunks.extend((bin.len() as u32).to_le_bytes());
        chunks.extend(b"BIN\0");
        chunks.extend(&bin);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((12 + chunks.len() as u32).to_le_bytes());
    out.extend(chunks);
    out
}

/// Environment maps, a checkpoint and a merge part, written with bounce's own writers;
/// returns them and the intact part the mutated ones are merged with.
fn state_seeds(dir: &Path) -> (Vec<Seed>, PathBuf) {
    let (w, h) = (8u32, 4u32);
    let texel = |i: usize| [i as f32 * 0.25, 1.0, 0.5, 1.0];
    let rgba: Vec<[f32; 4]> = (0..(w * h) as usize).map(texel).collect();
    let channel = |c: usize| rgba.iter().map(|p| p[c]).collect::<Vec<f32>>();
    let main = Layer {
        name: String::new(),
        channels: ["R", "G", "B", "A"]
            .iter()
            .enumerate()
            .map(|(c, n)| (n.to_string(), channel(c)))
            .collect(),
    };
    let mut seeds = Vec::new();

    let env_exr = dir.join("seed-env.exr");
    write_exr_layers(&env_exr, w, h, std::slice::from_ref(&main), &Vec::new()).unwrap();
    seeds.push(Seed::Raw(
        Target::Environment,
        "exr",
        std::fs::read(&env_exr).unwrap(),
    ));
    let sky = common::repo().join("scenes/sky.exr");
    if std::fs::metadata(&sky).is_ok_and(|m| m.len() <= MAX_SEED_BYTES) {
        seeds.push(Seed::Raw(
            Target::Environment,
            "exr",
            std::fs::read(&sky).unwrap(),
        ));
    }
    seeds.push(Seed::Raw(Target::Environment, "hdr", radiance_hdr(w, h)));

    let ckpt = dir.join("seed.ckpt");
    let checkpoint = Checkpoint {
        header: vec![
            ("scene".into(), "cornell-box.gltf".into()),
            ("samples_done".into(), "2".into()),
        ],
        width: w,
        height: h,
        buffers: vec![
            ("film".into(), rgba.clone()),
            ("moments".into(), rgba.clone()),
        ],
    };
    write_checkpoint(&ckpt, &checkpoint).unwrap();
    seeds.push(Seed::Raw(
        Target::Checkpoint,
        "ckpt",
        std::fs::read(&ckpt).unwrap(),
    ));

    let part = |range: &str, path: &Path| {
        let metadata = vec![
            ("bounce:scene".into(), "0123456789abcdef".into()),
            ("bounce:settings".into(), "width=8;height=4".into()),
            ("bounce:sample_range".into(), range.into()),
            ("bounce:spp".into(), "2".into()),
        ];
        write_exr_layers(path, w, h, std::slice::from_ref(&main), &metadata).unwrap();
    };
    let good_part = dir.join("seed-part-a.exr");
    part("0..2", &good_part);
    let second = dir.join("seed-part-b.exr");
    part("2..4", &second);
    seeds.push(Seed::Raw(
        Target::Merge,
        "exr",
        std::fs::read(&second).unwrap(),
    ));
    (seeds, good_part)
}

/// A flat (not run-length encoded) Radiance RGBE image.
fn radiance_hdr(w: u32, h: u32) -> Vec<u8> {
    let mut out = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n").into_bytes();
    for i in 0..w * h {
        out.extend([128, (i * 7 % 256) as u8, 64, 129]);
    }
    out
}
