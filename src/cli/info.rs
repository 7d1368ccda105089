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
    println!("triangles  {}", scene.positions.len());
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
    println!(
        "bvh        {} nodes, {} leaves, depth {}, SAH cost {:.2}, largest leaf {}",
        stats.node_count, stats.leaf_count, stats.depth, stats.sah_cost, stats.max_leaf_size
    );
    println!(
        "time       load {}, BVH build {}",
        format_duration(prepared.load_time),
        format_duration(prepared.bvh_time)
    );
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
            "KHR_materials_iridescence",
            "KHR_lights_punctual",
        ]
        .map(String::from);
        assert_eq!(
            describe_extensions(&used),
            "KHR_materials_sheen, KHR_materials_iridescence (not supported: ignored), \
             KHR_lights_punctual"
        );
        assert_eq!(describe_extensions(&[]), "none");
    }
}
