#!/bin/sh
# Writes the compressed test models in tests/data/, each made by an encoder bounce shares no
# code with, so the tests check the decoders against the formats, not against themselves:
#
# - fox-meshopt.glb: the Fox sample model (skin, three animations, a texture) as gltfpack
#   compresses it by default, with EXT_meshopt_compression and KHR_mesh_quantization (14-bit
#   positions, 12-bit UVs, 16-bit normalised rotations, animation keys compressed too); -af 0
#   keeps the original key times, so the test can pose both files at the same time and
#   compare.
# - fox-draco.glb: the Fox with KHR_draco_mesh_compression, by glTF-Transform with Google's
#   Draco encoder (draco3dgltf): edgebreaker, 14-bit positions, 10-bit normals, 12-bit UVs and
#   skin weights, joints as integers.
# - box-colours.glb, box-colours-draco.glb: BoxTextured without its texture and with a
#   COLOR_0 of normalised unsigned bytes (scripts/vertex_colour_fixture.mjs), and that file
#   with KHR_draco_mesh_compression by glTF-Transform, which stores the bytes as plain
#   integers.
# - box-textured-etc1s.glb, box-textured-uastc.glb: BoxTextured with its PNG converted to
#   KTX2 (KHR_texture_basisu, required) by Binomial's Basis Universal encoder, in ETC1S
#   (BasisLZ) and in UASTC (Zstandard-supercompressed); see scripts/image_fixture.mjs.
# - box-textured-webp.glb: BoxTextured with its PNG as lossy WebP (EXT_texture_webp, required,
#   quality 80) by Google's libwebp, through sharp; see scripts/image_fixture.mjs.
#
# Needs Node.js and npm (the packages pinned below), the shared glTF assets and, for the KTX2
# files, the `basisu` command-line tool 1.16.4 (github.com/BinomialLLC/basis_universal, tag
# v1_16_4; npm's gltfpack is built without it) on the PATH or in $BASISU:
#
#     sh scripts/make_compressed_fixtures.sh [path/to/gltf-assets]
set -eu
cd "$(dirname "$0")/.."
assets=$(cd "${1:-../shared/gltf-assets}" && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
basisu="${BASISU:-basisu}"
(cd "$scratch" && npm install --silent gltfpack@1.3.0 @gltf-transform/cli@4.5.1 \
    @gltf-transform/core@4.5.1 @gltf-transform/extensions@4.5.1 sharp@0.35.6 >/dev/null)
bin="$scratch/node_modules/.bin"
"$bin/gltfpack" -i "$assets/Fox/Fox.glb" -o tests/data/fox-meshopt.glb -c -af 0
"$bin/gltf-transform" draco "$assets/Fox/Fox.glb" tests/data/fox-draco.glb --method edgebreaker
here=$(pwd)
(cd "$scratch" && node "$here/scripts/vertex_colour_fixture.mjs" \
    "$assets/BoxTextured/BoxTextured.glb" "$here/tests/data/box-colours.glb")
"$bin/gltf-transform" draco tests/data/box-colours.glb tests/data/box-colours-draco.glb \
    --method edgebreaker
for mode in etc1s uastc webp; do
    (cd "$scratch" && node "$here/scripts/image_fixture.mjs" "$assets/BoxTextured/BoxTextured.glb" \
        "$here/tests/data/box-textured-$mode.glb" "$mode" "$basisu")
done
