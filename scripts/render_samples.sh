#!/bin/sh
# Renders, at 1024 samples per pixel, one sample model for each glTF feature added with the
# animation and compression work, into OUT (default target/samples), and prints each
# render's summary line: the figures the release notes quote, and the PNGs they show.
#
#     sh scripts/render_samples.sh [OUT] [path/to/gltf-assets]
#
# - fox-walk.png: the Fox as gltfpack compresses it (EXT_meshopt_compression,
#   KHR_mesh_quantization), skinned and posed mid-walk (--animation, --frame-time);
# - milk-truck.png: CesiumMilkTruck's node animation (its wheels) half a second in;
# - sheen-chair-peacock.png: SheenChair's "Peacock Velvet" (KHR_materials_variants);
# - iridescence-lamp.png: IridescenceLamp's filmed glass (KHR_materials_iridescence);
# - dispersion-test.png: DispersionTest's grid of glass cubes, dispersion 0 to 5 across,
#   index 1 to 2.42 up (KHR_materials_dispersion);
# - fox-draco.png: the Fox as Google's Draco encoder compresses it (KHR_draco_mesh_compression),
#   posed like fox-walk.png;
# - box-textured-etc1s.png, box-textured-uastc.png, box-textured-webp.png: BoxTextured with
#   its texture in KTX2 (KHR_texture_basisu), ETC1S and UASTC, and in lossy WebP
#   (EXT_texture_webp);
# - suzanne-backlit-opaque.png, suzanne-backlit-transmissive.png: Suzanne in plain wax, lit
#   from behind by a point light over a faint grey background, without and with
#   KHR_materials_diffuse_transmission (scripts/backlit_suzanne.py writes both scenes).
set -eu
cd "$(dirname "$0")/.."
out="${1:-target/samples}"
assets="${2:-../shared/gltf-assets}"
mkdir -p "$out"
cargo build --release --quiet
bounce=target/release/bounce
common="--spp 1024 --width 256 --height 192"
$bounce render tests/data/fox-meshopt.glb -o "$out/fox-walk.png" $common \
  --animation Walk --frame-time 0.35 --look-from 260,40,-10 --look-at 0,40,-10
$bounce render "$assets/CesiumMilkTruck/CesiumMilkTruck.glb" -o "$out/milk-truck.png" $common \
  --frame-time 0.5
$bounce render "$assets/SheenChair/SheenChair.gltf" -o "$out/sheen-chair-peacock.png" $common \
  --variant "Peacock Velvet"
$bounce render "$assets/IridescenceLamp/IridescenceLamp.gltf" -o "$out/iridescence-lamp.png" $common
$bounce render "$assets/DispersionTest/DispersionTest.glb" -o "$out/dispersion-test.png" $common \
  --look-from 0,0.02,0.2 --look-at 0,0.02,0 --fov 30
$bounce render tests/data/fox-draco.glb -o "$out/fox-draco.png" $common \
  --animation Walk --frame-time 0.35 --look-from 260,40,-10 --look-at 0,40,-10
for mode in etc1s uastc webp; do
  $bounce render "tests/data/box-textured-$mode.glb" -o "$out/box-textured-$mode.png" $common \
    --look-from 1.2,1.0,1.6 --look-at 0,0,0
done
python3 scripts/backlit_suzanne.py "$assets" "$out/scenes"
for kind in opaque transmissive; do
  $bounce render "$out/scenes/suzanne-backlit-$kind.gltf" -o "$out/suzanne-backlit-$kind.png" \
    $common --background 0.02,0.02,0.025
done
