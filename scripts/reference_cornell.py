#!/usr/bin/env python3
"""Renders the Mitsuba 3 reference images of the bundled Cornell box.

Run from anywhere (Python 3.11; ``pip install -r scripts/requirements.txt``)::

    python3 scripts/reference_cornell.py                 # full reference + 64 spp image
    python3 scripts/reference_cornell.py --spp 256 --png preview.png --skip-64spp

It reads ``scenes/cornell-box.gltf`` and its buffer itself (JSON with the ``json`` module,
accessors with numpy, node transforms applied) and builds the Mitsuba scene from that data,
so the reference always derives from the bundled file and not from a second copy of the
geometry. Mapping from glTF to Mitsuba:

* every triangle primitive -> a ``mi.Mesh`` with world-space positions, faces and normals;
* its material -> ``diffuse`` with reflectance = baseColorFactor.rgb (the only material
  input bounce uses for this scene);
* an emissive material -> additionally an ``area`` emitter with radiance =
  emissiveFactor * KHR_materials_emissive_strength. Mitsuba's area emitter only emits on the
  side its shading normal points to, so the script checks that the light's vertex normals
  agree with its counter-clockwise (glTF front face) winding, and that it faces down;
* the camera node -> ``perspective`` with fov = yfov in degrees, fov_axis = 'y', and
  ``to_world = look_at(origin, origin + forward, up)`` where forward = R (0, 0, -1) and
  up = R (0, 1, 0) from the node's world matrix (glTF cameras look down -Z, Mitsuba's
  down +Z; look_at builds Mitsuba's frame from the direction, so no axis flip is needed);
* ``path`` integrator with max_depth = 17: bounce's --max-bounces 16 counts scattering
  events, Mitsuba's max_depth counts path segments (1 = only emitters seen directly), so
  16 bounces = 17 segments. Russian roulette keeps Mitsuba's default (rr_depth 5), which
  is unbiased and so does not change the expected image;
* ``hdrfilm`` 64 x 64 with a ``box`` reconstruction filter (each sample lands in the
  pixel it was drawn in, with equal weight), ``independent`` sampler with a fixed seed.

Image orientation: bounce writes pixel (x, y) with y = 0 as the TOP row, +Y up in the
camera pointing to the top of the image and the camera's +X to the right. Mitsuba's
film stores row 0 at the top as well, and its perspective camera maps camera-space +Y to
the top and its look_at "left" axis (= glTF -X) to the left, so the two line up without
a flip. The low-spp preview (``--png``) confirms it: the light is at the top, the red
wall (glTF +X, at x = 0.556 m) on the LEFT and the green wall on the RIGHT.

The full reference is rendered in chunks with distinct seeds (Mitsuba derives each
pixel's random stream from render seed * pixel_count + pixel index, so chunks never share
streams); the spread of the chunks' mean luminances gives the standard error written to
the metadata. Outputs, in ``tests/data/``:

* ``cornell-box-ref.exr`` (float32 RGB) and ``cornell-box-ref.json`` (spp, size,
  max_depth, Mitsuba version, variant, script, mean Rec. 709 luminance and its standard
  error, seeds, render time);
* ``cornell-box-mitsuba-64spp.exr``: the same scene at 64 spp with another seed, for
  comparing bounce's noise with Mitsuba's at equal spp.
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import struct
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "scenes" / "cornell-box.gltf"
DATA = REPO / "tests" / "data"

MAX_DEPTH = 17
SIZE = 64
REFERENCE_SEED = 1
NOISE_SEED = 1_000_003
NOISE_SPP = 64
REC709 = np.array([0.2126, 0.7152, 0.0722])

# glTF accessor enums (specification, "Accessor Data Types").
COMPONENT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
TRIANGLES = 4


class GltfError(Exception):
    pass


# --------------------------------------------------------------------------------------
# A minimal glTF 2.0 reader: only what this scene needs, with clear errors otherwise.


def read_gltf(path: Path) -> tuple[dict, list[bytes]]:
    """Returns the JSON document and its buffers (external files, data URIs, or GLB BIN)."""
    raw = path.read_bytes()
    glb_bin = None
    if raw[:4] == b"glTF":
        # GLB: 12-byte header, then chunks of (length, type, data) (specification, "GLB File
        # Format Specification").
        offset, chunks = 12, {}
        while offset + 8 <= len(raw):
            length, kind = struct.unpack_from("<I4s", raw, offset)
            chunks[kind] = raw[offset + 8 : offset + 8 + length]
            offset += 8 + length
        doc, glb_bin = json.loads(chunks[b"JSON"]), chunks.get(b"BIN\0")
    else:
        doc = json.loads(raw)
    buffers = []
    for i, buffer in enumerate(doc.get("buffers", [])):
        uri = buffer.get("uri")
        if uri is None:
            data = glb_bin
        elif uri.startswith("data:"):
            data = base64.b64decode(uri.split(",", 1)[1])
        else:
            data = (path.parent / uri).read_bytes()
        if data is None or len(data) < buffer["byteLength"]:
            raise GltfError(f"{path}: buffer {i} is missing or shorter than its byteLength")
        buffers.append(data)
    return doc, buffers


def accessor(doc: dict, buffers: list[bytes], index: int) -> np.ndarray:
    """Accessor data as an (count, components) array (or (count,) for SCALAR)."""
    acc = doc["accessors"][index]
    if "sparse" in acc or "bufferView" not in acc:
        raise GltfError(f"accessor {index}: sparse or view-less accessors are not supported")
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = np.dtype(COMPONENT_DTYPES[acc["componentType"]])
    components = TYPE_SIZES[acc["type"]]
    element = dtype.itemsize * components
    stride = view.get("byteStride", element)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    data = buffers[view["buffer"]]
    count = acc["count"]
    rows = np.ndarray(
        shape=(count, components), dtype=dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize)
    )
    rows = np.array(rows)  # copy out of the strided view
    return rows[:, 0] if components == 1 else rows


def local_matrix(node: dict) -> np.ndarray:
    """Node's local transform: ``matrix`` (column-major) or T * R * S (specification, "Transformations")."""
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = rotation * np.array(node.get("scale", [1.0, 1.0, 1.0]))[None, :]
    m[:3, 3] = node.get("translation", [0.0, 0.0, 0.0])
    return m


def world_nodes(doc: dict):
    """Yields (node index, node, world matrix) for every node reachable from the scene."""
    scene = doc["scenes"][doc.get("scene", 0)]
    stack = [(i, np.eye(4)) for i in reversed(scene["nodes"])]
    seen = set()
    while stack:
        index, parent = stack.pop()
        if index in seen:
            raise GltfError(f"node {index} is reached twice (the node graph must be a forest)")
        seen.add(index)
        node = doc["nodes"][index]
        world = parent @ local_matrix(node)
        yield index, node, world
        stack.extend((c, world) for c in reversed(node.get("children", [])))


def scene_from_gltf(path: Path) -> tuple[list[dict], dict]:
    """World-space triangle meshes with their materials, and the (first) camera."""
    doc, buffers = read_gltf(path)
    meshes, camera = [], None
    for _, node, world in world_nodes(doc):
        if "camera" in node and camera is None:
            cam = doc["cameras"][node["camera"]]
            if cam["type"] != "perspective":
                raise GltfError(f"{path}: camera {node['camera']} is not perspective")
            rot = world[:3, :3]
            camera = {
                "name": node.get("name", "camera"),
                "origin": world[:3, 3],
                "forward": rot @ np.array([0.0, 0.0, -1.0]),
                "up": rot @ np.array([0.0, 1.0, 0.0]),
                "yfov": cam["perspective"]["yfov"],
                "aspect": cam["perspective"].get("aspectRatio"),
                "znear": cam["perspective"]["znear"],
            }
        if "mesh" not in node:
            continue
        mesh = doc["meshes"][node["mesh"]]
        linear = world[:3, :3]
        normal_matrix = np.linalg.inv(linear).T
        # A mirroring transform (negative determinant) turns counter-clockwise into clockwise
        # (specification, "Transformations"), so the face order is reversed to keep the front face.
        mirrored = np.linalg.det(linear) < 0
        for p, prim in enumerate(mesh["primitives"]):
            if prim.get("mode", TRIANGLES) != TRIANGLES:
                raise GltfError(f"{path}: mesh {mesh.get('name')} primitive {p} is not a triangle list")
            positions = accessor(doc, buffers, prim["attributes"]["POSITION"]).astype(np.float64)
            normals = accessor(doc, buffers, prim["attributes"]["NORMAL"]).astype(np.float64)
            if "indices" in prim:
                faces = accessor(doc, buffers, prim["indices"]).astype(np.int64).reshape(-1, 3)
            else:
                faces = np.arange(len(positions)).reshape(-1, 3)
            if mirrored:
                faces = faces[:, ::-1]
            positions = positions @ linear.T + world[:3, 3]
            normals = normals @ normal_matrix.T
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            material = doc["materials"][prim["material"]]
            pbr = material.get("pbrMetallicRoughness", {})
            extensions = material.get("extensions", {})
            strength = extensions.get("KHR_materials_emissive_strength", {})
            emission = np.array(material.get("emissiveFactor", [0.0, 0.0, 0.0])) * strength.get(
                "emissiveStrength", 1.0
            )
            meshes.append(
                {
                    "name": f"{mesh.get('name', node['mesh'])}_{p}",
                    "positions": positions,
                    "normals": normals,
                    "faces": faces,
                    "material": material.get("name", str(prim["material"])),
                    "reflectance": np.array(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])[:3]),
                    # glTF defaults: metallic 1, roughness 1, specular 1.
                    "metallic": pbr.get("metallicFactor", 1.0),
                    "roughness": pbr.get("roughnessFactor", 1.0),
                    "specular": extensions.get("KHR_materials_specular", {}).get("specularFactor", 1.0),
                    "transmission": extensions.get("KHR_materials_transmission", {}).get(
                        "transmissionFactor", 0.0
                    ),
                    "ior": extensions.get("KHR_materials_ior", {}).get("ior", 1.5),
                    # KHR_materials_volume: thickness 0 (or no volume) is thin-walled.
                    "thickness": extensions.get("KHR_materials_volume", {}).get("thicknessFactor", 0.0),
                    "attenuated": "attenuationDistance" in extensions.get("KHR_materials_volume", {})
                    or "attenuationColor" in extensions.get("KHR_materials_volume", {}),
                    "emission": emission,
                }
            )
    if camera is None:
        raise GltfError(f"{path}: no camera node in the scene")
    return meshes, camera


def check_emitter_orientation(mesh: dict) -> np.ndarray:
    """Mitsuba emits on the vertex-normal side; glTF's front face is the CCW side. They must
    agree for every triangle, or Mitsuba's light would shine the wrong way. Returns the
    mean emitting direction."""
    p, f = mesh["positions"], mesh["faces"]
    geometric = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    shading = mesh["normals"][f].sum(axis=1)
    if np.any(np.einsum("ij,ij->i", geometric, shading) <= 0):
        raise GltfError(f"emitter {mesh['name']}: vertex normals disagree with the CCW winding")
    direction = geometric.sum(axis=0)
    return direction / np.linalg.norm(direction)


# --------------------------------------------------------------------------------------
# Mitsuba scene


def mitsuba_bsdf(mesh: dict) -> dict:
    """The Mitsuba BSDF of a glTF material, for the cases that have an exact equivalent:

    * a dielectric without its specular layer (metallicFactor 0, KHR_materials_specular
      specularFactor 0): Lambertian, ``diffuse``;
    * clear smooth glass bounding a volume (metallicFactor 0, roughnessFactor 0, baseColorFactor 1,
      KHR_materials_transmission 1, KHR_materials_volume thickness > 0 without attenuation):
      a single smooth interface with the exact Fresnel equations, ``dielectric`` with
      int_ior = KHR_materials_ior and ext_ior 1;
    * a white metal (metallicFactor 1, baseColorFactor 1): the glTF conductor's Schlick
      Fresnel is then exactly 1, ``roughconductor`` with ``material = 'none'`` (F = 1), GGX
      with alpha = roughness^2 and visible-normal sampling. Mitsuba's masking-shadowing is the
      separable Smith form, the glTF spec's the height-correlated one; they differ by
      Lambda_o * Lambda_i, negligible at the low roughness the references use (0.3).
    """
    rgb = mesh["reflectance"]
    if mesh["metallic"] == 0.0 and mesh["specular"] == 0.0:
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgb.tolist()}}
    if (
        mesh["metallic"] == 0.0
        and mesh["roughness"] == 0.0
        and np.all(rgb == 1.0)
        and mesh["transmission"] == 1.0
        and mesh["thickness"] > 0.0
        and not mesh["attenuated"]
    ):
        return {"type": "dielectric", "int_ior": float(mesh["ior"]), "ext_ior": 1.0}
    if mesh["metallic"] == 1.0 and np.all(rgb == 1.0):
        return {
            "type": "roughconductor",
            "material": "none",
            "distribution": "ggx",
            "alpha": float(mesh["roughness"]) ** 2,
            "sample_visible": True,
        }
    raise GltfError(f"material {mesh['material']}: no exact Mitsuba equivalent for this reference")


def mitsuba_scene(
    mi, meshes: list[dict], camera: dict, seed: int, extra: dict | None = None, size: int = SIZE
):
    """The Mitsuba scene of `meshes` seen by `camera` on a `size` x `size` film; `extra` adds
    objects (e.g. emitters)."""
    objects = {"type": "scene", "integrator": {"type": "path", "max_depth": MAX_DEPTH}}
    objects.update(extra or {})
    for m in meshes:
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(mitsuba_bsdf(m))
        if np.any(m["emission"] > 0):
            direction = check_emitter_orientation(m)
            radiance, towards = m["emission"].tolist(), direction.round(6).tolist()
            print(f"emitter {m['name']}: radiance {radiance}, emits towards {towards}")
            props["emitter"] = mi.load_dict(
                {"type": "area", "radiance": {"type": "rgb", "value": m["emission"].tolist()}}
            )
        shape = mi.Mesh(m["name"], len(m["positions"]), len(m["faces"]), props=props, has_vertex_normals=True)
        params = mi.traverse(shape)
        params["vertex_positions"] = m["positions"].astype(np.float32).ravel()
        params["vertex_normals"] = m["normals"].astype(np.float32).ravel()
        params["faces"] = m["faces"].astype(np.uint32).ravel()
        params.update()
        objects[m["name"]] = shape
    origin, forward, up = camera["origin"], camera["forward"], camera["up"]
    objects["camera"] = {
        "type": "perspective",
        "fov": math.degrees(camera["yfov"]),
        "fov_axis": "y",
        "near_clip": camera["znear"],
        "to_world": mi.ScalarTransform4f().look_at(
            origin=origin.tolist(), target=(origin + forward).tolist(), up=up.tolist()
        ),
        "sampler": {"type": "independent", "sample_count": 1, "seed": seed},
        "film": {
            "type": "hdrfilm",
            "width": size,
            "height": size,
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
    }
    return mi.load_dict(objects)


def render(mi, scene, spp: int, seed: int) -> np.ndarray:
    image = np.array(mi.render(scene, seed=seed, spp=spp), dtype=np.float64)
    if image.shape != (SIZE, SIZE, 3):
        raise RuntimeError(f"unexpected image shape {image.shape}")
    return image


def render_chunks(mi, scene, spp: int, chunks: int, seed: int) -> tuple[np.ndarray, float | None, float]:
    """`spp` samples per pixel as `chunks` renders with seeds seed, seed + 1, ...: the mean
    image, the standard error of its mean luminance (from the chunks' spread) and the time."""
    per_chunk = spp // chunks
    total = np.zeros((SIZE, SIZE, 3))
    chunk_means = []
    start = time.monotonic()
    for k in range(chunks):
        image = render(mi, scene, per_chunk, seed + k)
        total += image
        chunk_means.append(luminance(image))
        print(
            f"chunk {k + 1}/{chunks}: {per_chunk} spp, mean luminance {chunk_means[-1]:.5f}, "
            f"{time.monotonic() - start:.1f} s",
            flush=True,
        )
    stderr = float(np.std(chunk_means, ddof=1) / math.sqrt(chunks)) if chunks > 1 else None
    return total / chunks, stderr, time.monotonic() - start


def write_exr(mi, path: Path, image: np.ndarray) -> None:
    bitmap = mi.Bitmap(image.astype(np.float32), mi.Bitmap.PixelFormat.RGB)
    bitmap.write(str(path))


def write_png(mi, path: Path, image: np.ndarray) -> None:
    bitmap = mi.Bitmap(image.astype(np.float32), mi.Bitmap.PixelFormat.RGB)
    bitmap.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True).write(str(path))


def luminance(image: np.ndarray) -> float:
    return float((image @ REC709).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description="Mitsuba 3 reference of scenes/cornell-box.gltf")
    parser.add_argument("--spp", type=int, default=131072, help="samples per pixel of the reference")
    parser.add_argument(
        "--chunks", type=int, default=32, help="renders (distinct seeds) the spp are split into"
    )
    parser.add_argument("--png", type=Path, help="also write a tone-mapped sRGB PNG of the reference here")
    parser.add_argument("--skip-64spp", action="store_true", help="do not render the 64 spp noise image")
    parser.add_argument(
        "--out", type=Path, default=DATA, help="output directory (default: <repo>/tests/data)"
    )
    args = parser.parse_args()
    if args.spp % args.chunks:
        sys.exit("--spp must be a multiple of --chunks")

    import mitsuba as mi

    variant = "scalar_rgb"
    mi.set_variant(variant)
    meshes, camera = scene_from_gltf(SCENE)
    print(f"{SCENE.name}: {len(meshes)} meshes, {sum(len(m['faces']) for m in meshes)} triangles")
    args.out.mkdir(parents=True, exist_ok=True)

    scene = mitsuba_scene(mi, meshes, camera, REFERENCE_SEED)
    reference, stderr, seconds = render_chunks(mi, scene, args.spp, args.chunks, REFERENCE_SEED)
    mean = luminance(reference)

    write_exr(mi, args.out / "cornell-box-ref.exr", reference)
    if args.png:
        write_png(mi, args.png, reference)
    metadata = {
        "scene": "scenes/cornell-box.gltf",
        "script": "scripts/reference_cornell.py",
        "renderer": "Mitsuba 3",
        "mitsuba_version": mi.__version__,
        "variant": variant,
        "integrator": "path",
        "max_depth": MAX_DEPTH,
        "rr_depth": 5,
        "spp": args.spp,
        "width": SIZE,
        "height": SIZE,
        "rfilter": "box",
        "sampler": "independent",
        "sampler_seed": REFERENCE_SEED,
        "render_seeds": [REFERENCE_SEED + k for k in range(args.chunks)],
        "mean_luminance_rec709": mean,
        "mean_luminance_stderr": stderr,
        "render_seconds": round(seconds, 1),
        "noise_image": {
            "file": "cornell-box-mitsuba-64spp.exr",
            "spp": NOISE_SPP,
            "sampler_seed": NOISE_SEED,
            "render_seed": NOISE_SEED,
        },
    }
    (args.out / "cornell-box-ref.json").write_text(json.dumps(metadata, indent=2) + "\n")
    print(f"reference: {args.spp} spp in {seconds:.1f} s, mean luminance {mean:.6f} +- {stderr}")

    if not args.skip_64spp:
        noisy = render(mi, mitsuba_scene(mi, meshes, camera, NOISE_SEED), NOISE_SPP, NOISE_SEED)
        write_exr(mi, args.out / "cornell-box-mitsuba-64spp.exr", noisy)
        print(f"64 spp (seed {NOISE_SEED}): mean luminance {luminance(noisy):.6f}")


if __name__ == "__main__":
    main()
