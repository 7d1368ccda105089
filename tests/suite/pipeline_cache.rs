//! The pipeline cache on disk: a render leaves one file per device and driver, with the
//! Vulkan header of that device, in the directory the environment names; a second render
//! reads it back without complaint; BOUNCE_NO_CACHE leaves nothing behind.

use crate::common;

fn render(out: &std::path::Path, env: &[(&str, &str)]) {
    let scene = common::scene_path("cornell-box.gltf");
    let o = common::bounce_with_env(
        &[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
            "--quiet",
        ],
        env,
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
}

fn cache_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries.flatten().map(|e| e.path()).collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn a_render_saves_the_pipeline_cache_and_the_next_reads_it() {
    let dir = common::temp_dir("pipeline-cache");
    let cache = dir.join("cache");
    let env = [("BOUNCE_CACHE_DIR", cache.to_str().unwrap())];
    render(&dir.join("a.exr"), &env);
    let files = cache_files(&cache);
    assert_eq!(files.len(), 1, "{files:?}");
    let name = files[0].file_name().unwrap().to_string_lossy().to_string();
    assert!(
        name.starts_with("pipelines-") && name.ends_with(".bin"),
        "{name}"
    );
    let data = std::fs::read(&files[0]).unwrap();
    // VkPipelineCacheHeaderVersionOne: 32 bytes, version 1.
    assert!(data.len() >= 32, "{} bytes", data.len());
    assert_eq!(u32::from_le_bytes(data[0..4].try_into().unwrap()), 32);
    assert_eq!(u32::from_le_bytes(data[4..8].try_into().unwrap()), 1);
    // Read back (validation would report a bad initial data), and saved again in place.
    render(&dir.join("b.exr"), &env);
    assert_eq!(cache_files(&cache), files);
    // A damaged file is ignored, then replaced by a good one.
    std::fs::write(&files[0], b"not a pipeline cache").unwrap();
    render(&dir.join("c.exr"), &env);
    assert_eq!(std::fs::read(&files[0]).unwrap()[0..8], data[0..8]);
}

#[test]
fn bounce_no_cache_writes_nothing() {
    let dir = common::temp_dir("pipeline-cache-off");
    let cache = dir.join("cache");
    render(
        &dir.join("a.exr"),
        &[
            ("BOUNCE_CACHE_DIR", cache.to_str().unwrap()),
            ("BOUNCE_NO_CACHE", "1"),
        ],
    );
    assert!(cache_files(&cache).is_empty());
}
