//! Progress on stderr: an indicatif bar on a terminal (samples done and target, samples/s,
//! elapsed, ETA, the noise estimate), one plain line every few seconds otherwise, nothing with
//! `--quiet`.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use super::{format_duration, si};
use bounce::render::Progress;

/// How often the plain (non-terminal) display prints a line.
const PLAIN_INTERVAL: Duration = Duration::from_secs(10);

pub enum ProgressDisplay {
    Quiet,
    Bar(indicatif::ProgressBar),
    Plain { last: Instant },
}

impl ProgressDisplay {
    /// `target` of u32::MAX means "until a time or noise budget".
    pub fn new(quiet: bool, target: u32) -> ProgressDisplay {
        if quiet {
            return ProgressDisplay::Quiet;
        }
        if !std::io::stderr().is_terminal() {
            return ProgressDisplay::Plain {
                last: Instant::now(),
            };
        }
        let bounded = target != u32::MAX;
        let bar = indicatif::ProgressBar::with_draw_target(
            bounded.then_some(u64::from(target)),
            indicatif::ProgressDrawTarget::stderr(),
        );
        let template = if bounded {
            "{bar:32} {pos}/{len} spp  {msg}  elapsed {elapsed}  eta {eta}"
        } else {
            "{spinner} {pos} spp  {msg}  elapsed {elapsed}"
        };
        if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        ProgressDisplay::Bar(bar)
    }

    fn describe(p: &Progress) -> String {
        let mut text = format!("{} samples/s", si(p.samples_per_second));
        if let Some(noise) = p.noise {
            text.push_str(&format!("  noise {noise:.4}"));
        }
        if let Some(active) = p.active_pixels {
            text.push_str(&format!("  {active} px active"));
        }
        text
    }

    pub fn update(&mut self, p: &Progress) {
        match self {
            ProgressDisplay::Quiet => {}
            ProgressDisplay::Bar(bar) => {
                bar.set_position(u64::from(p.done));
                bar.set_message(Self::describe(p));
            }
            ProgressDisplay::Plain { last } => {
                if last.elapsed() >= PLAIN_INTERVAL {
                    *last = Instant::now();
                    let target = if p.target == u32::MAX {
                        String::new()
                    } else {
                        format!("/{}", p.target)
                    };
                    eprintln!(
                        "bounce: {}{target} spp, {}, elapsed {}",
                        p.done,
                        Self::describe(p),
                        format_duration(p.elapsed)
                    );
                }
            }
        }
    }

    /// Prints a warning line, above the bar on a terminal; also with `--quiet`, since a
    /// warning is not progress.
    pub fn warn(&self, message: &str) {
        match self {
            ProgressDisplay::Bar(bar) => bar.suspend(|| eprintln!("warning: {message}")),
            _ => eprintln!("warning: {message}"),
        }
    }

    pub fn finish(&self) {
        if let ProgressDisplay::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }
}
