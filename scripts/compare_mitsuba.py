#!/usr/bin/env python3
"""Head-to-head benchmark: bounce against Mitsuba 3 ``llvm_ad_rgb`` on the same scenes, machine and run.

Run from the repository (Python 3.11; ``pip install -r scripts/requirements.txt``; on Debian 12
also ``apt-get install libllvm19``, since Mitsuba's LLVM back end aborts with LLVM 15)::

    cargo build --release
    python3 scripts/compare_mitsuba.py                      # both scenes, defaults below
    python3 scripts/compare_mitsuba.py --scenes cornell --reference-spp 2048 --runs 3

It is a benchmark, not a test: nothing asserts a time. For each scene it

1. renders a high-spp reference with Mitsuba (cached in ``--out``, reused by later runs with
   the same spp);
2. renders the scene with each renderer at every sample count of ``--spp``, ``--runs`` times,
   alternating bounce and Mitsuba run by run so that both see the same machine state, each as
   a whole process timed from outside (scene loading, BVH build and kernel compilation
   included, as a user waits for them);
3. reports per renderer the median wall time and the relative MSE against the reference
   (mean over pixels and channels of (x - ref)^2 / (ref^2 + 0.01), as pbrt and Mitsuba report
   it) at each sample count, the samples/s (from the slope of time against spp, so start-up
   does not count, and overall at the largest count), and the time to relMSE 0.01: relMSE is
   fitted as a power of spp and time as a line in spp, both by least squares over the
   measured counts, and the time is read off at the spp where the fit crosses 0.01.

Scenes: the bundled Cornell box (256 x 256, 16 bounces = Mitsuba max_depth 17) and the
outdoor scene under ``scenes/sky.exr`` turned 30 degrees, both built for Mitsuba from the glTF
file by ``reference_cornell.py`` and ``reference_sky.py`` (the same mapping as the reference
images of the test suite). Mitsuba uses its ``independent`` sampler and ``box`` filter, as
bounce's pixels do; bounce uses its defaults (Owen-scrambled Sobol). The JSON written to
``--out/compare.json`` holds every measurement.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

REPO = Path(__file__).resolve().parent.parent
SIZE = 256
BOUNCES = 16
TARGET = 0.01
SCENES = {
    "cornell": {"gltf": REPO / "scenes" / "cornell-box.gltf", "sky": False},
    "outdoor": {"gltf": REPO / "scenes" / "outdoor.gltf", "sky": True},
}
ROTATE_DEGREES = 30.0


def llvm_library() -> str | None:
    """libLLVM 19 or later for Dr.Jit, where the environment does not name one."""
    found = sorted(glob.glob("/usr/lib/x86_64-linux-gnu/libLLVM.so.1[9]*") + glob.glob("/usr/lib/llvm-*/lib/libLLVM.so.*"))
    return found[-1] if found else None


def mitsuba_environment() -> dict:
    env = dict(os.environ)
    if "DRJIT_LIBLLVM_PATH" not in env and (lib := llvm_library()):
        env["DRJIT_LIBLLVM_PATH"] = lib
    return env


# --------------------------------------------------------------------------------------
# The Mitsuba worker: one render as its own process.


def mitsuba_worker(scene_name: str, spp: int, seed: int, out: Path, chunks: int) -> None:
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    from reference_cornell import mitsuba_scene, scene_from_gltf

    spec = SCENES[scene_name]
    meshes, camera = scene_from_gltf(spec["gltf"])
    extra = None
    if spec["sky"]:
        from reference_sky import ROTATE_DEGREES as SKY_ROTATION, sky_emitter

        # bounce is given the same turn on its command line.
        assert SKY_ROTATION == ROTATE_DEGREES
        extra = sky_emitter(mi)
    scene = mitsuba_scene(mi, meshes, camera, seed, extra, size=SIZE)
    total = np.zeros((SIZE, SIZE, 3))
    per_chunk = spp // chunks
    for k in range(chunks):
        total += np.array(mi.render(scene, seed=seed + k, spp=per_chunk), dtype=np.float64)
    image = total / chunks
    mi.Bitmap(image.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(str(out))


# --------------------------------------------------------------------------------------
# The driver.


def read_rgb(path: Path) -> np.ndarray:
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    return np.array(mi.Bitmap(str(path)), dtype=np.float64)[..., :3]


def rel_mse(image: np.ndarray, reference: np.ndarray) -> float:
    return float(np.mean((image - reference) ** 2 / (reference**2 + 0.01)))


def timed(command: list[str], env: dict | None = None) -> float:
    start = time.monotonic()
    result = subprocess.run(command, env=env, capture_output=True, text=True)
    seconds = time.monotonic() - start
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} failed ({result.returncode}):\n{result.stderr}")
    return seconds


def mitsuba_command(scene: str, spp: int, seed: int, out: Path, chunks: int = 1) -> list[str]:
    return [sys.executable, __file__, "--worker", scene, "--spp", str(spp), "--seed", str(seed),
            "--chunks", str(chunks), "--image", str(out)]


def bounce_command(binary: Path, scene: str, spp: int, seed: int, out: Path) -> list[str]:
    spec = SCENES[scene]
    command = [str(binary), "render", str(spec["gltf"]), "-o", str(out), "--width", str(SIZE),
               "--height", str(SIZE), "--spp", str(spp), "--max-bounces", str(BOUNCES),
               "--seed", str(seed), "--quiet"]
    if spec["sky"]:
        command += ["--env", str(REPO / "scenes" / "sky.exr"), "--env-rotate", str(ROTATE_DEGREES)]
    return command


def fit_time_to_target(spps: list[int], times: list[float], errors: list[float]) -> dict:
    """Least-squares fits: log relMSE = a + k log spp, time = t0 + t1 spp."""
    x = np.log(np.array(spps, dtype=float))
    k, a = np.polyfit(x, np.log(np.array(errors)), 1)
    t1, t0 = np.polyfit(np.array(spps, dtype=float), np.array(times), 1)
    spp_at_target = math.exp((math.log(TARGET) - a) / k)
    return {
        "relmse_exponent": k,
        "spp_at_target": spp_at_target,
        "seconds_to_target": t0 + t1 * spp_at_target,
        "startup_seconds": t0,
        "samples_per_second": SIZE * SIZE / t1 if t1 > 0 else float("inf"),
    }


def compare(args: argparse.Namespace, scene: str, env: dict) -> dict:
    args.out.mkdir(parents=True, exist_ok=True)
    reference_path = args.out / f"{scene}-ref-{args.reference_spp}.exr"
    if not reference_path.exists():
        print(f"{scene}: rendering the reference ({args.reference_spp} spp with Mitsuba)...", flush=True)
        chunks = max(1, args.reference_spp // 256)
        seconds = timed(mitsuba_command(scene, args.reference_spp, 1_000_000, reference_path, chunks), env)
        print(f"{scene}: reference in {seconds:.1f} s", flush=True)
    reference = read_rgb(reference_path)
    measured = {"bounce": {}, "mitsuba": {}}
    for spp in args.spp:
        for run in range(args.runs):
            seed = 1 + run
            for renderer in ("bounce", "mitsuba"):
                out = args.out / f"{scene}-{renderer}-{spp}-{run}.exr"
                if renderer == "bounce":
                    seconds = timed(bounce_command(args.bounce, scene, spp, seed, out))
                else:
                    seconds = timed(mitsuba_command(scene, spp, seed, out), env)
                error = rel_mse(read_rgb(out), reference)
                measured[renderer].setdefault(spp, []).append((seconds, error))
                print(f"{scene} {renderer:7} {spp:5} spp run {run}: {seconds:6.2f} s, relMSE {error:.3e}", flush=True)
    result = {"scene": scene, "size": SIZE, "reference_spp": args.reference_spp, "renderers": {}}
    for renderer, runs in measured.items():
        spps = sorted(runs)
        times = [statistics.median(t for t, _ in runs[s]) for s in spps]
        errors = [statistics.mean(e for _, e in runs[s]) for s in spps]
        fit = fit_time_to_target(spps, times, errors)
        fit["overall_samples_per_second"] = SIZE * SIZE * spps[-1] / times[-1]
        fit["per_spp"] = {str(s): {"median_seconds": t, "mean_relmse": e} for s, t, e in zip(spps, times, errors)}
        result["renderers"][renderer] = fit
    b, m = result["renderers"]["bounce"], result["renderers"]["mitsuba"]
    result["samples_per_second_ratio"] = b["samples_per_second"] / m["samples_per_second"]
    result["time_to_target_ratio"] = m["seconds_to_target"] / b["seconds_to_target"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    parser.add_argument("--spp", type=lambda s: [int(x) for x in s.split(",")], default=[16, 32, 64, 128],
                        help="comma-separated sample counts (default 16,32,64,128)")
    parser.add_argument("--runs", type=int, default=3, help="runs per renderer and sample count (median time)")
    parser.add_argument("--reference-spp", type=int, default=4096)
    parser.add_argument("--bounce", type=Path, default=REPO / "target" / "release" / "bounce")
    parser.add_argument("--out", type=Path, default=REPO / "target" / "compare-mitsuba")
    # The worker mode: one Mitsuba render in this process.
    parser.add_argument("--worker", choices=list(SCENES), help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--chunks", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--image", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        mitsuba_worker(args.worker, args.spp[0], args.seed, args.image, args.chunks)
        return
    if not args.bounce.exists():
        sys.exit(f"{args.bounce} not found: run `cargo build --release` first (or give --bounce)")
    env = mitsuba_environment()
    results = [compare(args, scene, env) for scene in args.scenes]
    (args.out / "compare.json").write_text(json.dumps(results, indent=2) + "\n")
    print()
    print(f"{'scene':8} {'renderer':8} {'samples/s':>11} {'start-up':>9} {'spp@0.01':>9} {'s to 0.01':>10}")
    for r in results:
        for renderer, fit in r["renderers"].items():
            print(f"{r['scene']:8} {renderer:8} {fit['samples_per_second']:11.0f} {fit['startup_seconds']:8.2f}s "
                  f"{fit['spp_at_target']:9.1f} {fit['seconds_to_target']:9.2f}s")
        # Both ratios read "bounce is this many times as fast": above 1 bounce wins.
        print(f"{r['scene']:8} bounce/Mitsuba: samples/s {r['samples_per_second_ratio']:.2f}x, "
              f"speed to relMSE {TARGET} (Mitsuba's time / bounce's) {r['time_to_target_ratio']:.2f}x")


if __name__ == "__main__":
    main()
