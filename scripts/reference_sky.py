#!/usr/bin/env python3
"""Makes the bundled sky (``scenes/sky.exr``) and the Mitsuba 3 reference of
``scenes/outdoor.gltf`` lit by it.

Run from anywhere (Python 3.11; ``pip install -r scripts/requirements.txt``)::

    python3 scripts/reference_sky.py                # sky + reference (about 5 minutes)
    python3 scripts/reference_sky.py --spp 1024 --png preview.png

The sky is an analytic function of direction: a horizon-to-zenith gradient, a dark ground
below the horizon (blended over a few degrees), and a small bright sun (a Gaussian lobe of
1.5 degrees, peak radiance 2000). Both renderers get it sampled on their own texel grids
rather than one resampling the other's image, because their lat-long conventions differ:

* bounce (three.js convention): texel (x, y) of a W x H map is centred at
  u = (x + 0.5) / W, v = (y + 0.5) / H, and (u, v) is the direction
  d = (sin(theta) cos(phi), cos(theta), sin(theta) sin(phi)) with theta = pi v and
  phi = 2 pi (u - 0.5);
* Mitsuba 3 ``envmap`` (src/emitters/envmap.cpp): texel (x, y) sits at u = (x + 0.5) / W and
  v = y / (H - 1), i.e. rows on the poles, and (u, v) is
  d = (sin(phi) sin(theta), cos(theta), -cos(phi) sin(theta)) with phi = 2 pi u.

Both interpolate bilinearly, so each represents the same smooth function; the sun is
wide enough (about one texel sigma) for either grid to carry its power to well under 0.1%.
The reference turns the map by ROTATE_DEGREES about +Y (bounce: ``--env-rotate``,
Mitsuba: ``to_world = rotate([0, 1, 0], angle)``; both look a world direction d up at
R_y(-angle) d), so a sign error in either rotation would move the sun and fail the test.

Outputs: ``scenes/sky.exr`` (float32 RGB, 256 x 128), ``tests/data/STEM-sky-ref.exr`` and
``tests/data/STEM-sky-ref.json`` for the scene ``--scene`` (``outdoor.gltf`` by default;
``outdoor-metal.gltf`` has a white rough-metal sphere, ``outdoor-glass.gltf`` a clear
smooth glass one) (settings, mean luminance and its standard error from
the spread of the chunks). Geometry and camera come from the glTF file through
scripts/reference_cornell.py's reader.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_cornell import (  # noqa: E402
    MAX_DEPTH,
    SIZE,
    luminance,
    mitsuba_scene,
    render_chunks,
    scene_from_gltf,
    write_exr,
    write_png,
)

REPO = Path(__file__).resolve().parent.parent
SKY = REPO / "scenes" / "sky.exr"
DATA = REPO / "tests" / "data"
WIDTH, HEIGHT = 256, 128
ROTATE_DEGREES = 30.0
REFERENCE_SEED = 1

ZENITH = np.array([0.25, 0.45, 1.0]) * 0.7
HORIZON = np.array([0.9, 0.95, 1.0])
GROUND = np.array([0.18, 0.15, 0.12])
SUN_DIRECTION = np.array([-0.5, 0.6, -0.6]) / np.linalg.norm([-0.5, 0.6, -0.6])
SUN_COLOUR = np.array([1.0, 0.92, 0.8])
SUN_PEAK = 2000.0
SUN_SIGMA = math.radians(1.5)


def sky(d: np.ndarray) -> np.ndarray:
    """Radiance (rgb) arriving from unit directions d (..., 3) in the map's frame, +Y up."""
    y = d[..., 1:2]
    t = np.sqrt(np.clip(y, 0.0, 1.0))
    above = HORIZON * (1.0 - t) + ZENITH * t
    s = np.clip((y + 0.03) / 0.06, 0.0, 1.0)
    blend = s * s * (3.0 - 2.0 * s)
    radiance = GROUND * (1.0 - blend) + above * blend
    angle = np.arccos(np.clip(d @ SUN_DIRECTION, -1.0, 1.0))[..., None]
    return radiance + SUN_COLOUR * SUN_PEAK * np.exp(-0.5 * (angle / SUN_SIGMA) ** 2)


def bounce_sky() -> np.ndarray:
    u = (np.arange(WIDTH) + 0.5) / WIDTH
    v = (np.arange(HEIGHT) + 0.5) / HEIGHT
    theta, phi = np.pi * v[:, None], 2.0 * np.pi * (u[None, :] - 0.5)
    d = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta) + 0 * phi, np.sin(theta) * np.sin(phi)], -1)
    return sky(d)


def mitsuba_sky() -> np.ndarray:
    u = (np.arange(WIDTH) + 0.5) / WIDTH
    v = np.arange(HEIGHT) / (HEIGHT - 1)
    theta, phi = np.pi * v[:, None], 2.0 * np.pi * u[None, :]
    d = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta) + 0 * phi, -np.cos(phi) * np.sin(theta)], -1)
    return sky(d)


def sky_emitter(mi) -> dict:
    """The sky as Mitsuba's envmap emitter, turned as bounce's --env-rotate 30 turns it."""
    bitmap = mi.Bitmap(mitsuba_sky().astype(np.float32), mi.Bitmap.PixelFormat.RGB)
    return {
        "sky": {
            "type": "envmap",
            "bitmap": bitmap,
            "to_world": mi.ScalarTransform4f().rotate([0.0, 1.0, 0.0], ROTATE_DEGREES),
        }
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--spp", type=int, default=32768, help="samples per pixel of the reference")
    parser.add_argument("--chunks", type=int, default=16, help="renders (distinct seeds) the spp are split into")
    parser.add_argument("--png", type=Path, help="also write a tone-mapped sRGB PNG of the reference here")
    parser.add_argument("--out", type=Path, default=DATA, help="output directory (default: <repo>/tests/data)")
    parser.add_argument(
        "--scene", type=Path, default=REPO / "scenes" / "outdoor.gltf",
        help="the scene to light (default scenes/outdoor.gltf; also scenes/outdoor-metal.gltf, "
        "scenes/outdoor-glass.gltf)",
    )
    args = parser.parse_args()
    if args.spp % args.chunks:
        sys.exit("--spp must be a multiple of --chunks")

    import mitsuba as mi

    variant = "scalar_rgb"
    mi.set_variant(variant)
    write_exr(mi, SKY, bounce_sky())
    print(f"wrote {SKY} ({WIDTH}x{HEIGHT})")

    meshes, camera = scene_from_gltf(args.scene)
    stem = args.scene.stem
    scene = mitsuba_scene(mi, meshes, camera, REFERENCE_SEED, sky_emitter(mi))
    reference, stderr, seconds = render_chunks(mi, scene, args.spp, args.chunks, REFERENCE_SEED)
    mean = luminance(reference)
    args.out.mkdir(parents=True, exist_ok=True)
    write_exr(mi, args.out / f"{stem}-sky-ref.exr", reference)
    if args.png:
        write_png(mi, args.png, reference)
    metadata = {
        "scene": f"scenes/{args.scene.name}",
        "environment": "scenes/sky.exr",
        "env_rotate_degrees": ROTATE_DEGREES,
        "script": "scripts/reference_sky.py",
        "renderer": "Mitsuba 3",
        "mitsuba_version": mi.__version__,
        "variant": variant,
        "integrator": "path",
        "max_depth": MAX_DEPTH,
        "spp": args.spp,
        "width": SIZE,
        "height": SIZE,
        "rfilter": "box",
        "sampler": "independent",
        "render_seeds": [REFERENCE_SEED + k for k in range(args.chunks)],
        "mean_luminance_rec709": mean,
        "mean_luminance_stderr": stderr,
        "render_seconds": round(seconds, 1),
    }
    (args.out / f"{stem}-sky-ref.json").write_text(json.dumps(metadata, indent=2) + "\n")
    print(f"reference: {args.spp} spp in {seconds:.1f} s, mean luminance {mean:.6f} +- {stderr:.2e}")


if __name__ == "__main__":
    main()
