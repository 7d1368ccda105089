#!/usr/bin/env python3
"""Generates the bundled glTF 2.0 scenes in ``scenes/``.

Run from anywhere (Python 3.11, numpy; ``pip install -r scripts/requirements.txt``)::

    python3 scripts/make_scenes.py            # writes into <repo>/scenes/
    python3 scripts/make_scenes.py --out DIR  # writes somewhere else

It writes, deterministically (no clock, no global random state; the procedural scene uses
an integer hash, so the same numpy gives byte-identical files on every run):

* ``cornell-box.gltf`` + ``cornell-box.bin``: the Cornell box from the Cornell Program of
  Computer Graphics measured data ("Cornell Box Data", https://www.graphics.cornell.edu/
  online/box/data.html), millimetres converted to metres, one mesh per object, flat
  normals, counter-clockwise front faces towards the visible side.
* ``furnace.gltf`` (buffer embedded as a base64 data URI): a white unit UV sphere with
  smooth normals (3968 triangles) and a camera that sees all of it, for white-furnace tests.
* ``blob-field.glb``: a procedural ray-tracing workload (392k triangles): a noise-displaced
  terrain and 30 noise-displaced spheres placed by node transforms, lit by an
  emissive quad overhead.
* ``outdoor.gltf`` (embedded buffer): two diffuse spheres on an 8 m x 8 m ground plane and
  no lights of its own, to be lit by an environment map (``scenes/sky.exr``, made by
  ``scripts/reference_sky.py``); ``outdoor-metal.gltf`` makes the large sphere white metal
  of roughness 0.3, ``outdoor-glass.gltf`` clear smooth glass (KHR_materials_transmission,
  KHR_materials_ior 1.5, KHR_materials_volume).
* ``blob-forest.glb``: the instancing workload: a noise-displaced terrain (32k triangles) and
  three noise-displaced spheres of 6.3k triangles each, placed 400 times apiece by
  EXT_mesh_gpu_instancing (turned, scaled, set on the terrain): 7.6M placed triangles from
  51k unique ones, lit by a sun (KHR_lights_punctual).

Check the output with ``node scripts/validate_scenes.mjs`` (see that file).

Conventions (glTF 2.0 specification, "Coordinate System and Units", "Cameras", "Meshes"):
right-handed, +Y up, metres; a camera looks down its local -Z with +Y up; a triangle's
front face is the one whose vertices appear counter-clockwise; rotations are unit
quaternions stored as (x, y, z, w).
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import struct
from pathlib import Path

import numpy as np

# glTF enums (specification, "Properties Reference": accessor.componentType, bufferView.target).
FLOAT = 5126
UNSIGNED_SHORT = 5123
UNSIGNED_INT = 5125
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963

EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"
SPECULAR = "KHR_materials_specular"
TRANSMISSION = "KHR_materials_transmission"
IOR = "KHR_materials_ior"
VOLUME = "KHR_materials_volume"

REPO = Path(__file__).resolve().parent.parent


class GltfBuilder:
    """Collects the glTF objects and one binary buffer; the JSON is written in insertion order."""

    def __init__(self, generator: str) -> None:
        self.doc: dict = {
            "asset": {"version": "2.0", "generator": generator},
            "scene": 0,
            "scenes": [{"name": "scene", "nodes": []}],
            "nodes": [],
            "meshes": [],
            "materials": [],
            "cameras": [],
            "accessors": [],
            "bufferViews": [],
            "buffers": [],
        }
        self.bin = bytearray()
        self.extensions: set[str] = set()

    def _view(self, data: bytes, target: int) -> int:
        # Every bufferView starts 4-byte aligned, as accessors of 4-byte components require
        # (glTF 2.0 specification, accessors, "Data Alignment").
        self.bin.extend(b"\0" * (-len(self.bin) % 4))
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data), "target": target}
        self.bin.extend(data)
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def vec3(self, values: np.ndarray, with_bounds: bool) -> int:
        values = np.ascontiguousarray(values, dtype="<f4").reshape(-1, 3)
        accessor = {
            "bufferView": self._view(values.tobytes(), ARRAY_BUFFER),
            "componentType": FLOAT,
            "count": len(values),
            "type": "VEC3",
        }
        if with_bounds:
            # POSITION must carry min/max (specification, "Meshes" and "Accessors Bounds");
            # they are taken from the stored float32 values so they match the data bit for bit.
            accessor["min"] = [float(v) for v in values.min(axis=0)]
            accessor["max"] = [float(v) for v in values.max(axis=0)]
        self.doc["accessors"].append(accessor)
        return len(self.doc["accessors"]) - 1

    def floats(self, values: np.ndarray, kind: str) -> int:
        """A FLOAT accessor of ``kind`` (VEC2, VEC3 or VEC4) without a bufferView target, such
        as EXT_mesh_gpu_instancing's per-instance transforms or extra vertex attributes."""
        width = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[kind]
        values = np.ascontiguousarray(values, dtype="<f4").reshape(-1, width)
        self.bin.extend(b"\0" * (-len(self.bin) % 4))
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": values.nbytes}
        self.bin.extend(values.tobytes())
        self.doc["bufferViews"].append(view)
        accessor = {
            "bufferView": len(self.doc["bufferViews"]) - 1,
            "componentType": FLOAT,
            "count": len(values),
            "type": kind,
        }
        self.doc["accessors"].append(accessor)
        return len(self.doc["accessors"]) - 1

    def indices(self, values: np.ndarray) -> int:
        values = np.asarray(values).reshape(-1)
        if values.max() < 65535:
            data, component = values.astype("<u2"), UNSIGNED_SHORT
        else:
            data, component = values.astype("<u4"), UNSIGNED_INT
        self.doc["accessors"].append(
            {
                "bufferView": self._view(data.tobytes(), ELEMENT_ARRAY_BUFFER),
                "componentType": component,
                "count": len(data),
                "type": "SCALAR",
            }
        )
        return len(self.doc["accessors"]) - 1

    def material(
        self,
        name: str,
        rgb,
        emissive_rgb=None,
        emissive_strength: float = 1.0,
        metal_roughness=None,
        glass_thickness=None,
    ) -> int:
        """A Lambertian material, or with metal_roughness = r a metal (metallicFactor 1) of
        roughness r. Lambertian is expressed as the glTF dielectric without its specular
        layer: KHR_materials_specular with specularFactor 0 (F0 = F90 = 0), so the
        references (Mitsuba ``diffuse``) describe exactly the same surface.

        With glass_thickness = t, clear smooth glass instead: roughness 0, metallic 0,
        KHR_materials_transmission 1, KHR_materials_ior 1.5 and KHR_materials_volume with
        thickness t and no attenuation, so the mesh bounds a refracting volume (Mitsuba
        ``dielectric``, int_ior 1.5)."""
        if glass_thickness is not None:
            return self._glass(name, rgb, glass_thickness)
        metal = metal_roughness is not None
        material = {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [float(c) for c in rgb] + [1.0],
                "metallicFactor": 1.0 if metal else 0.0,
                "roughnessFactor": float(metal_roughness) if metal else 1.0,
            },
        }
        extensions = {}
        if not metal:
            extensions[SPECULAR] = {"specularFactor": 0.0}
            self.extensions.add(SPECULAR)
        if emissive_rgb is not None:
            # emissiveFactor is limited to [0, 1]; KHR_materials_emissive_strength scales it
            # to the actual radiance (extension specification, "Extending Materials").
            material["emissiveFactor"] = [float(c) for c in emissive_rgb]
            if emissive_strength != 1.0:
                extensions[EMISSIVE_STRENGTH] = {"emissiveStrength": float(emissive_strength)}
                self.extensions.add(EMISSIVE_STRENGTH)
        if extensions:
            material["extensions"] = extensions
        self.doc["materials"].append(material)
        return len(self.doc["materials"]) - 1

    def _glass(self, name: str, rgb, thickness: float) -> int:
        self.extensions.update((TRANSMISSION, IOR, VOLUME))
        self.doc["materials"].append(
            {
                "name": name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [float(c) for c in rgb] + [1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.0,
                },
                "extensions": {
                    TRANSMISSION: {"transmissionFactor": 1.0},
                    IOR: {"ior": 1.5},
                    VOLUME: {"thicknessFactor": float(thickness)},
                },
            }
        )
        return len(self.doc["materials"]) - 1

    def mesh(self, name: str, positions, normals, indices, material: int) -> int:
        primitive = {
            "attributes": {"POSITION": self.vec3(positions, True), "NORMAL": self.vec3(normals, False)},
            "indices": self.indices(indices),
            "material": material,
            "mode": 4,
        }
        self.doc["meshes"].append({"name": name, "primitives": [primitive]})
        return len(self.doc["meshes"]) - 1

    def node(self, name: str, mesh=None, camera=None, translation=None, rotation=None, scale=None) -> int:
        node: dict = {"name": name}
        for key, value in (("mesh", mesh), ("camera", camera)):
            if value is not None:
                node[key] = value
        for key, value in (("translation", translation), ("rotation", rotation), ("scale", scale)):
            if value is not None:
                node[key] = [float(v) for v in value]
        self.doc["nodes"].append(node)
        index = len(self.doc["nodes"]) - 1
        self.doc["scenes"][0]["nodes"].append(index)
        return index

    def camera(self, name: str, yfov: float, aspect: float, znear: float) -> int:
        self.doc["cameras"].append(
            {
                "name": name,
                "type": "perspective",
                "perspective": {"yfov": float(yfov), "aspectRatio": float(aspect), "znear": float(znear)},
            }
        )
        return len(self.doc["cameras"]) - 1

    def _finish(self, uri: str | None) -> dict:
        self.bin.extend(b"\0" * (-len(self.bin) % 4))
        buffer: dict = {"byteLength": len(self.bin)}
        if uri is not None:
            buffer["uri"] = uri
        self.doc["buffers"] = [buffer]
        if self.extensions:
            self.doc["extensionsUsed"] = sorted(self.extensions)
        return {k: v for k, v in self.doc.items() if v != []}

    def write_gltf(self, path: Path) -> None:
        """Writes ``path`` and its external buffer ``path.with_suffix('.bin')``."""
        bin_path = path.with_suffix(".bin")
        doc = self._finish(bin_path.name)
        path.write_text(json.dumps(doc, indent=2) + "\n")
        bin_path.write_bytes(bytes(self.bin))

    def write_embedded(self, path: Path) -> None:
        """Writes ``path`` with the buffer as a base64 data URI (specification, "Buffers and
        Buffer Views")."""
        uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode("ascii")
        path.write_text(json.dumps(self._finish(uri), indent=2) + "\n")

    def write_glb(self, path: Path) -> None:
        """Writes the binary container: 12-byte header, JSON chunk, BIN chunk (specification,
        "GLB File Format Specification")."""
        doc = self._finish(None)
        text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)  # JSON chunk is padded with spaces
        binary = bytes(self.bin)  # already 4-byte aligned, padding is zeros
        total = 12 + 8 + len(text) + 8 + len(binary)
        with path.open("wb") as f:
            f.write(struct.pack("<4sII", b"glTF", 2, total))
            f.write(struct.pack("<I4s", len(text), b"JSON"))
            f.write(text)
            f.write(struct.pack("<I4s", len(binary), b"BIN\0"))
            f.write(binary)


# --------------------------------------------------------------------------------------
# Geometry helpers


def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)) -> list[float]:
    """Unit quaternion (x, y, z, w) that turns a glTF camera (looking down -Z, +Y up) at eye
    towards target."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    true_up = np.cross(back, right)
    m = np.stack([right, true_up, back], axis=1)  # columns: local X, Y, Z in world space
    return matrix_to_quaternion(m)


def matrix_to_quaternion(m: np.ndarray) -> list[float]:
    """Rotation matrix to unit quaternion (Shoemake, "Animating rotation with quaternion
    curves", SIGGRAPH 1985), branching on the largest diagonal term for stability."""
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    return [float(v) for v in q / np.linalg.norm(q)]


def smooth_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Per-vertex normals as the area-weighted sum of the adjacent face normals (the
    unnormalised cross product is twice the area, so summing it weights by area)."""
    p0, p1, p2 = (positions[triangles[:, k]] for k in range(3))
    face = np.cross(p1 - p0, p2 - p0)
    normals = np.zeros_like(positions)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def uv_sphere(segments: int, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere: one vertex per pole, (rings - 1) latitude circles of `segments` vertices.
    No seam duplicates (there are no texture coordinates), so smooth normals are continuous.
    Triangles are counter-clockwise seen from outside."""
    theta = np.arange(1, rings) * (math.pi / rings)  # polar angle from +Y, poles excluded
    phi = np.arange(segments) * (2.0 * math.pi / segments)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring_points = np.stack(
        [st * np.sin(phi)[None, :], np.broadcast_to(ct, (rings - 1, segments)), st * np.cos(phi)[None, :]],
        axis=-1,
    ).reshape(-1, 3)
    positions = np.concatenate([[[0.0, 1.0, 0.0]], ring_points, [[0.0, -1.0, 0.0]]])
    north, south = 0, len(positions) - 1

    def ring_vertex(ring, seg):
        return 1 + ring * segments + seg % segments

    s = np.arange(segments)
    tris = [np.stack([np.full(segments, north), ring_vertex(0, s), ring_vertex(0, s + 1)], axis=1)]
    for r in range(rings - 2):
        a, b = ring_vertex(r, s), ring_vertex(r, s + 1)
        c, d = ring_vertex(r + 1, s), ring_vertex(r + 1, s + 1)
        tris.append(np.stack([a, c, d], axis=1))
        tris.append(np.stack([a, d, b], axis=1))
    last = rings - 2
    tris.append(np.stack([ring_vertex(last, s), np.full(segments, south), ring_vertex(last, s + 1)], axis=1))
    return positions, np.concatenate(tris).astype(np.int64)


def grid(n: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    """n x n quads covering [-size/2, size/2]^2 in the XZ plane, counter-clockwise seen from +Y."""
    coords = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(coords, coords, indexing="xy")  # row = z, column = x
    positions = np.stack([x, np.zeros_like(x), z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="xy")
    v00 = (j * (n + 1) + i).reshape(-1)
    v10, v01, v11 = v00 + 1, v00 + n + 1, v00 + n + 2
    # Seen from +Y (looking down -Y) with +X right, +Z points towards the viewer, so
    # v00 -> v01 -> v11 (x fixed then +z, then +x) runs counter-clockwise.
    tris = np.concatenate([np.stack([v00, v01, v11], 1), np.stack([v00, v11, v10], 1)])
    return positions, tris.astype(np.int64)


# --------------------------------------------------------------------------------------
# Deterministic gradient-free value noise on an integer hash


def _hash01(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray, seed: int) -> np.ndarray:
    """Lattice value in [0, 1) from a 32-bit integer hash (a mix of multiplies and
    xor-shifts in the style of Jenkins' integer hashes); platform independent."""
    with np.errstate(over="ignore"):
        h = (ix.astype(np.uint32) * np.uint32(0x8DA6B343)) ^ (iy.astype(np.uint32) * np.uint32(0xD8163841))
        h ^= iz.astype(np.uint32) * np.uint32(0xCB1AB31F)
        h ^= np.uint32(seed * 0x9E3779B9 & 0xFFFFFFFF)
        h ^= h >> np.uint32(16)
        h *= np.uint32(0x7FEB352D)
        h ^= h >> np.uint32(15)
        h *= np.uint32(0x846CA68B)
        h ^= h >> np.uint32(16)
    return (h >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def value_noise(p: np.ndarray, seed: int) -> np.ndarray:
    """Trilinear interpolation of hashed lattice values with a quintic fade (Perlin,
    "Improving noise", SIGGRAPH 2002, for the fade curve); result in [-1, 1]."""
    cell = np.floor(p)
    f = p - cell
    w = f * f * f * (f * (f * 6 - 15) + 10)
    c = cell.astype(np.int64)
    total = np.zeros(len(p))
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                weight = (
                    (w[:, 0] if dx else 1 - w[:, 0])
                    * (w[:, 1] if dy else 1 - w[:, 1])
                    * (w[:, 2] if dz else 1 - w[:, 2])
                )
                total += weight * _hash01(c[:, 0] + dx, c[:, 1] + dy, c[:, 2] + dz, seed)
    return 2.0 * total - 1.0


def fbm(p: np.ndarray, seed: int, octaves: int) -> np.ndarray:
    """Fractal sum of value noise: each octave doubles frequency and halves amplitude."""
    total, amplitude, frequency = np.zeros(len(p)), 0.5, 1.0
    for octave in range(octaves):
        total += amplitude * value_noise(p * frequency, seed + octave)
        amplitude *= 0.5
        frequency *= 2.0
    return total


# --------------------------------------------------------------------------------------
# Scenes

# Cornell Box Data, Cornell Program of Computer Graphics: vertices in millimetres, each
# quad as four corners. The winding is not relied upon: `cornell_box` orients every quad
# itself (see `orient_quad`). The light is lowered 0.5 mm below the ceiling (548.8) so the
# two surfaces never coincide.
CORNELL_LIGHT_Y = 548.8 - 0.5
CORNELL = {
    "floor": [[[552.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 559.2], [549.6, 0.0, 559.2]]],
    "ceiling": [[[556.0, 548.8, 0.0], [556.0, 548.8, 559.2], [0.0, 548.8, 559.2], [0.0, 548.8, 0.0]]],
    "back_wall": [[[549.6, 0.0, 559.2], [0.0, 0.0, 559.2], [0.0, 548.8, 559.2], [556.0, 548.8, 559.2]]],
    "right_wall_green": [[[0.0, 0.0, 559.2], [0.0, 0.0, 0.0], [0.0, 548.8, 0.0], [0.0, 548.8, 559.2]]],
    "left_wall_red": [[[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2], [556.0, 548.8, 0.0]]],
    "short_block": [
        [[130.0, 165.0, 65.0], [82.0, 165.0, 225.0], [240.0, 165.0, 272.0], [290.0, 165.0, 114.0]],
        [[290.0, 0.0, 114.0], [290.0, 165.0, 114.0], [240.0, 165.0, 272.0], [240.0, 0.0, 272.0]],
        [[130.0, 0.0, 65.0], [130.0, 165.0, 65.0], [290.0, 165.0, 114.0], [290.0, 0.0, 114.0]],
        [[82.0, 0.0, 225.0], [82.0, 165.0, 225.0], [130.0, 165.0, 65.0], [130.0, 0.0, 65.0]],
        [[240.0, 0.0, 272.0], [240.0, 165.0, 272.0], [82.0, 165.0, 225.0], [82.0, 0.0, 225.0]],
    ],
    "tall_block": [
        [[423.0, 330.0, 247.0], [265.0, 330.0, 296.0], [314.0, 330.0, 456.0], [472.0, 330.0, 406.0]],
        [[423.0, 0.0, 247.0], [423.0, 330.0, 247.0], [472.0, 330.0, 406.0], [472.0, 0.0, 406.0]],
        [[472.0, 0.0, 406.0], [472.0, 330.0, 406.0], [314.0, 330.0, 456.0], [314.0, 0.0, 456.0]],
        [[314.0, 0.0, 456.0], [314.0, 330.0, 456.0], [265.0, 330.0, 296.0], [265.0, 0.0, 296.0]],
        [[265.0, 0.0, 296.0], [265.0, 330.0, 296.0], [423.0, 330.0, 247.0], [423.0, 0.0, 247.0]],
    ],
    "light": [
        [
            [343.0, CORNELL_LIGHT_Y, 227.0],
            [343.0, CORNELL_LIGHT_Y, 332.0],
            [213.0, CORNELL_LIGHT_Y, 332.0],
            [213.0, CORNELL_LIGHT_Y, 227.0],
        ]
    ],
}
CORNELL_ROOM_CENTRE = np.array([278.0, 274.4, 279.6])


def orient_quad(quad: np.ndarray, facing) -> np.ndarray:
    """Returns the quad's corners in the order whose triangles (0,1,2), (0,2,3) are
    counter-clockwise seen from the side `facing` points to (i.e. the cross-product normal
    agrees with `facing`)."""
    newell = np.cross(quad[1] - quad[0], quad[2] - quad[0]) + np.cross(quad[2] - quad[0], quad[3] - quad[0])
    return quad if np.dot(newell, facing) > 0 else quad[::-1]


def flat_triangles(quads: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two triangles per quad, three own vertices per triangle, each with its exact face
    normal: some measured walls are slightly non-planar, so a per-quad normal would tilt."""
    positions, normals = [], []
    for q in quads:
        for tri in (q[[0, 1, 2]], q[[0, 2, 3]]):
            n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
            positions.extend(tri)
            normals.extend([n / np.linalg.norm(n)] * 3)
    positions = np.asarray(positions)
    return positions, np.asarray(normals), np.arange(len(positions))


def cornell_box(out: Path) -> None:
    b = GltfBuilder("bounce scripts/make_scenes.py (Cornell Box Data, Cornell University)")
    white = b.material("white", (0.725, 0.71, 0.68))
    red = b.material("red", (0.63, 0.065, 0.05))
    green = b.material("green", (0.14, 0.45, 0.091))
    radiance = np.array([17.0, 12.0, 4.0])
    light = b.material("light", (0.78, 0.78, 0.78), radiance / radiance.max(), radiance.max())
    material = {"left_wall_red": red, "right_wall_green": green, "light": light}
    for name, quads in CORNELL.items():
        quads = [np.asarray(q) for q in quads]
        oriented = []
        for q in quads:
            if name == "light":
                facing = np.array([0.0, -1.0, 0.0])  # emits downwards into the room
            elif name.endswith("_block"):
                centre = np.mean(np.concatenate(quads), axis=0)
                facing = q.mean(axis=0) - centre  # outwards from the block
            else:
                facing = CORNELL_ROOM_CENTRE - q.mean(axis=0)  # towards the inside
            oriented.append(orient_quad(q, facing))
        positions, normals, indices = flat_triangles(oriented)
        mesh = b.mesh(name, positions * 0.001, normals, indices, material.get(name, white))
        b.node(name, mesh=mesh)
    # Camera from the same data: (278, 273, -800) mm looking down +Z, 35 mm focal length
    # with a 25 mm x 25 mm film, so yfov = 2 atan(12.5 / 35) = 39.3077 degrees.
    camera = b.camera("camera", 2.0 * math.atan(12.5 / 35.0), 1.0, 0.01)
    # 180 degrees about +Y turns the glTF camera's -Z view direction into +Z.
    b.node("camera", camera=camera, translation=(0.278, 0.273, -0.800), rotation=(0.0, 1.0, 0.0, 0.0))
    b.write_gltf(out / "cornell-box.gltf")


def furnace(out: Path) -> None:
    b = GltfBuilder("bounce scripts/make_scenes.py (white furnace)")
    positions, tris = uv_sphere(64, 32)
    # Smooth normals of a unit sphere are the positions themselves.
    mesh = b.mesh("sphere", positions, positions, tris, b.material("white", (1.0, 1.0, 1.0)))
    b.node("sphere", mesh=mesh)
    camera = b.camera("camera", 0.6, 1.0, 0.01)
    b.node("camera", camera=camera, translation=(0.0, 0.0, 4.0))  # looks down -Z at the origin
    b.write_embedded(out / "furnace.gltf")


def blob_field(out: Path) -> None:
    b = GltfBuilder("bounce scripts/make_scenes.py (procedural blob field)")
    ground = b.material("ground", (0.55, 0.5, 0.45))
    palette = [
        b.material("clay", (0.7, 0.35, 0.25)),
        b.material("slate", (0.3, 0.4, 0.6)),
        b.material("ivory", (0.8, 0.78, 0.7)),
    ]
    light = b.material("light", (0.0, 0.0, 0.0), (1.0, 0.9, 0.8), 25.0)

    # Terrain: 320 x 320 quads over 24 m x 24 m, heights from fractal noise (within +-0.8 m).
    positions, tris = grid(320, 24.0)
    xz = positions[:, [0, 2]] * 0.25
    positions[:, 1] = 0.8 * fbm(np.stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]], 1), seed=1, octaves=6)
    b.node("terrain", mesh=b.mesh("terrain", positions, smooth_normals(positions, tris), tris, ground))

    # 30 blobs on a jittered 6 x 5 grid: unit spheres pushed in and out by noise, then
    # scaled, turned and placed by their node so the loader's transforms are exercised.
    base, sphere_tris = uv_sphere(80, 40)
    for k in range(30):
        row, col = divmod(k, 6)
        jitter = _hash01(np.array([k]), np.array([7]), np.array([3]), seed=11)[0]
        jitter2 = _hash01(np.array([k]), np.array([5]), np.array([9]), seed=13)[0]
        radius = 0.45 + 0.35 * _hash01(np.array([k]), np.array([2]), np.array([1]), seed=17)[0]
        x = (col - 2.5) * 2.6 + (jitter - 0.5) * 1.0
        z = (row - 2.0) * 2.6 + (jitter2 - 0.5) * 1.0
        bumps = fbm(base * 1.6 + 10.0 * k, seed=100 + k, octaves=4)
        blob = base * (1.0 + 0.35 * bumps)[:, None]
        ground_y = 0.8 * fbm(np.array([[x * 0.25, 0.0, z * 0.25]]), seed=1, octaves=6)[0]
        angle = 2.0 * math.pi * jitter
        mesh = b.mesh(
            f"blob_{k:02}", blob, smooth_normals(blob, sphere_tris), sphere_tris, palette[(col + row) % 3]
        )
        b.node(
            f"blob_{k:02}",
            mesh=mesh,
            translation=(x, ground_y + 0.8 * radius, z),
            rotation=(0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)),
            scale=(radius, radius, radius),
        )

    # Quad light 4 m x 4 m, 7 m up, front face (counter-clockwise) seen from below.
    quad = np.array([[-2.0, 7.0, -2.0], [2.0, 7.0, -2.0], [2.0, 7.0, 2.0], [-2.0, 7.0, 2.0]])
    quad = orient_quad(quad, (0.0, -1.0, 0.0))
    b.node("light", mesh=b.mesh("light", quad, np.tile([0.0, -1.0, 0.0], (4, 1)), [0, 1, 2, 0, 2, 3], light))

    eye, target = (0.0, 5.5, 15.0), (0.0, 0.0, 0.0)
    camera = b.camera("camera", math.radians(45.0), 16.0 / 9.0, 0.05)
    b.node("camera", camera=camera, translation=eye, rotation=look_at_quaternion(eye, target))
    b.write_glb(out / "blob-field.glb")


def blob_forest(out: Path) -> None:
    b = GltfBuilder("bounce scripts/make_scenes.py (procedural blob forest, instanced)")
    ground = b.material("ground", (0.55, 0.5, 0.45))
    palette = [
        b.material("clay", (0.7, 0.35, 0.25)),
        b.material("slate", (0.3, 0.4, 0.6)),
        b.material("ivory", (0.8, 0.78, 0.7)),
    ]
    size = 48.0
    # Terrain: 128 x 128 quads over 48 m x 48 m, heights from fractal noise (within +-1.2 m).
    positions, tris = grid(128, size)
    height = lambda x, z: 1.2 * fbm(np.stack([x * 0.12, np.zeros(len(x)), z * 0.12], 1), seed=3, octaves=5)
    positions[:, 1] = height(positions[:, 0], positions[:, 2])
    b.node("terrain", mesh=b.mesh("terrain", positions, smooth_normals(positions, tris), tris, ground))

    # Three blob meshes, each placed 400 times on a jittered 40 x 30 grid shared between them.
    base, sphere_tris = uv_sphere(80, 40)
    cells = np.arange(1200)
    row, col = np.divmod(cells, 40)
    jx = _hash01(cells, np.full(1200, 7), np.full(1200, 3), seed=21)
    jz = _hash01(cells, np.full(1200, 5), np.full(1200, 9), seed=23)
    spin = _hash01(cells, np.full(1200, 1), np.full(1200, 4), seed=25)
    grow = _hash01(cells, np.full(1200, 2), np.full(1200, 1), seed=27)
    x = (col - 19.5) * 1.15 + (jx - 0.5) * 0.8
    z = (row - 14.5) * 1.5 + (jz - 0.5) * 0.8
    radius = 0.25 + 0.3 * grow
    y = height(x, z) + 0.8 * radius
    angle = 2.0 * math.pi * spin
    for k in range(3):
        bumps = fbm(base * 1.6 + 10.0 * k, seed=200 + k, octaves=4)
        blob = base * (1.0 + 0.35 * bumps)[:, None]
        mesh = b.mesh(f"blob_{k}", blob, smooth_normals(blob, sphere_tris), sphere_tris, palette[k])
        mine = cells % 3 == k
        n = int(mine.sum())
        translation = np.stack([x[mine], y[mine], z[mine]], 1)
        half = angle[mine] / 2
        rotation = np.stack([np.zeros(n), np.sin(half), np.zeros(n), np.cos(half)], 1)
        scale = np.repeat(radius[mine][:, None], 3, 1) * np.array([1.0, 0.9, 1.1])
        node = b.node(f"blobs_{k}", mesh=mesh)
        b.doc["nodes"][node]["extensions"] = {
            "EXT_mesh_gpu_instancing": {
                "attributes": {
                    "TRANSLATION": b.floats(translation, "VEC3"),
                    "ROTATION": b.floats(rotation, "VEC4"),
                    "SCALE": b.floats(scale, "VEC3"),
                }
            }
        }
    b.extensions.add("EXT_mesh_gpu_instancing")

    # A low sun from the left, behind the camera (KHR_lights_punctual: it shines down its -Z).
    b.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"name": "sun", "type": "directional", "intensity": 3.0, "color": [1.0, 0.95, 0.85]}]}}
    b.extensions.add("KHR_lights_punctual")
    sun = b.node("sun", rotation=look_at_quaternion((0.0, 0.0, 0.0), (-0.5, -0.7, -0.6)))
    b.doc["nodes"][sun]["extensions"] = {"KHR_lights_punctual": {"light": 0}}

    eye, target = (0.0, 6.0, 24.0), (0.0, 0.0, 4.0)
    camera = b.camera("camera", math.radians(45.0), 16.0 / 9.0, 0.05)
    b.node("camera", camera=camera, translation=eye, rotation=look_at_quaternion(eye, target))
    b.write_glb(out / "blob-forest.glb")


def outdoor(out: Path, metal: bool = False, glass: bool = False) -> None:
    b = GltfBuilder("bounce scripts/make_scenes.py (outdoor, lit by an environment map)")
    # The metal variant's large sphere is white GGX metal (F0 = 1) of roughness 0.3; the glass
    # variant's is clear smooth glass, a volume as thick as the sphere's diameter.
    big = {"metal_roughness": 0.3} if metal else {}
    if glass:
        big = {"glass_thickness": 1.0}
    positions, tris = grid(1, 8.0)
    normals = np.tile([0.0, 1.0, 0.0], (len(positions), 1))
    b.node("ground", mesh=b.mesh("ground", positions, normals, tris, b.material("ground", (0.5, 0.5, 0.5))))
    sphere, sphere_tris = uv_sphere(48, 24)
    for name, rgb, radius, centre, extra in [
        ("glass_sphere" if glass else "metal_sphere" if metal else "white_sphere",
         (1.0, 1.0, 1.0) if metal or glass else (0.8, 0.8, 0.8),
         0.5, (-0.6, 0.5, 0.0), big),
        ("clay_sphere", (0.7, 0.3, 0.2), 0.35, (0.6, 0.35, 0.3), {}),
    ]:
        placed = sphere * radius + np.asarray(centre)
        b.node(name, mesh=b.mesh(name, placed, sphere, sphere_tris, b.material(name, rgb, **extra)))
    eye, target = (0.0, 1.0, 3.0), (0.0, 0.4, 0.0)
    camera = b.camera("camera", math.radians(40.0), 1.0, 0.05)
    b.node("camera", camera=camera, translation=eye, rotation=look_at_quaternion(eye, target))
    b.write_embedded(out / ("outdoor-glass.gltf" if glass else "outdoor-metal.gltf" if metal else "outdoor.gltf"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "--out", type=Path, default=REPO / "scenes", help="output directory (default: <repo>/scenes)"
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    cornell_box(args.out)
    furnace(args.out)
    blob_field(args.out)
    blob_forest(args.out)
    outdoor(args.out)
    outdoor(args.out, metal=True)
    outdoor(args.out, glass=True)


if __name__ == "__main__":
    main()
