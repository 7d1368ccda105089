//! glTF JSON to a checked document: parsing (with relaxations for parts bounce never reads),
//! required/used extensions, and the gltf crate's schema validation.

use std::path::Path;

use gltf::json;
use gltf::json::validation::Validate;

use super::error::label;
use super::error::SceneError;
use super::light;
use super::material::MATERIAL_EXTENSIONS;

/// Extensions bounce imports besides the material ones, so a file may require them.
const OTHER_SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
    "KHR_mesh_quantization",
    "KHR_lights_punctual",
    "KHR_materials_variants",
    "EXT_mesh_gpu_instancing",
    "EXT_texture_webp",
    "KHR_texture_basisu",
    "EXT_meshopt_compression",
    "KHR_draco_mesh_compression",
];

/// Whether bounce imports extension `name` (an unsupported one is ignored with a warning when
/// optional, and refuses the file when required).
pub fn is_supported(name: &str) -> bool {
    MATERIAL_EXTENSIONS.contains(&name) || OTHER_SUPPORTED_EXTENSIONS.contains(&name)
}

/// At most this many validation problems are listed in one error.
const MAX_LISTED_PROBLEMS: usize = 8;

/// Parses and checks the JSON of a glTF file; warnings about ignored parts go to `warnings`.
pub(crate) fn parse(
    file: &Path,
    text: &[u8],
    warnings: &mut Vec<String>,
) -> Result<json::Root, SceneError> {
    let (root, dropped_channels) = deserialize(text).map_err(|source| SceneError::Json {
        file: file.to_path_buf(),
        source,
    })?;
    if dropped_channels > 0 {
        warnings.push(format!(
            "ignoring {dropped_channels} animation channel(s) that target no node \
             (KHR_animation_pointer, which bounce does not read)"
        ));
    }
    check_extensions(file, &root, warnings)?;
    check_position_indices(file, &root)?;
    check_light_indices(file, &root)?;
    validate(file, &root)?;
    Ok(root)
}

/// Deserializes the document. When the gltf crate's schema is stricter than glTF 2.0 in parts
/// bounce does not read, a second attempt relaxes the JSON first; if that fails too, the first
/// error (which has a line and column) is reported.
/// Also gives the number of animation channels the relaxation dropped.
fn deserialize(text: &[u8]) -> Result<(json::Root, usize), json::Error> {
    let first = match json::deserialize::from_slice::<json::Root>(text) {
        Ok(root) => return Ok((root, 0)),
        Err(e) => e,
    };
    let Ok(mut value) = json::deserialize::from_slice::<json::Value>(text) else {
        return Err(first);
    };
    let dropped = relax(&mut value);
    let root = json::deserialize::from_value(value).map_err(|_| first)?;
    Ok((root, dropped))
}

/// Rewrites valid glTF 2.0 that gltf-json 1.4 refuses into an equivalent it accepts:
/// animation channels without `target.node` (KHR_animation_pointer's, which gltf-json
/// refuses) are dropped (their animations stay, so indices keep naming the same ones);
/// scenes without `nodes` get an empty list (§5.27: `nodes` is optional); and integral
/// numbers written as floats (`1.0`, valid JSON numbers for glTF integer properties) become
/// integers. Returns the number of channels dropped.
fn relax(value: &mut json::Value) -> usize {
    let mut dropped = 0;
    if let Some(object) = value.as_object_mut() {
        if let Some(animations) = object.get_mut("animations").and_then(|a| a.as_array_mut()) {
            for animation in animations.iter_mut() {
                if let Some(channels) = animation.get_mut("channels").and_then(|c| c.as_array_mut())
                {
                    let before = channels.len();
                    channels.retain(|c| c.get("target").and_then(|t| t.get("node")).is_some());
                    dropped += before - channels.len();
                }
            }
        }
        if let Some(scenes) = object.get_mut("scenes").and_then(|s| s.as_array_mut()) {
            for scene in scenes.iter_mut().filter_map(|s| s.as_object_mut()) {
                scene
                    .entry("nodes")
                    .or_insert_with(|| json::Value::Array(Vec::new()));
            }
        }
    }
    integral_floats_to_integers(value);
    dropped
}

fn integral_floats_to_integers(value: &mut json::Value) {
    match value {
        json::Value::Number(n) if n.is_f64() => {
            // Exactly representable integers only (|x| <= 2^53); float properties accept them too.
            if let Some(f) = n.as_f64().filter(|f| f.fract() == 0.0 && f.abs() <= 9.0e15) {
                *value = if f >= 0.0 {
                    json::Value::from(f as u64)
                } else {
                    json::Value::from(f as i64)
                };
            }
        }
        json::Value::Array(items) => items.iter_mut().for_each(integral_floats_to_integers),
        json::Value::Object(map) => map.values_mut().for_each(integral_floats_to_integers),
        _ => {}
    }
}

/// Required extensions bounce lacks are errors; used-only ones become one warning.
fn check_extensions(
    file: &Path,
    root: &json::Root,
    warnings: &mut Vec<String>,
) -> Result<(), SceneError> {
    if let Some(extension) = root.extensions_required.iter().find(|e| !is_supported(e)) {
        return Err(SceneError::UnsupportedExtension {
            file: file.to_path_buf(),
            extension: extension.clone(),
        });
    }
    let unsupported: Vec<&str> = root
        .extensions_used
        .iter()
        .map(String::as_str)
        .filter(|e| !is_supported(e))
        .collect();
    if !unsupported.is_empty() {
        warnings.push(format!(
            "ignoring unsupported optional extension(s): {}",
            unsupported.join(", ")
        ));
    }
    Ok(())
}

/// The gltf crate's validation indexes the accessor array with each POSITION attribute
/// unchecked (gltf-json 1.4, mesh.rs); refuse dangling ones before it runs.
fn check_position_indices(file: &Path, root: &json::Root) -> Result<(), SceneError> {
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive.attributes.get(&json::validation::Checked::Valid(
                json::mesh::Semantic::Positions,
            ));
            if let Some(index) = position.filter(|i| i.value() >= root.accessors.len()) {
                return Err(SceneError::Object {
                    file: file.to_path_buf(),
                    object: format!("{} primitive {p}", label("mesh", m, mesh.name.as_deref())),
                    cause: format!(
                        "POSITION refers to accessor {}, which does not exist",
                        index.value()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// A node's KHR_lights_punctual light index must name a defined light. Schema validation would
/// also catch it, but only by JSON path; this error names the node and what the file defines.
fn check_light_indices(file: &Path, root: &json::Root) -> Result<(), SceneError> {
    let defined = light::defined(root).len();
    for (n, node) in root.nodes.iter().enumerate() {
        if let Some(index) = light::referenced(node).filter(|&i| i >= defined) {
            return Err(SceneError::Object {
                file: file.to_path_buf(),
                object: label("node", n, node.name.as_deref()),
                cause: format!(
                    "KHR_lights_punctual light {index} does not exist (the file defines {defined})"
                ),
            });
        }
    }
    Ok(())
}

/// The gltf crate's schema validation (indices in range, enums valid, ...), less complaints
/// that are not errors for bounce: required extensions it does not know ([`check_extensions`]
/// decided those); primitives without POSITION (§3.7.2.1: skipped, with a warning here);
/// POSITION accessors without `min`/`max` (required, but never read here);
/// accessors without a buffer view or sparse storage (§3.6.2.3 allows them: all zeros);
/// textures without `source` (allowed when an extension supplies the image; bounce drops
/// such textures with a warning).
fn validate(file: &Path, root: &json::Root) -> Result<(), SceneError> {
    use json::validation::Error;
    let mut problems = Vec::new();
    root.validate(root, json::Path::new, &mut |path, error| {
        let path = path().to_string();
        let missing = matches!(error, Error::Missing);
        let ignored = (path.starts_with("extensionsRequired")
            && matches!(error, Error::Unsupported))
            || (missing
                && (path.ends_with(".attributes[\"POSITION\"]")
                    || path.ends_with("[\"POSITION\"].min")
                    || path.ends_with("[\"POSITION\"].max")
                    || (path.starts_with("accessors[") && path.ends_with("].bufferView"))
                    || (path.starts_with("textures[") && path.ends_with("].source"))));
        if !ignored {
            problems.push(format!("{path}: {error}"));
        }
    });
    if problems.is_empty() {
        return Ok(());
    }
    let total = problems.len();
    problems.truncate(MAX_LISTED_PROBLEMS);
    if total > MAX_LISTED_PROBLEMS {
        problems.push(format!("and {} more", total - MAX_LISTED_PROBLEMS));
    }
    Err(SceneError::Invalid {
        file: file.to_path_buf(),
        problems,
    })
}
