#!/bin/sh
# Runs a command on lavapipe from Debian 12's own Mesa (22.3), beside a newer Mesa installed
# system-wide: the driver package is downloaded (not installed) and unpacked under
# target/stock-mesa, and the Vulkan loader is pointed at it. bounce must keep working there,
# since it is what a plain Debian 12 has; the suite is run on both before a release:
#
#   scripts/with_stock_mesa.sh cargo test
#   scripts/with_stock_mesa.sh cargo run --release -- devices
#
# Needs Debian 12 (or its apt sources) and the libLLVM that driver links (libllvm15).
set -eu
cd "$(dirname "$0")/.."
version="${STOCK_MESA_VERSION:-22.3.6-1+deb12u2}"
dir="$PWD/target/stock-mesa/$version"
lib="$dir/root/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so"
if [ ! -f "$lib" ]; then
  mkdir -p "$dir"
  (cd "$dir" && apt-get download "mesa-vulkan-drivers=$version" && dpkg-deb -x mesa-vulkan-drivers_*.deb root)
fi
icd="$dir/lvp_icd.json"
printf '{ "file_format_version": "1.0.0", "ICD": { "library_path": "%s", "api_version": "1.3.230" } }\n' "$lib" > "$icd"
VK_DRIVER_FILES="$icd" exec "$@"
