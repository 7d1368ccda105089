#!/bin/sh
# Installs what bounce and its tests need on Debian or Ubuntu: the Vulkan loader, the Khronos
# validation layer and lavapipe (Mesa's software Vulkan driver) from Mesa 24 or later, which
# runs bounce's kernel about 3x faster than Mesa 22.3. Debian 12 ships 22.3, so there the
# driver comes from bookworm-backports (25.0.x); Debian 13 and Ubuntu 24.04 ship Mesa >= 24.
# Also g++, for the meshoptimizer decoders (EXT_meshopt_compression) the build compiles.
# Runs as root, or with sudo where that exists. Does nothing when all is already installed.
set -eu

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

mesa_major() {
  dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed 's/^[0-9]*://; s/\..*//'
}

packages="mesa-vulkan-drivers libvulkan1 vulkan-validationlayers g++"
codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
major=$(mesa_major)
if dpkg -s $packages >/dev/null 2>&1 && [ "${major:-0}" -ge 24 ]; then
  exit 0
fi

target=""
if [ "$codename" = bookworm ]; then
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # The backports suite from the mirror the machine already uses for bookworm.
    mirror=$(grep -hs '^URIs:' /etc/apt/sources.list.d/debian.sources | head -n 1 | awk '{print $2}')
    if [ -z "$mirror" ]; then
      mirror=$(grep -hs '^deb .* bookworm main' /etc/apt/sources.list | head -n 1 | awk '{print $2}')
    fi
    if [ -z "$mirror" ]; then
      echo "install_vulkan.sh: no Debian mirror found in /etc/apt to add bookworm-backports from" >&2
      exit 1
    fi
    printf '%s\n' "Types: deb" "URIs: $mirror" "Suites: bookworm-backports" "Components: main" \
      "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg" |
      as_root tee /etc/apt/sources.list.d/bookworm-backports.sources >/dev/null
  fi
  target="-t bookworm-backports"
fi
as_root apt-get update -qq
# shellcheck disable=SC2086 # $target is zero or two words.
as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $target $packages
major=$(mesa_major)
if [ "${major:-0}" -lt 24 ]; then
  echo "warning: lavapipe is from Mesa $major; bounce works there, about 3x slower than on Mesa >= 24" >&2
fi
