//! What the unit tests and the suite share: a seeded generator and fresh temporary
//! directories, so that every test spells them the same way.

use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;

/// SplitMix64 (Steele, Lea & Flood 2014): small, seeded, the same sequence on every machine,
/// so a failing test reproduces.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Each coordinate uniform in [lo, hi).
    pub fn vec3(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    /// Uniform in the box [lo, hi).
    pub fn in_box(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        lo + (hi - lo) * Vec3::new(self.f32(), self.f32(), self.f32())
    }

    /// A uniformly distributed unit vector.
    pub fn unit(&mut self) -> Vec3 {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// A fresh, empty directory for one test: unique to the tag, the process and the call.
/// Removed when the test ends, unless it ends by panicking (a failing test's files stay for a
/// look, at the path its messages name).
pub fn temp_dir(tag: &str) -> TempDir {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("bounce-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).expect("create a test directory");
    TempDir { path }
}

/// A directory from [`temp_dir`]; derefs to its path.
#[derive(Debug)]
pub struct TempDir {
    path: PathBuf,
}

impl Deref for TempDir {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl TempDir {
    /// `path` (inside this directory), keeping the directory for as long as it is held.
    pub fn holding(self, path: PathBuf) -> TempFile {
        TempFile { dir: self, path }
    }
}

/// A file in a [`TempDir`], which is removed when this is dropped; derefs to the file's path.
/// For helpers that write a scene and hand back where it is.
#[derive(Debug)]
pub struct TempFile {
    dir: TempDir,
    path: PathBuf,
}

impl TempFile {
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl Deref for TempFile {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempFile {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_temp_dir_goes_with_its_guard_and_stays_after_a_panic() {
        let dir = temp_dir("cleanup");
        let file = dir.join("f");
        std::fs::write(&file, b"x").unwrap();
        let held = dir.holding(file.clone());
        assert!(held.exists());
        let path = held.dir().to_path_buf();
        drop(held);
        assert!(!path.exists(), "{} is left", path.display());

        // A failing test keeps its files: the guard is dropped while the thread unwinds.
        let failed = std::thread::spawn(|| {
            let dir = temp_dir("kept");
            std::panic::panic_any(dir.to_path_buf())
        })
        .join()
        .unwrap_err();
        let kept = failed.downcast::<PathBuf>().unwrap();
        assert!(kept.exists(), "{} was removed", kept.display());
        std::fs::remove_dir_all(*kept).unwrap();
    }
}
