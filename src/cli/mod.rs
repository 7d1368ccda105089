//! The command line: argument parsing (clap derive) and the wiring of library stages for each
//! subcommand. Exit codes: 0 success, 1 error (one-line cause chain on stderr), 2 bad usage,
//! 3 stopped by SIGINT or SIGTERM after writing the outputs and the checkpoint, 4 the device
//! was lost (the film last read back is saved as a checkpoint to resume from).

mod bench;
mod info;
mod job;
mod progress;
mod render_cmd;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};

use bounce::render::RenderStats;

pub use render_cmd::{RenderArgs, ResumeArgs};

/// Exit code of a render stopped by SIGINT or SIGTERM (outputs and checkpoint written).
pub const EXIT_INTERRUPTED: u8 = 3;

/// Exit code of a render whose device was lost (see [`DeviceLostError`]).
pub const EXIT_DEVICE_LOST: u8 = 4;

/// The device was lost mid-render; the message says where the film was saved and how to
/// resume it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct DeviceLostError(String);

/// The process exit code for a command that failed with `error`.
pub fn exit_code(error: &anyhow::Error) -> u8 {
    if error.downcast_ref::<DeviceLostError>().is_some() {
        EXIT_DEVICE_LOST
    } else {
        1
    }
}

/// How a command ended, when it did not fail.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    Done,
    Interrupted,
}

#[derive(Parser, Debug)]
#[command(
    name = "bounce",
    version,
    about = "A physically based path tracer for glTF scenes, on Vulkan compute"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a glTF 2.0 scene (.gltf or .glb) to PNG and/or EXR.
    Render(Box<RenderArgs>),
    /// Continue a render from its checkpoint.
    Resume(ResumeArgs),
    /// Combine partial renders of disjoint sample ranges into one EXR.
    Merge {
        /// Partial renders (EXR files from `render --sample-range`).
        inputs: Vec<PathBuf>,
        /// The merged EXR.
        #[arg(short, long)]
        output: PathBuf,
        // --denoise: the merged image, into a `denoised` layer.
        #[command(flatten)]
        denoise: render_cmd::DenoiseArgs,
    },
    /// Print what a scene contains and how its BVH came out.
    Info {
        /// The glTF scene.
        scene: PathBuf,
    },
    /// List the Vulkan devices (the index or a name substring goes to --device).
    Devices,
    /// Render the bundled scenes at fixed settings and report speed.
    Bench(bench::BenchArgs),
}

pub fn run(cli: Cli) -> Result<Outcome> {
    let done = |r: Result<()>| r.map(|()| Outcome::Done);
    catch_file_size_limit()?;
    if matches!(
        cli.command,
        Command::Render(_) | Command::Resume(_) | Command::Bench(_)
    ) {
        bounce::kernel_variants::parse_in_background();
    }
    match cli.command {
        Command::Render(args) => render_cmd::render(&args),
        Command::Resume(args) => render_cmd::resume(&args),
        Command::Merge {
            inputs,
            output,
            denoise,
        } => done(render_cmd::merge(&inputs, &output, &denoise)),
        Command::Info { scene } => done(info::info(&scene)),
        Command::Devices => done(info::devices()),
        Command::Bench(args) => done(bench::run(&args)),
    }
}

/// Makes a write beyond the file-size limit (`ulimit -f`) fail with EFBIG instead of killing
/// the process: SIGXFSZ's default action ends it mid-write, so no error is printed and the
/// temporary file of an atomic write is left behind. With a handler installed the write
/// returns an error, which names the file and removes the temporary one like any other.
fn catch_file_size_limit() -> Result<()> {
    // Any handler will do; the flag it sets is never read.
    #[cfg(unix)]
    signal_hook::flag::register(signal_hook::consts::SIGXFSZ, std::sync::Arc::default())
        .context("installing the SIGXFSZ handler")?;
    Ok(())
}

/// The one-line message of an error and its causes, outermost first, joined by ": ". A cause
/// whose text the message already ends with is left out: several errors spell their cause in
/// their own message and also name it as their source, and printing it twice says nothing new.
pub fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if message.is_empty() {
            message = text;
        } else if !message.ends_with(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

/// Prints what loading `path` changed or left out, one line each.
pub fn print_warnings(path: &std::path::Path, warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
}

/// The one-line summary of a render.
pub fn summary(stats: &RenderStats) -> String {
    format!(
        "{}x{}, {} spp, {}, {} samples/s, {} rays/s",
        stats.width,
        stats.height,
        stats.spp,
        format_duration(stats.wall),
        si(stats.samples_per_second()),
        si(stats.rays_per_second())
    )
}

pub fn format_duration(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// A count with an SI prefix: 1.23 M.
pub fn si(x: f64) -> String {
    if x >= 1e9 {
        format!("{:.2} G", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.2} M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.2} k", x / 1e3)
    } else {
        format!("{x:.1}")
    }
}

#[cfg(test)]
mod error_message_tests {
    use super::error_message;

    #[derive(Debug, thiserror::Error)]
    #[error("scene.gltf: not valid JSON: {source}")]
    struct Spelled {
        source: std::io::Error,
    }

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let cause = std::io::Error::other("expected value at line 1 column 1");
        let error = anyhow::Error::new(Spelled { source: cause });
        assert_eq!(
            error_message(&error),
            "scene.gltf: not valid JSON: expected value at line 1 column 1"
        );
    }

    #[test]
    fn context_and_causes_are_joined() {
        let error = anyhow::Error::new(std::io::Error::other("disk full"))
            .context("writing out.exr")
            .context("render");
        assert_eq!(error_message(&error), "render: writing out.exr: disk full");
    }
}
