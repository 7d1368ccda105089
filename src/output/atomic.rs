//! Atomic file replacement: write a hidden temporary file beside the target, sync it, rename it over.
//!
//! A reader (or a crash) therefore sees either the old file or the complete new
//! one, never a half-written image. The temporary file lives in the target's own
//! directory because a rename is only atomic within one file system.

use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::OutputError;

/// Distinguishes temporary files of concurrent writes from one process to the same target.
static NEXT_TEMP: AtomicU64 = AtomicU64::new(0);

/// Writes `path` through `write` atomically.
///
/// `write` receives a buffered writer on a temporary file in the same directory
/// as `path`, named `.<file name>.<process id>.<n>.tmp`. The file is opened for
/// reading too, so a writer may seek back and patch what it wrote. After `write`
/// returns, the data is flushed and synced and the file renamed over `path`. If
/// anything fails (including `write` itself, or a panic inside it) the temporary
/// file is removed and `path` keeps its previous contents.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), OutputError>,
) -> Result<(), OutputError> {
    let temp = temp_path_for(path)?;
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(&temp)
        .map_err(|source| OutputError::CreateTemp {
            path: path.to_path_buf(),
            temp: temp.clone(),
            source,
        })?;
    // From here on the guard removes the temporary file on every early return.
    let guard = RemoveOnDrop(Some(temp.clone()));

    let mut writer = BufWriter::new(file);
    write(&mut writer)?;
    let write_error = |source| OutputError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = writer
        .into_inner()
        .map_err(|error| write_error(error.into_error()))?;
    file.sync_all().map_err(write_error)?;
    drop(file);

    std::fs::rename(&temp, path).map_err(|source| OutputError::Rename {
        path: path.to_path_buf(),
        temp: temp.clone(),
        source,
    })?;
    guard.disarm();
    sync_directory(path);
    Ok(())
}

/// The hidden temporary name next to `path`, after checking that `path` can be a
/// file at all: it has a file name, is not a directory, and its directory exists.
fn temp_path_for(path: &Path) -> Result<PathBuf, OutputError> {
    let name = path.file_name().ok_or_else(|| OutputError::NotAFilePath {
        path: path.to_path_buf(),
    })?;
    if path.is_dir() {
        return Err(OutputError::IsDirectory {
            path: path.to_path_buf(),
        });
    }
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(OutputError::MissingDirectory {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        });
    }
    let serial = NEXT_TEMP.fetch_add(1, Ordering::Relaxed);
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(".{}.{serial}.tmp", std::process::id()));
    Ok(dir.join(temp_name))
}

/// Makes the rename itself durable where the platform allows it. Best effort: the
/// new file is complete and in place either way, so a failure here is not reported.
fn sync_directory(path: &Path) {
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(handle) = File::open(dir) {
            let _ = handle.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Deletes the temporary file when dropped, unless disarmed after the rename.
struct RemoveOnDrop(Option<PathBuf>);

impl RemoveOnDrop {
    fn disarm(mut self) {
        self.0 = None;
    }
}

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if let Some(temp) = self.0.take() {
            // Nothing useful can be done if removal fails; the original error matters more.
            let _ = std::fs::remove_file(temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::test_dir;
    use std::io::Write;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn successful_write_replaces_the_target_and_leaves_no_temp_file() {
        let dir = test_dir("atomic-ok");
        let target = dir.join("image.bin");
        std::fs::write(&target, b"old").unwrap();
        atomic_write(&target, |w| {
            w.write_all(b"new contents")
                .map_err(|source| OutputError::Write {
                    path: target.clone(),
                    source,
                })
        })
        .unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new contents");
        assert_eq!(entries(&dir), ["image.bin"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failing_writer_keeps_the_old_file_and_removes_the_temp_file() {
        let dir = test_dir("atomic-fail");
        let target = dir.join("image.exr");
        std::fs::write(&target, b"previous").unwrap();
        let result = atomic_write(&target, |w| {
            // Write (and even flush) partial data first, so the temp file really exists.
            w.write_all(b"partial").unwrap();
            w.flush().unwrap();
            Err(OutputError::InvalidImage {
                path: target.clone(),
                reason: "simulated failure".into(),
            })
        });
        let message = result.unwrap_err().to_string();
        assert!(message.contains("simulated failure"), "{message}");
        assert_eq!(std::fs::read(&target).unwrap(), b"previous");
        assert_eq!(entries(&dir), ["image.exr"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panicking_writer_removes_the_temp_file() {
        let dir = test_dir("atomic-panic");
        let target = dir.join("image.png");
        let outcome = std::panic::catch_unwind(|| {
            let _ = atomic_write(&target, |_| panic!("writer bug"));
        });
        assert!(outcome.is_err());
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_path() {
        let dir = test_dir("atomic-missing");
        let target = dir.join("no-such-dir").join("out.exr");
        let error = atomic_write(&target, |_| Ok(())).unwrap_err();
        assert!(
            matches!(error, OutputError::MissingDirectory { .. }),
            "{error:?}"
        );
        let message = error.to_string();
        assert!(message.contains(&target.display().to_string()), "{message}");
        assert!(message.contains("does not exist"), "{message}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn directory_as_target_is_an_error_naming_the_path() {
        let dir = test_dir("atomic-dir");
        let error = atomic_write(&dir, |_| Ok(())).unwrap_err();
        assert!(
            matches!(error, OutputError::IsDirectory { .. }),
            "{error:?}"
        );
        assert!(error.to_string().contains(&dir.display().to_string()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temp_file_is_hidden_beside_the_target() {
        let dir = test_dir("atomic-name");
        let temp = temp_path_for(&dir.join("frame.exr")).unwrap();
        assert_eq!(temp.parent(), Some(&*dir));
        let name = temp.file_name().unwrap().to_string_lossy().into_owned();
        let prefix = format!(".frame.exr.{}.", std::process::id());
        assert!(
            name.starts_with(&prefix) && name.ends_with(".tmp"),
            "{name}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
