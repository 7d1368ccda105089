//! A `VkPipelineCache` kept on disk between runs, so a warm run does not compile its kernels
//! again on drivers without a shader cache of their own (lavapipe and NVIDIA have one; many
//! do not). One file per device and driver, in `$BOUNCE_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/bounce`, else `~/.cache/bounce`; `BOUNCE_NO_CACHE=1` turns it off.
//!
//! A cache never fails a render: a file that cannot be read, or whose header names another
//! device, starts an empty cache; one that cannot be written is skipped. Files are replaced
//! atomically (`output::atomic_write`), so concurrent runs leave one whole file or the other.

use std::path::{Path, PathBuf};

use ash::vk;

use std::io::Write as _;

use super::instance::DeviceInfo;
use crate::output::{atomic_write, OutputError};

/// The pipeline cache of one device, and where it is saved.
pub(crate) struct PipelineCache {
    pub raw: vk::PipelineCache,
    path: Option<PathBuf>,
}

/// The cache directory the environment names, or None where caching is off.
pub fn cache_dir() -> Option<PathBuf> {
    let set = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
    if set("BOUNCE_NO_CACHE").is_some_and(|v| v != "0") {
        return None;
    }
    if let Some(dir) = set("BOUNCE_CACHE_DIR") {
        return Some(PathBuf::from(dir));
    }
    if let Some(xdg) = set("XDG_CACHE_HOME") {
        return Some(PathBuf::from(xdg).join("bounce"));
    }
    set("HOME").map(|home| PathBuf::from(home).join(".cache").join("bounce"))
}

/// The file for `info`'s device and driver in `dir`.
fn file_for(dir: &Path, info: &DeviceInfo) -> PathBuf {
    let uuid: String = info
        .pipeline_cache_uuid
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    dir.join(format!(
        "pipelines-{:04x}-{:04x}-{:08x}-{uuid}.bin",
        info.vendor_id, info.device_id, info.driver_version
    ))
}

/// True when `data` starts with the header version one of the Vulkan specification for this
/// device (length, version, vendor, device, cache UUID).
fn header_matches(data: &[u8], info: &DeviceInfo) -> bool {
    let word = |i: usize| {
        data.get(4 * i..4 * i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    data.len() >= 32
        && word(0) == Some(32)
        && word(1) == Some(vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32)
        && word(2) == Some(info.vendor_id)
        && word(3) == Some(info.device_id)
        && data[16..32] == info.pipeline_cache_uuid
}

impl PipelineCache {
    /// Opens the cache of `info`'s device, seeded from its file where there is a valid one.
    pub fn open(device: &ash::Device, info: &DeviceInfo) -> PipelineCache {
        let path = cache_dir().map(|dir| file_for(&dir, info));
        let initial = path
            .as_deref()
            .and_then(|p| std::fs::read(p).ok())
            .filter(|data| header_matches(data, info))
            .unwrap_or_default();
        let create = |data: &[u8]| {
            let create_info = vk::PipelineCacheCreateInfo::default().initial_data(data);
            // SAFETY: valid device; the create info points at `data`, which outlives the call.
            unsafe { device.create_pipeline_cache(&create_info, None) }
        };
        // A driver may still refuse data it wrote itself (another build): start empty then.
        let raw = create(&initial)
            .or_else(|_| create(&[]))
            .unwrap_or(vk::PipelineCache::null());
        PipelineCache { raw, path }
    }

    /// Saves the cache to its file (best effort) and destroys it.
    pub fn close(self, device: &ash::Device) {
        if self.raw == vk::PipelineCache::null() {
            return;
        }
        // SAFETY: the cache belongs to `device`, and no pipeline is being created with it.
        let data = unsafe { device.get_pipeline_cache_data(self.raw) };
        if let (Some(path), Ok(data)) = (&self.path, data) {
            // Best effort: a cache that cannot be saved only makes the next start slower.
            let _ = save(path, &data);
        }
        // SAFETY: as above; the handle is not used again.
        unsafe { device.destroy_pipeline_cache(self.raw, None) };
    }
}

/// Replaces the cache file at `path` with `data`, creating its directory.
fn save(path: &Path, data: &[u8]) -> Result<(), OutputError> {
    let write_error = |path: &Path, source| OutputError::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
    atomic_write(path, |w| {
        w.write_all(data).map_err(|e| write_error(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> DeviceInfo {
        DeviceInfo {
            vendor_id: 0x10de,
            device_id: 0x2330,
            driver_version: 7,
            pipeline_cache_uuid: [9; 16],
            ..DeviceInfo::for_tests("test", "")
        }
    }

    fn header(vendor: u32, uuid: [u8; 16]) -> Vec<u8> {
        let mut data = Vec::new();
        for word in [32u32, 1, vendor, 0x2330] {
            data.extend(word.to_le_bytes());
        }
        data.extend(uuid);
        data.extend([0u8; 8]);
        data
    }

    #[test]
    fn only_a_header_of_this_device_seeds_the_cache() {
        let info = info();
        assert!(header_matches(&header(0x10de, [9; 16]), &info));
        assert!(!header_matches(&header(0x1002, [9; 16]), &info));
        assert!(!header_matches(&header(0x10de, [8; 16]), &info));
        assert!(!header_matches(&header(0x10de, [9; 16])[..31], &info));
        assert!(!header_matches(b"", &info));
    }

    #[test]
    fn the_file_names_device_driver_and_cache_uuid() {
        let path = file_for(Path::new("/c"), &info());
        assert_eq!(
            path,
            Path::new("/c/pipelines-10de-2330-00000007-09090909090909090909090909090909.bin")
        );
    }
}
