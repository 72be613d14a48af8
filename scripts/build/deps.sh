#!/usr/bin/env bash
# Installs the Debian 12 packages FaceKeep builds, tests and runs with (only
# those that are missing). Needs root or sudo when something is missing.
set -euo pipefail

PACKAGES=(
  cmake ninja-build g++ pkg-config
  libopencv-dev opencv-data libembree-dev libglm-dev
  pybind11-dev python3-dev python3-numpy python3-pytest python3-distributed patchelf
  libgtest-dev libgmock-dev libbenchmark-dev libmeshoptimizer-dev
  blender assimp-utils
  xvfb xauth debootstrap
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "deps: installing ${missing[*]}"
if [ "$(id -u)" -eq 0 ]; then
  SUDO=()
elif command -v sudo >/dev/null; then
  SUDO=(sudo)
else
  echo "deps: missing packages and no root/sudo; run as root: apt-get install ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -q
"${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
