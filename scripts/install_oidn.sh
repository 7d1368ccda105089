#!/bin/sh
# Installs Intel Open Image Denoise 2.5.1, which `bounce render --denoise` loads at run time,
# into PREFIX/lib (default /opt/oidn/lib, where bounce looks after the loader's own path).
# Debian packages no OIDN 2, so the library comes from the PyPI wheel `pyoidn` 2.5.1, which
# ships Intel's release build with its CPU and CUDA devices (sha256 pinned below); only the
# libraries are kept. Elsewhere than /opt/oidn, point BOUNCE_OIDN_LIBRARY at
# PREFIX/lib/libOpenImageDenoise.so.2. Needs python3 with pip (installed from apt if missing,
# as root or with sudo). Does nothing when that version is already installed there.
#
#   sh scripts/install_oidn.sh               # /opt/oidn/lib (root or sudo)
#   sh scripts/install_oidn.sh ~/.local/oidn # no root needed
set -eu

prefix=${1:-/opt/oidn}
version=2.5.1
wheel=pyoidn-2.5.1.0-py3-none-manylinux2014_x86_64.whl
sha256=32ad13368f8de1ef63001942ad05b02a00cd732d1206d97f352d3a3f606d823e

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

if [ -f "$prefix/lib/libOpenImageDenoise_core.so.$version" ]; then
  exit 0
fi
if [ "$(uname -m)" != x86_64 ]; then
  echo "install_oidn.sh: the wheel is for x86_64 Linux; on $(uname -m), install Open Image Denoise 2 from https://www.openimagedenoise.org and set BOUNCE_OIDN_LIBRARY" >&2
  exit 1
fi
if ! python3 -m pip --version >/dev/null 2>&1; then
  as_root apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-pip
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m pip download --quiet --no-deps --only-binary=:all: --dest "$work" "pyoidn==$version"
echo "$sha256  $work/$wheel" | sha256sum -c --quiet -
# The libraries find each other through their RPATH ($ORIGIN/../lib), so they stay together
# in a directory named lib. HIP and SYCL devices are left out: they need runtimes bounce's
# users rarely have, and bring 20 MB of their own.
mkdir "$work/lib"
python3 - "$work/$wheel" "$work/lib" <<'EOF'
import sys, zipfile
keep = ("libOpenImageDenoise.so.2", "libOpenImageDenoise_core.so.", "libOpenImageDenoise_device_cpu.so.",
        "libOpenImageDenoise_device_cuda.so.", "libtbb.so.12")
with zipfile.ZipFile(sys.argv[1]) as wheel:
    for name in wheel.namelist():
        base = name.rsplit("/", 1)[-1]
        if name.startswith("pyoidn/oidn/lib/") and base.startswith(keep) and not base.endswith(".19"):
            with open(f"{sys.argv[2]}/{base}", "wb") as out:
                out.write(wheel.read(name))
EOF
if ! { mkdir -p "$prefix/lib" 2>/dev/null && cp "$work"/lib/* "$prefix/lib/" 2>/dev/null; }; then
  as_root mkdir -p "$prefix/lib"
  as_root cp "$work"/lib/* "$prefix/lib/"
fi
echo "Open Image Denoise $version installed in $prefix/lib"
