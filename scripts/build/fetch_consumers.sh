#!/usr/bin/env bash
# Installs the glTF consumers the LOD-chain test reads FaceKeep's GLBs with into
# build/consumers/node_modules (npm registry): the Khronos glTF Validator and Babylon.js's core
# and loaders (a real glTF client that runs in Node with its NullEngine). Node and npm come
# from Debian's nodejs/npm when missing. Exit 1 when they cannot be had.
set -euo pipefail
cd "$(dirname "$0")/../.."

PACKAGES="gltf-validator@2.0.0-dev.3.10 @babylonjs/core@9.33.1 @babylonjs/loaders@9.33.1"
DEST=build/consumers
if [ -f "$DEST/.packages" ] && [ "$(cat "$DEST/.packages")" = "$PACKAGES" ] && \
   [ -f "$DEST/node_modules/@babylonjs/loaders/package.json" ] && [ -f "$DEST/node_modules/gltf-validator/package.json" ]; then
  echo "consumers: present in $DEST"
  exit 0
fi
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "consumers: installing Debian's nodejs and npm"
  SUDO=()
  [ "$(id -u)" -eq 0 ] || SUDO=(sudo)
  DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -q --no-install-recommends nodejs npm >/dev/null
fi
mkdir -p "$DEST"
rm -f "$DEST/.packages"
# shellcheck disable=SC2086
if ! npm install --prefix "$DEST" --no-audit --no-fund --no-save --no-package-lock --silent $PACKAGES; then
  echo "consumers: npm install $PACKAGES failed (no network to the npm registry?)" >&2
  exit 1
fi
echo "$PACKAGES" > "$DEST/.packages"
echo "consumers: $PACKAGES in $DEST"
