//! The names under which a render's record is stored: EXR header attributes (read back by
//! `merge`) and checkpoint header keys (read back by `resume`). Renaming one breaks every
//! file already written, so they are spelled here once.

/// EXR attribute: the bounce version that wrote the file.
pub const VERSION_KEY: &str = "bounce:version";
/// EXR attribute: the scene fingerprint; must match across merged parts.
pub const SCENE_KEY: &str = "bounce:scene";
/// EXR attribute: the settings identity (see `identity`); must match across merged parts.
pub const SETTINGS_KEY: &str = "bounce:settings";
/// EXR attribute: the sample ranges, "START..END[,START..END]...".
pub const SAMPLE_RANGE_KEY: &str = "bounce:sample_range";
/// EXR attribute: the total sample count per pixel.
pub const SPP_KEY: &str = "bounce:spp";

/// The EXR layer of per-pixel sample counts, and its one channel (as `output::aov_names`
/// reads and writes them).
pub const SAMPLES_LAYER: &str = "samples";
pub const SAMPLES_CHANNEL: &str = "Y";

/// Checkpoint header keys that are not render settings (those are in `settings_pairs`).
pub mod checkpoint {
    pub const VERSION: &str = "bounce_version";
    /// The scene file, as the command line named it.
    pub const SCENE: &str = "scene";
    pub const SCENE_FINGERPRINT: &str = "scene_fingerprint";
    pub const IDENTITY: &str = "identity";
    pub const SAMPLES_DONE: &str = "samples_done";
    pub const EXPOSURE: &str = "exposure";
    pub const TONEMAP: &str = "tonemap";
    /// The quality the outputs are denoised at, or [`DENOISE_OFF`] (absent in checkpoints
    /// from before denoising: off).
    pub const DENOISE: &str = "denoise";
    pub const DENOISE_OFF: &str = "off";
    /// Prefix of the outputs, numbered from 0: `output.0`, `output.1`, ….
    pub const OUTPUT_PREFIX: &str = "output.";

    /// Names of the film buffers.
    pub const FILM: &str = "film";
    pub const MOMENTS: &str = "moments";
    pub const ALBEDO_DEPTH: &str = "albedo_depth";
    pub const NORMAL: &str = "normal";
}
