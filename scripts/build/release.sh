#!/usr/bin/env bash
# Builds the add-on zip to hand out: one zip with cores for Python 3.11 (Blender 3.4 … 5.0),
# 3.13 (5.1 on, Debian 13's 4.3) and 3.14 (Debian unstable's 5.2), built in the oldest Debian
# root the archive offers (Debian 11: glibc 2.31, GCC 10), so that it loads on any x86_64
# Linux with glibc >= 2.31 (Ubuntu 20.04 on, Debian 11 on, RHEL/Rocky 9). The cores share their
# libraries in libs/ (scripts/build/bundle_libs.py), so nothing beyond glibc, libstdc++ and the
# Python Blender brings is needed.
#   bash scripts/build/release.sh             -> build-release/facekeep-addon-VERSION.zip
# The root (FACEKEEP_RELEASE_ROOT, default /var/cache/facekeep/release-bullseye) is made once
# and cached: Debian 11's compiler, CMake, protobuf and zlib; OpenCV 4.6 and Embree 3.13 built
# there from Debian 12's sources (scripts/build/release_deps.sh says why not Debian 11's own;
# about 20 min on two cores, again only when that script or the sources change). The Pythons'
# headers and pybind11 3.1 come from Debian 12, 13 and unstable's packages
# (scripts/build/fetch_debs.py), since Debian 11 has only Python 3.9. Ends by checking that
# no file of the zip needs a glibc above the floor (scripts/build/check_floor.py).
# Needs root (debootstrap, chroot, mount). Exit status non-zero when anything fails.
set -euo pipefail
cd "$(dirname "$0")/../.."
REPO=$(pwd)
. scripts/build/debian_root.sh
ROOT=${FACEKEEP_RELEASE_ROOT:-/var/cache/facekeep/release-bullseye}
OUT=build-release
FLOOR=2.31
FLOOR_CXX=3.4.28  # Debian 11's libstdc++ (GCC 10); Ubuntu 20.04's is as new, RHEL 9's newer
# ABI tag, the suite whose libpython3.X-dev gives the headers, the Python version
ABIS="311:bookworm:3.11 313:trixie:3.13 314:sid:3.14"
SOURCES="bookworm:source:embree bookworm:source:opencv"
PACKAGES="g++ cmake ninja-build pkg-config libglm-dev libprotobuf-dev protobuf-compiler zlib1g-dev
patchelf python3 binutils"
t0=$(date +%s)
[ "$(id -u)" -eq 0 ] || { echo "release: needs root (debootstrap, chroot, mount)" >&2; exit 1; }

mounted=()
cleanup() {
  for ((i=${#mounted[@]}-1; i>=0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null; done
  mounted=()
}
trap cleanup EXIT
bind() {  # bind SRC DST: mount and remember, so the EXIT trap unmounts it
  mkdir -p "$2" && mount --bind "$1" "$2" && mounted+=("$2")
}
in_root() {  # in_root SCRIPT: runs bash SCRIPT in the root with a clean environment
  chroot "$ROOT" /usr/bin/env -i HOME=/root PATH=/usr/bin:/bin LANG=C.UTF-8 /bin/bash -c "$1"
}

ensure_root "$ROOT" bullseye "$PACKAGES"

# OpenCV and Embree, rebuilt when release_deps.sh or the sources' versions change
mkdir -p "$OUT"
/usr/bin/python3 scripts/build/fetch_debs.py "$OUT/headers" $(for a in $ABIS; do
    IFS=: read -r _ suite ver <<<"$a"; echo "$suite:libpython$ver-dev"; done) sid:pybind11-dev
key="$(sha256sum scripts/build/release_deps.sh | cut -d' ' -f1) $SOURCES"
if [ ! -f "$ROOT/opt/fk/.facekeep-deps" ] || [ "$(cat "$ROOT/opt/fk/.facekeep-deps")" != "$key" ]; then
  echo "== release: building OpenCV and Embree in the root (once; about 20 min on two cores)"
  rm -rf "$ROOT/srcs" && mkdir -p "$ROOT/srcs"
  /usr/bin/python3 scripts/build/fetch_debs.py "$ROOT/srcs" $SOURCES
  cp scripts/build/release_deps.sh "$ROOT/tmp/release_deps.sh"
  t1=$(date +%s)
  mount -t proc proc "$ROOT/proc" && mounted+=("$ROOT/proc")
  in_root "bash /tmp/release_deps.sh" || { echo "release: building OpenCV/Embree failed (logs in $ROOT/tmp)" >&2; exit 1; }
  cleanup
  echo "$key" > "$ROOT/opt/fk/.facekeep-deps"
  cp "$ROOT/srcs/versions.txt" "$ROOT/opt/fk/versions.txt"
  rm -rf "$ROOT/srcs"
  echo "release deps built in $(( $(date +%s) - t1 )) s"
fi

# a copy of the add-on without this machine's cores, which gets the release cores (and the
# command-line entry points beside it, so that the tests run on the copy as on addon/)
bash scripts/build/fetch_models.sh
rm -rf "$OUT/stage" && mkdir -p "$OUT/stage"
tar -C addon -cf - --exclude=__pycache__ --exclude='_native*.so' --exclude='libs_*' facekeep cli.py cluster.py \
  | tar -C "$OUT/stage" -xf -

mount -t proc proc "$ROOT/proc" && mounted+=("$ROOT/proc")
bind "$REPO" "$ROOT/src"
for a in $ABIS; do
  IFS=: read -r abi suite ver <<<"$a"
  inc="/src/$OUT/headers/libpython$ver-dev/usr/include"
  t1=$(date +%s)
  # (LD_LIBRARY_PATH: bundle_libs.py asks ldd where the libraries the core loads are)
  in_root "set -e; cd /src; export LD_LIBRARY_PATH=/opt/fk/lib FACEKEEP_BUNDLE_FOLDER=libs FACEKEEP_SYSTEM_LIBS=libstdc++,libgcc_s
    cmake -S . -B $OUT/cp$abi -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH='/opt/fk;/src/$OUT/headers/pybind11-dev/usr' \
      -DFACEKEEP_BUILD_TESTS=OFF -DFACEKEEP_BUILD_BENCH=OFF -DFACEKEEP_PYTHON=/usr/bin/python3 \
      '-DFACEKEEP_PYTHON_INCLUDE=$inc/python$ver;$inc' -DFACEKEEP_PYTHON_SOABI=cpython-$abi-x86_64-linux-gnu \
      -DFACEKEEP_ADDON_DIR=/src/$OUT/stage/facekeep >/tmp/configure-cp$abi.log
    cmake --build $OUT/cp$abi >/tmp/build-cp$abi.log" \
    || { echo "release: the cp$abi core failed to build:" >&2; tail -n 30 "$ROOT/tmp/build-cp$abi.log" "$ROOT/tmp/configure-cp$abi.log" >&2; exit 1; }
  echo "release: cp$abi core built in $(( $(date +%s) - t1 )) s ($(grep -h '^bundle_libs' "$ROOT/tmp/build-cp$abi.log"))"
done
cleanup

{ echo "built $(date -u +%FT%TZ) from $(git rev-parse --short HEAD 2>/dev/null || echo unknown) in Debian 11"
  echo "headers:"; cat "$OUT/headers/versions.txt"
  echo "libraries built from source:"; cat "$ROOT/opt/fk/versions.txt"; } > "$OUT/stage/facekeep/BUILDINFO.txt"
version=$(sed -n 's/^project(FaceKeep VERSION \([0-9.]*\).*/\1/p' CMakeLists.txt)
zip="$OUT/facekeep-addon-$version.zip"
/usr/bin/python3 scripts/build/make_zip.py "$OUT/stage/facekeep" "$zip"
/usr/bin/python3 scripts/build/check_floor.py "$OUT/stage/facekeep" --glibc "$FLOOR" --glibcxx "$FLOOR_CXX"
echo "release: $zip ($(du -m "$zip" | cut -f1) MB) in $(( $(date +%s) - t0 )) s"
