//! The error type of glTF import: every variant names the file, the object and the cause.
//! A cause that is an error of its own (I/O, JSON, an accessor) is the variant's `source`,
//! not part of its message, so a printed chain (`{:#}`, the CLI's one line) names it once.

use std::path::PathBuf;

use super::accessor::AccessorError;

/// Why a glTF file could not be turned into a [`super::Scene`], or a camera selection failed.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or a buffer file it references) could not be read.
    #[error("{}: cannot read", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The binary container (GLB) is malformed: bad header, truncated, bad chunks.
    #[error("{}: not a valid GLB file: {cause}", file.display())]
    Glb { file: PathBuf, cause: String },

    /// The file is an image, not a glTF document.
    #[error("{}: is {kind}, not a glTF scene (.gltf or .glb)", file.display())]
    NotAScene { file: PathBuf, kind: &'static str },

    /// The JSON could not be parsed into a glTF document.
    #[error("{}: not valid glTF JSON", file.display())]
    Json {
        file: PathBuf,
        #[source]
        source: gltf::json::Error,
    },

    /// The document parsed but breaks the glTF schema (indices out of range, bad enums...).
    #[error("{}: invalid glTF: {}", file.display(), problems.join("; "))]
    Invalid {
        file: PathBuf,
        problems: Vec<String>,
    },

    /// `extensionsRequired` lists an extension that bounce cannot honour.
    #[error("{}: requires extension {extension}, which bounce does not support", file.display())]
    UnsupportedExtension { file: PathBuf, extension: String },

    /// The document has no scene: the glTF spec says nothing is rendered then.
    #[error("{}: has no scene (glTF renders nothing without one)", file.display())]
    NoScene { file: PathBuf },

    /// The scene has no triangle geometry at all.
    #[error(
        "{}: no triangles to render ({skipped} non-triangle primitive(s) skipped)",
        file.display()
    )]
    NoTriangles { file: PathBuf, skipped: usize },

    /// An accessor could not be read safely.
    #[error("{}: {object}", file.display())]
    Accessor {
        file: PathBuf,
        object: String,
        #[source]
        source: Box<AccessorError>,
    },

    /// Any other object (node, mesh, primitive, material, camera, buffer) holds bad data.
    #[error("{}: {object}: {cause}", file.display())]
    Object {
        file: PathBuf,
        object: String,
        cause: String,
    },

    /// `select_camera` found no camera for the selector.
    #[error(
        "no camera matches '{selector}'; available cameras: {}",
        if available.is_empty() { "none".to_string() } else { available.join(", ") }
    )]
    NoSuchCamera {
        selector: String,
        available: Vec<String>,
    },
}

/// "kind 'name'" when the object has a name, else "kind index".
pub(crate) fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(name) => format!("{kind} '{name}'"),
        None => format!("{kind} {index}"),
    }
}
