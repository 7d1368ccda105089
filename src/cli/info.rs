//! `bounce info` and `bounce devices`.

use std::path::Path;

use anyhow::Result;

use super::{format_duration, si};
use bounce::bytes;
use bounce::gpu;
use bounce::render::PreparedScene;

pub fn info(path: &Path) -> Result<()> {
    let prepared = PreparedScene::load(path)?;
    super::print_warnings(path, &prepared.scene.warnings);
    let scene = &prepared.scene;
    let stats = prepared.bvh.stats();
    let b = scene.bounds;
    println!("scene      {}", path.display());
    if scene.instances.is_empty() {
        println!("triangles  {}", scene.positions.len());
    } else {
        println!(
            "triangles  {} unique, {} placed ({} meshes kept once, {} instances)",
            scene.positions.len(),
            scene.placed_triangle_count(),
            scene.shared_meshes.len(),
            scene.instances.len()
        );
    }
    println!("meshes     {} (primitive instances)", scene.meshes.len());
    println!("materials  {}", scene.materials.len());
    let texel_bytes = scene.texel_bytes();
    let bytes = if texel_bytes < 1000 {
        format!("{texel_bytes} B")
    } else {
        format!("{}B", si(texel_bytes as f64))
    };
    println!(
        "textures   {} ({} images, {bytes} of RGBA8 texels)",
        scene.textures.len(),
        scene.images.len(),
    );
    println!("attributes {}", list(&scene.attributes.present()));
    println!("extensions {}", describe_extensions(&scene.extensions_used));
    if !scene.material_variants.is_empty() {
        let quoted: Vec<String> = scene
            .material_variants
            .iter()
            .map(|n| format!("{n:?}"))
            .collect();
        println!(
            "variants   {} (--variant NAME; default: the primitives' own materials)",
            quoted.join(", ")
        );
    }
    if !scene.animations.is_empty() {
        let listed: Vec<String> = scene
            .animations
            .iter()
            .map(|a| format!("{:?} ({:.2} s)", a.name, a.end))
            .collect();
        println!(
            "animations {} (--animation NAME --frame-time SECONDS; default: the nodes' own transforms)",
            listed.join(", ")
        );
    }
    println!(
        "emitters   {} emissive triangles",
        scene.emissive_triangle_count()
    );
    println!(
        "bounds     [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}]",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
    );
    match scene.select_camera(None)? {
        Some(c) => println!(
            "camera     {:?}, {}, the first of {}",
            c.name,
            match c.projection {
                bounce::scene::Projection::Perspective { yfov } => {
                    format!("yfov {:.2}°", yfov.to_degrees())
                }
                bounce::scene::Projection::Orthographic { xmag, ymag } => {
                    format!("orthographic {xmag} x {ymag}")
                }
            },
            scene.cameras.len()
        ),
        None => println!("camera     none: an automatic camera frames the bounds"),
    }
    // What the trace kernel keeps for this scene (the settings may add AOVs, adaptive
    // sampling, the sampler and an environment map).
    let features: Vec<&str> = bounce::lower::scene_features(&prepared.arrays)
        .iter()
        .map(|f| f.name)
        .collect();
    println!("kernel     {}", list(&features));
    match prepared.bvh.mesh_stats() {
        None => println!(
            "bvh        {} nodes, {} leaves, depth {}, SAH cost {:.2}, largest leaf {}",
            stats.node_count, stats.leaf_count, stats.depth, stats.sah_cost, stats.max_leaf_size
        ),
        Some(meshes) => {
            println!(
                "bvh        two levels: {} top nodes over {} instances (depth {}, SAH cost {:.2})",
                stats.node_count, stats.leaf_count, stats.depth, stats.sah_cost
            );
            println!(
                "           {} mesh nodes, {} leaves, depth {}, SAH cost {:.2} (mean), largest leaf {}",
                meshes.node_count,
                meshes.leaf_count,
                meshes.depth,
                meshes.sah_cost,
                meshes.max_leaf_size
            );
        }
    }
    let sizes = prepared.arrays.buffer_bytes();
    let listed: Vec<String> = sizes
        .iter()
        .filter(|(_, b)| *b > 0)
        .map(|(name, b)| format!("{name} {}", bytes::format_bytes(*b)))
        .collect();
    let device: u64 = sizes.iter().map(|(_, b)| b).sum();
    // Per triangle, where triangles are what the memory is for.
    let per_triangle = |bytes: u64| {
        let n = scene.positions.len();
        if n >= 10_000 {
            format!(" ({:.0} B per unique triangle)", bytes as f64 / n as f64)
        } else {
            String::new()
        }
    };
    println!(
        "device     {}{}: {}",
        bytes::format_bytes(device),
        per_triangle(device),
        listed.join(", ")
    );
    let built = prepared.bvh.order.len() as f64 / prepared.bvh_time.as_secs_f64().max(1e-9);
    println!(
        "time       load {}, BVH build {} ({}tri/s)",
        format_duration(prepared.load_time),
        format_duration(prepared.bvh_time),
        si(built)
    );
    if let Some(peak) = bytes::peak_host_bytes() {
        println!(
            "host       {} peak{}",
            bytes::format_bytes(peak),
            per_triangle(peak)
        );
    }
    Ok(())
}

pub fn devices() -> Result<()> {
    let devices = gpu::list_devices()?;
    if devices.is_empty() {
        return Err(gpu::GpuError::NoDevice.into());
    }
    let default = gpu::preferred(&devices);
    for (i, d) in devices.iter().enumerate() {
        let mark = if Some(i) == default {
            "  (default)"
        } else {
            ""
        };
        println!("{}{mark}", d.describe());
        println!(
            "   memory: {} {}",
            bytes::format_bytes(d.memory.bytes),
            d.memory.source
        );
        // What bounds a scene's arrays: storage buffers (materials, texture pages) and tables
        // (BVH, triangles, attributes, lights).
        let table_rows = gpu::max_table_rows(d);
        println!(
            "   limits: {} per storage binding, {} per table ({table_rows} rows)",
            bytes::format_bytes(d.max_storage_buffer_range),
            bytes::format_bytes(table_rows * 16)
        );
    }
    for d in &devices {
        if let Some(warning) = d.slow_driver_warning() {
            eprintln!("warning: device {}: {warning}", d.index);
        }
    }
    Ok(())
}

/// The extensions a file uses, each marked when bounce does not render it (the load ignored
/// it with a warning; a required one would have refused the file).
fn describe_extensions(used: &[String]) -> String {
    let marked: Vec<String> = used
        .iter()
        .map(|name| {
            if bounce::scene::extension_supported(name) {
                name.clone()
            } else {
                format!("{name} (not supported: ignored)")
            }
        })
        .collect();
    list(&marked.iter().map(String::as_str).collect::<Vec<_>>())
}

/// Comma-separated, or "none".
fn list(items: &[&str]) -> String {
    if items.is_empty() {
        "none".to_string()
    } else {
        items.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsupported_extensions_are_marked() {
        let used = [
            "KHR_materials_sheen",
            "MSFT_texture_dds",
            "KHR_lights_punctual",
        ]
        .map(String::from);
        assert_eq!(
            describe_extensions(&used),
            "KHR_materials_sheen, MSFT_texture_dds (not supported: ignored), \
             KHR_lights_punctual"
        );
        assert_eq!(describe_extensions(&[]), "none");
    }
}
