#!/usr/bin/env bash
# Builds and tests FaceKeep against another Debian's Blender in a root made with debootstrap,
# cached between runs on one machine:
#   bash scripts/ci/test-debian.sh SUITE     SUITE: trixie (Debian 13: Blender 4.3, Python 3.13)
#                                                   or sid (unstable: Blender 5.x, Python 3.14)
# The root (FACEKEEP_ROOT, default /var/cache/facekeep/SUITE) is rebuilt when missing or when
# its package list changed. Needs root (debootstrap, chroot, mount) and Debian's archive.
# The module is built for the suite's Python into build-SUITE/ and addon/facekeep/ (next to the
# host's cpython-311 one; each Python loads only its own). Runs the GoogleTest suite, pytest
# and tests/blender/run.sh inside the root (the samples the host built are shared), then the
# zip's core in a bare root of the suite. Exit status non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/../.."
REPO=$(pwd)
. scripts/build/debian_root.sh
SUITE=${1:-trixie}
NAME=$(basename "$0" .sh)
ROOT=${FACEKEEP_ROOT:-/var/cache/facekeep/$SUITE}
[ "$SUITE" = trixie ] && ROOT=${FACEKEEP_TRIXIE_ROOT:-$ROOT}  # (the old name)
PACKAGES="blender cmake ninja-build g++ pkg-config libopencv-dev opencv-data libembree-dev libglm-dev
pybind11-dev python3-dev python3-numpy python3-pytest python3-distributed libgtest-dev libgmock-dev libegl1 libgl1-mesa-dri xvfb xauth patchelf
nodejs"
case "$SUITE" in
  trixie) LABEL="Debian 13" ;;
  # unstable's Blender 5.x: its bundled extensions add-on imports cattr and requests, which the
  # package does not pull (without them every start prints a traceback)
  sid) LABEL="Debian unstable"; PACKAGES="$PACKAGES python3-cattr python3-requests" ;;
  *) echo "$NAME: SUITE is trixie or sid, got $SUITE" >&2; exit 2 ;;
esac
PACKAGES=$(echo $PACKAGES)  # one line
BUILD=build-$SUITE
t0=$(date +%s)

if [ "$(id -u)" -ne 0 ]; then
  echo "$NAME: needs root (debootstrap, chroot, mount); skipped" >&2
  exit 1
fi

mounted=()
cleanup() {
  for ((i=${#mounted[@]}-1; i>=0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null; done
}
trap cleanup EXIT
bind() {  # bind SRC DST: mount and remember, so the EXIT trap unmounts it
  mkdir -p "$2" && mount --bind "$1" "$2" && mounted+=("$2")
}

ensure_root "$ROOT" "$SUITE" "$PACKAGES" || exit 1

mount -t proc proc "$ROOT/proc" && mounted+=("$ROOT/proc")
bind /dev "$ROOT/dev"
bind /dev/shm "$ROOT/dev/shm"
bind "$REPO" "$ROOT/src"
mkdir -p "$ROOT/tmp" && chmod 1777 "$ROOT/tmp"

echo "== in $LABEL: $(chroot "$ROOT" blender --version 2>/dev/null | head -1), $(chroot "$ROOT" python3 --version)"
# the glTF consumers the host installed (build/consumers, pure JavaScript) run on the root's node
consumers=0
[ -f build/consumers/.packages ] && consumers=1
t1=$(date +%s)
chroot "$ROOT" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 \
    FACEKEEP_BUILD_DIR=$BUILD FACEKEEP_REQUIRE_CONSUMERS=$consumers FACEKEEP_LABEL="$LABEL" /bin/bash -c '
  set -uo pipefail
  cd /src
  status=0
  bash scripts/build.sh >/tmp/build.log 2>&1 || { tail -30 /tmp/build.log; exit 1; }
  echo "built in $(( $(date +%s) - '"$t1"' )) s"
  echo "== native tests (GoogleTest, $FACEKEEP_LABEL)"
  ctest --test-dir "$FACEKEEP_BUILD_DIR" --output-on-failure -j2 | tail -3 || status=1
  echo "== python tests (pytest, $(python3 --version))"
  python3 -m pytest -q tests/python -p no:cacheprovider || status=1
  echo "== blender tests ($(blender --version 2>/dev/null | head -1))"
  bash tests/blender/run.sh || status=1
  exit $status'
status=$?
cleanup
mounted=()
echo "== the zip's core in a bare $LABEL root (no OpenCV, no Embree)"
bash scripts/ci/test-portable.sh "$(ls -t $BUILD/facekeep-addon-*.zip | head -1)" "$SUITE" || status=1
echo "$NAME $SUITE: $(( $(date +%s) - t0 )) s in all, status $status"
exit $status
