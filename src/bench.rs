//! `bounce bench`: renders the bundled scenes at fixed settings, several times each, and
//! reports the median BVH build time, time to first sample (shader compile included),
//! samples/s and rays/s. The project's benchmark: quote it when a change is about speed.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};

use crate::cli::{format_duration, si};
use crate::gpu::Context;
use crate::render::{self, PreparedScene, RenderSettings};

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object per scene instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Runs per scene; the median is reported.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: u32,
    /// Directory holding the bundled scenes.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))]
    pub scenes: PathBuf,
    /// Vulkan device by index or name substring.
    #[arg(long)]
    pub device: Option<String>,
}

/// A bundled scene and the fixed settings it is benchmarked at.
struct Case {
    file: &'static str,
    width: u32,
    height: u32,
    spp: u32,
    background: [f32; 3],
}

const CASES: &[Case] = &[
    Case {
        file: "cornell-box.gltf",
        width: 256,
        height: 256,
        spp: 16,
        background: [0.0; 3],
    },
    Case {
        file: "furnace.gltf",
        width: 256,
        height: 256,
        spp: 16,
        background: [1.0; 3],
    },
    Case {
        file: "blob-field.glb",
        width: 320,
        height: 180,
        spp: 8,
        background: [0.0; 3],
    },
];

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

pub fn run(args: &BenchArgs) -> Result<()> {
    let context = Context::new(args.device.as_deref())?;
    if !args.json {
        println!("device: {}", context.info().describe());
        println!(
            "{:<18} {:>9} {:>6} {:>10} {:>12} {:>14} {:>12}",
            "scene", "size", "spp", "BVH build", "first sample", "samples/s", "rays/s"
        );
    }
    for case in CASES {
        let path = args.scenes.join(case.file);
        let settings = RenderSettings {
            width: Some(case.width),
            height: Some(case.height),
            spp: case.spp,
            background: case.background,
            ..RenderSettings::default()
        };
        let (mut bvh, mut first, mut sps, mut rps) = (vec![], vec![], vec![], vec![]);
        let mut triangles = 0;
        for _ in 0..args.runs {
            let prepared = PreparedScene::load(&path)
                .with_context(|| format!("bench scene {}", path.display()))?;
            triangles = prepared.scene.positions.len();
            let (_, stats) =
                render::render_prepared(&context, &prepared, &settings, &mut render::Quiet)?;
            bvh.push(prepared.bvh_time.as_secs_f64());
            first.push(stats.first_sample.as_secs_f64());
            sps.push(stats.samples_per_second());
            rps.push(stats.rays_per_second());
        }
        let (bvh, first, sps, rps) = (median(bvh), median(first), median(sps), median(rps));
        if args.json {
            println!(
                "{{\"scene\":\"{}\",\"triangles\":{triangles},\"width\":{},\"height\":{},\"spp\":{},\"runs\":{},\"device\":{:?},\"bvh_build_s\":{bvh:.6},\"first_sample_s\":{first:.6},\"samples_per_s\":{sps:.1},\"rays_per_s\":{rps:.1}}}",
                case.file, case.width, case.height, case.spp, args.runs, context.info().name
            );
        } else {
            println!(
                "{:<18} {:>9} {:>6} {:>10} {:>12} {:>14} {:>12}",
                case.file,
                format!("{}x{}", case.width, case.height),
                case.spp,
                format_duration(Duration::from_secs_f64(bvh)),
                format_duration(Duration::from_secs_f64(first)),
                si(sps),
                si(rps)
            );
        }
    }
    Ok(())
}
