//! A structured mutation fuzzer on stable Rust over everything bounce reads: glTF JSON and
//! GLB chunks (accessors, images and all), environment maps (.hdr, .exr), checkpoints and
//! merge inputs. Seeds are the bundled scenes, the shared sample models and the
//! glTF-Validator corpus, plus small state files made here. Every case must give an error or
//! a result: a panic fails the run, and a case running past `CASE_LIMIT` aborts it as a hang.
//!
//! The suite runs a bounded run with a fixed seed. A longer one, alone and optimised:
//!
//! ```text
//! BOUNCE_FUZZ_CASES=100000 BOUNCE_FUZZ_SEED=7 cargo test --release --test suite fuzz -- --nocapture
//! ```
//!
//! A failing case is saved under `target/fuzz-findings/`; once fixed, it goes into
//! `tests/fuzz-regressions/` (see its README), which every run replays first.

mod mutate;
mod seeds;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bounce::film::{checkpoint, merge};
use bounce::render::PreparedScene;
use bounce::scene::EnvironmentMap;

use crate::common;
use mutate::Rng;
use seeds::{Seed, Seeds};

/// A case running longer than this is a hang.
const CASE_LIMIT: Duration = Duration::from_secs(20);

/// What one case feeds to bounce.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Target {
    Scene,
    Environment,
    Checkpoint,
    Merge,
}

impl Target {
    fn name(&self) -> &'static str {
        match self {
            Target::Scene => "scene",
            Target::Environment => "environment map",
            Target::Checkpoint => "checkpoint",
            Target::Merge => "merge input",
        }
    }
}

/// Feeds `path` to the reader for `target`; true when it was accepted. `good_part` is an
/// intact partial render to merge a mutated one with.
fn run_case(target: &Target, path: &Path, good_part: &Path, dir: &Path) -> bool {
    match target {
        Target::Scene => PreparedScene::load(path).is_ok(),
        Target::Environment => EnvironmentMap::load(path).is_ok(),
        Target::Checkpoint => checkpoint::read_checkpoint(path).is_ok(),
        Target::Merge => {
            let out = dir.join("merged.exr");
            merge::merge(&[good_part.to_path_buf(), path.to_path_buf()], &out).is_ok()
        }
    }
}

/// The target a regression input is replayed against, from its name.
fn target_of(path: &Path) -> Option<Target> {
    let name = path.file_name()?.to_str()?;
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        _ if name.starts_with("merge-") => Target::Merge,
        "gltf" | "glb" => Target::Scene,
        "hdr" | "exr" => Target::Environment,
        "ckpt" => Target::Checkpoint,
        _ => return None,
    })
}

#[derive(Default)]
struct Tally {
    cases: u64,
    accepted: u64,
    panics: Vec<String>,
}

/// Aborts the process when a case runs past `CASE_LIMIT`: a hang cannot be unwound.
fn start_watchdog(started: Arc<AtomicU64>, epoch: Instant) {
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(500));
        let at = started.load(Ordering::SeqCst);
        if at == u64::MAX {
            return;
        }
        let running = epoch.elapsed().saturating_sub(Duration::from_millis(at));
        if running > CASE_LIMIT {
            eprintln!("fuzz: a case has run for {running:?}: a hang (see target/fuzz-findings)");
            std::process::abort();
        }
    });
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Peak resident memory of this process (VmHWM), in MiB.
fn peak_memory_mib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}

#[test]
fn fuzz_every_reader_with_mutated_inputs() {
    let dir = common::temp_dir("fuzz");
    let findings = common::repo().join("target/fuzz-findings");
    let _ = std::fs::create_dir_all(&findings);
    let seeds = Seeds::collect(&dir);
    let good_part = seeds.good_part.clone();
    let cases = env_u64("BOUNCE_FUZZ_CASES", 4000);
    let mut rng = Rng::new(env_u64("BOUNCE_FUZZ_SEED", 1));
    let epoch = Instant::now();
    let started = Arc::new(AtomicU64::new(u64::MAX - 1));
    start_watchdog(Arc::clone(&started), epoch);

    let mut tallies: Vec<(&'static str, Tally)> = Vec::new();
    // The case that raised the peak memory most (MiB), kept as target/fuzz-findings/memory-peak.*.
    let mut biggest = (0u64, String::new());
    let mut record = |target: &Target, input: &Path, bytes: &[u8], label: &str| {
        // Saved before it runs, so a hang or an abort leaves the input behind.
        let keep = findings.join(format!(
            "last-{}",
            input.file_name().unwrap().to_string_lossy()
        ));
        let _ = std::fs::write(&keep, bytes);
        let peak_before = peak_memory_mib().unwrap_or(0);
        started.store(epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            run_case(target, input, &good_part, &dir)
        }));
        started.store(u64::MAX - 1, Ordering::SeqCst);
        let growth = peak_memory_mib().unwrap_or(0).saturating_sub(peak_before);
        if growth > biggest.0 {
            let kept = findings.join(format!(
                "memory-peak.{}",
                input.extension().unwrap_or_default().to_string_lossy()
            ));
            let _ = std::fs::write(&kept, bytes);
            biggest = (growth, format!("{} {label}", target.name()));
        }
        let position = match tallies.iter().position(|(n, _)| *n == target.name()) {
            Some(p) => p,
            None => {
                tallies.push((target.name(), Tally::default()));
                tallies.len() - 1
            }
        };
        let tally = &mut tallies[position].1;
        tally.cases += 1;
        match outcome {
            Ok(accepted) => tally.accepted += u64::from(accepted),
            Err(_) => {
                let name = format!("panic-{}-{label}", tally.panics.len());
                let kept = findings.join(format!(
                    "{name}.{}",
                    input.extension().unwrap_or_default().to_string_lossy()
                ));
                let _ = std::fs::write(&kept, bytes);
                tally
                    .panics
                    .push(format!("{label}: kept as {}", kept.display()));
            }
        }
    };

    // The regression inputs first: each once found a fault.
    let regressions = common::repo().join("tests/fuzz-regressions");
    let mut replayed = 0;
    for entry in std::fs::read_dir(&regressions).expect("tests/fuzz-regressions") {
        let path = entry.unwrap().path();
        if let Some(target) = target_of(&path) {
            let bytes = std::fs::read(&path).unwrap();
            record(&target, &path, &bytes, "regression");
            replayed += 1;
        }
    }

    let start = Instant::now();
    for case in 0..cases {
        let seed: &Seed = seeds.pick(&mut rng);
        let (target, input, bytes) = seeds.mutated(seed, &mut rng, &dir);
        std::fs::write(&input, &bytes).unwrap();
        record(&target, &input, &bytes, &format!("case{case}"));
    }
    started.store(u64::MAX, Ordering::SeqCst);

    let elapsed = start.elapsed();
    let mut panics = Vec::new();
    eprintln!(
        "fuzz: {cases} cases from {} seeds in {elapsed:.1?} ({} regression inputs replayed), \
         peak memory {} MiB",
        seeds.len(),
        replayed,
        peak_memory_mib().map_or("?".into(), |m| m.to_string())
    );
    if biggest.0 > 0 {
        eprintln!(
            "fuzz: the case that raised the peak most: {} (+{} MiB)",
            biggest.1, biggest.0
        );
    }
    for (name, tally) in &tallies {
        eprintln!(
            "fuzz: {name}: {} inputs, {} accepted, {} refused, {} panics",
            tally.cases,
            tally.accepted,
            tally.cases - tally.accepted - tally.panics.len() as u64,
            tally.panics.len()
        );
        panics.extend(tally.panics.iter().cloned());
    }
    assert!(
        panics.is_empty(),
        "{} inputs panicked:\n{}",
        panics.len(),
        panics.join("\n")
    );
    // Enough of the inputs must get past the first checks for the run to mean anything.
    let scene = tallies.iter().find(|(n, _)| *n == "scene").map(|(_, t)| t);
    assert!(
        scene.is_some_and(|t| t.accepted > 0 && t.accepted < t.cases),
        "mutated scenes should be both accepted and refused"
    );
}
