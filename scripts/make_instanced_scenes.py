#!/usr/bin/env python3
"""Generates large instanced test scenes for measuring memory and load time (not committed:
they are big, and this makes them in seconds).

Run from anywhere (Python 3.11, numpy; ``pip install -r scripts/requirements.txt``)::

    python3 scripts/make_instanced_scenes.py --out DIR

It writes, deterministically, into DIR:

* ``rocks-100.glb``: one noise-displaced sphere of 100,352 triangles placed by 100 nodes
  (10M placed triangles), on a 10 x 10 grid, each turned and scaled differently;
* ``rocks-1000.glb``: the same sphere placed 1,000 times by one node with
  ``EXT_mesh_gpu_instancing`` (100M placed triangles), on a 40 x 25 grid;
* ``rocks-10.glb``: 10 placements by nodes (1M placed triangles), the size the flat BVH
  still renders, for comparing the two;
* ``one-rock-10m.glb``: a single such sphere of 10,008,338 unique triangles;
* ``one-rock-10m-attributes.glb``: the same with TEXCOORD_0 and COLOR_0, whose per-triangle
  arrays (240 MB each) exceed one storage binding on lavapipe (128 MiB);
* ``one-rock-10m-all-attributes.glb``: the same with TEXCOORD_1 and TANGENT too, whose
  shading table (90M rows of 16 bytes) exceeds one 2D image on lavapipe (64M rows).

Each has a camera that sees the whole field, and a sun (KHR_lights_punctual).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_scenes import GltfBuilder, fbm, look_at_quaternion, smooth_normals, uv_sphere  # noqa: E402


def rock(segments: int, rings: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit sphere pushed in and out by noise: positions, normals, triangles."""
    base, tris = uv_sphere(segments, rings)
    bumps = fbm(base * 1.6, seed=7, octaves=4)
    positions = base * (1.0 + 0.3 * bumps)[:, None]
    return positions, smooth_normals(positions, tris), tris


def field(
    name: str, out: Path, count: int, columns: int, gpu_instancing: bool, mesh, attributes: int = 0
) -> None:
    """`attributes`: 0 none, 2 TEXCOORD_0 and COLOR_0, 4 TEXCOORD_1 and TANGENT as well."""
    b = GltfBuilder(f"bounce scripts/make_instanced_scenes.py ({name})")
    material = b.material("clay", (0.7, 0.4, 0.3))
    positions, normals, tris = mesh
    rock_mesh = b.mesh("rock", positions, normals, tris, material)
    if attributes >= 2:
        # Spherical UVs and a colour from the normal: attributes to carry, not to look at.
        d = positions / np.linalg.norm(positions, axis=1, keepdims=True)
        uv = np.stack([np.arctan2(d[:, 2], d[:, 0]) / (2 * math.pi) + 0.5, np.arccos(np.clip(d[:, 1], -1, 1)) / math.pi], 1)
        primitive = b.doc["meshes"][rock_mesh]["primitives"][0]
        primitive["attributes"]["TEXCOORD_0"] = b.floats(uv, "VEC2")
        primitive["attributes"]["COLOR_0"] = b.floats(0.5 + 0.5 * normals, "VEC3")
    if attributes >= 4:
        primitive["attributes"]["TEXCOORD_1"] = b.floats(2.0 * uv, "VEC2")
        # A unit tangent around the vertical axis (the poles get any perpendicular).
        t = np.cross(np.array([0.0, 1.0, 0.0]), normals)
        flat = np.linalg.norm(t, axis=1) < 1e-6
        t[flat] = (1.0, 0.0, 0.0)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        primitive["attributes"]["TANGENT"] = b.floats(np.concatenate([t, np.ones((len(t), 1))], 1), "VEC4")
    rows = math.ceil(count / columns)
    k = np.arange(count)
    row, col = np.divmod(k, columns)
    x = (col - (columns - 1) / 2) * 3.0
    z = (row - (rows - 1) / 2) * 3.0
    angle = 0.37 * k
    scale = 1.0 + 0.2 * np.sin(1.7 * k)
    if gpu_instancing:
        node = b.node("rocks", mesh=rock_mesh)
        half = angle / 2
        b.doc["nodes"][node]["extensions"] = {
            "EXT_mesh_gpu_instancing": {
                "attributes": {
                    "TRANSLATION": b.floats(np.stack([x, np.zeros(count), z], 1), "VEC3"),
                    "ROTATION": b.floats(
                        np.stack([np.zeros(count), np.sin(half), np.zeros(count), np.cos(half)], 1), "VEC4"
                    ),
                    "SCALE": b.floats(np.repeat(scale[:, None], 3, 1), "VEC3"),
                }
            }
        }
        b.extensions.add("EXT_mesh_gpu_instancing")
    else:
        for i in range(count):
            b.node(
                f"rock {i}",
                mesh=rock_mesh,
                translation=(x[i], 0.0, z[i]),
                rotation=(0.0, math.sin(angle[i] / 2), 0.0, math.cos(angle[i] / 2)),
                scale=(scale[i],) * 3,
            )
    b.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"name": "sun", "type": "directional", "intensity": 3.0}]}}
    b.extensions.add("KHR_lights_punctual")
    sun = b.node("sun", rotation=look_at_quaternion((0.0, 0.0, 0.0), (-0.4, -0.8, -0.5)))
    b.doc["nodes"][sun]["extensions"] = {"KHR_lights_punctual": {"light": 0}}
    extent = 1.5 * max(columns, rows) * 3.0 / 2 + 2.0
    eye, target = (0.0, extent * 0.8, extent * 1.2), (0.0, 0.0, 0.0)
    camera = b.camera("camera", math.radians(45.0), 16.0 / 9.0, 0.05)
    b.node("camera", camera=camera, translation=eye, rotation=look_at_quaternion(eye, target))
    b.write_glb(out / f"{name}.glb")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    small = rock(224, 225)  # 2 * 224 * 224 = 100,352 triangles
    field("rocks-10", args.out, 10, 5, False, small)
    field("rocks-100", args.out, 100, 10, False, small)
    field("rocks-1000", args.out, 1000, 40, True, small)
    big = rock(2237, 2238)  # 10,008,338 triangles
    field("one-rock-10m", args.out, 1, 1, False, big)
    field("one-rock-10m-attributes", args.out, 1, 1, False, big, attributes=2)
    field("one-rock-10m-all-attributes", args.out, 1, 1, False, big, attributes=4)


if __name__ == "__main__":
    main()
