#!/usr/bin/env python3
"""Writes Suzanne (from the glTF sample models) as a wax-like figure lit only from behind,
for the KHR_materials_diffuse_transmission sample render in scripts/render_samples.sh:

    python3 scripts/backlit_suzanne.py ASSETS OUT_DIR

writes OUT_DIR/suzanne-backlit-opaque.gltf and OUT_DIR/suzanne-backlit-transmissive.gltf
(with Suzanne.bin copied beside them). Both have one point light behind the head and a
camera in front; the second adds diffuse transmission (factor 0.7, a warm colour), so light
from behind shows through the thin parts of the head, the ears first. Standard library only.
"""

import json
import shutil
import sys
from pathlib import Path


def scene(source: dict, transmissive: bool) -> dict:
    doc = json.loads(json.dumps(source))
    # A plain, slightly rough white base: the textures would only hide the effect.
    material = {
        "name": "wax",
        "pbrMetallicRoughness": {
            "baseColorFactor": [0.9, 0.85, 0.8, 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 0.5,
        },
    }
    used = ["KHR_lights_punctual"]
    if transmissive:
        material["extensions"] = {
            "KHR_materials_diffuse_transmission": {
                "diffuseTransmissionFactor": 0.7,
                "diffuseTransmissionColorFactor": [1.0, 0.55, 0.3],
            }
        }
        used.append("KHR_materials_diffuse_transmission")
    doc["materials"] = [material]
    for key in ("textures", "images", "samplers"):
        doc.pop(key, None)
    doc["extensionsUsed"] = used
    doc["extensions"] = {
        "KHR_lights_punctual": {
            "lights": [{"type": "point", "color": [1.0, 0.95, 0.9], "intensity": 12.0}]
        }
    }
    doc["cameras"] = [
        {"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 4 / 3, "znear": 0.1}}
    ]
    doc["nodes"] = [
        {"mesh": 0, "name": "Suzanne"},
        {"name": "light behind", "translation": [0.0, 0.3, -1.6],
         "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "camera", "camera": 0, "translation": [0.0, 0.1, 4.2]},
    ]
    doc["scenes"] = [{"nodes": [0, 1, 2]}]
    doc["scene"] = 0
    return doc


def main() -> None:
    assets, out = Path(sys.argv[1]), Path(sys.argv[2])
    suzanne = assets / "Suzanne"
    source = json.loads((suzanne / "Suzanne.gltf").read_text())
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(suzanne / "Suzanne.bin", out / "Suzanne.bin")
    for name, transmissive in (("opaque", False), ("transmissive", True)):
        path = out / f"suzanne-backlit-{name}.gltf"
        path.write_text(json.dumps(scene(source, transmissive), indent=1))


if __name__ == "__main__":
    main()
