#!/bin/sh
# Writes tests/data/fox-meshopt.glb: the Fox sample model (skin, three animations, a
# texture) as gltfpack compresses it by default, with EXT_meshopt_compression and
# KHR_mesh_quantization (14-bit positions, 12-bit UVs, 16-bit normalised rotations,
# animation keys compressed too); -af 0 keeps the original key times, so the test can pose
# both files at the same time and compare. An encoder bounce does not share code with, so
# the test checks the decoder against the format, not against itself.
#
# Needs Node.js and npm (gltfpack's npm package, pinned below) and the shared glTF assets:
#
#     sh scripts/make_meshopt_fixture.sh [path/to/gltf-assets]
set -eu
cd "$(dirname "$0")/.."
assets="${1:-../shared/gltf-assets}"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
(cd "$scratch" && npm install --silent gltfpack@1.3.0 >/dev/null)
"$scratch/node_modules/.bin/gltfpack" -i "$assets/Fox/Fox.glb" -o tests/data/fox-meshopt.glb -c -af 0
