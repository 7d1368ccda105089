//! The error type of the output module: every variant names the file and the cause.

use std::path::PathBuf;

/// Why an image could not be written or read.
///
/// Each message names the file concerned. Where the cause is an underlying error
/// (I/O, the EXR or PNG codec) it is kept as the `source`, not repeated in the message,
/// so a cause chain (`{:#}` in anyhow) prints each part once.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The extension does not name a format this module writes.
    #[error("{path}: unsupported image format{}; supported extensions are .exr and .png", describe_extension(.path))]
    UnsupportedFormat { path: PathBuf },

    /// The path has no file name (for example it ends in `..`).
    #[error("{path}: not a file path (it has no file name)")]
    NotAFilePath { path: PathBuf },

    /// The destination already exists as a directory.
    #[error("cannot write {path}: it is a directory")]
    IsDirectory { path: PathBuf },

    /// The directory that should hold the file does not exist.
    #[error("cannot write {path}: the directory {dir} does not exist")]
    MissingDirectory { path: PathBuf, dir: PathBuf },

    /// The temporary file next to the destination could not be created
    /// (typically: permission denied, read-only file system).
    #[error("cannot write {path}: creating the temporary file {temp} failed")]
    CreateTemp {
        path: PathBuf,
        temp: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// Writing, flushing or syncing the temporary file failed (disk full, I/O error).
    #[error("cannot write {path}: writing the data failed")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The finished temporary file could not be moved over the destination.
    #[error("cannot write {path}: replacing it with the finished file {temp} failed")]
    Rename {
        path: PathBuf,
        temp: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The file to read could not be opened.
    #[error("cannot read {path}")]
    Open {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The image itself cannot be stored (no pixels, or the pixel array does not
    /// match the stated size).
    #[error("cannot write {path}: {reason}")]
    InvalidImage { path: PathBuf, reason: String },

    /// A metadata entry cannot be stored as an EXR string attribute.
    #[error("cannot write {path}: metadata attribute {key:?} {reason}")]
    InvalidMetadata {
        path: PathBuf,
        key: String,
        reason: String,
    },

    /// The EXR encoder refused the image or failed while writing it.
    #[error("cannot write OpenEXR file {path}")]
    ExrEncode {
        path: PathBuf,
        #[source]
        source: exr::error::Error,
    },

    /// The EXR file is damaged, unsupported, or has no R, G and B channels.
    #[error("cannot read OpenEXR file {path}")]
    ExrDecode {
        path: PathBuf,
        #[source]
        source: exr::error::Error,
    },

    /// The PNG encoder failed.
    #[error("cannot write PNG file {path}")]
    PngEncode {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
}

/// " (.jpg)", or " (no extension)", for the unsupported-format message.
fn describe_extension(path: &std::path::Path) -> String {
    match path.extension() {
        Some(ext) => format!(" (.{})", ext.to_string_lossy()),
        None => " (no extension)".to_owned(),
    }
}
