#!/usr/bin/env bash
# The add-on zip's native core loads where Debian's OpenCV and Embree are not installed: a
# minimal Debian root (debootstrap minbase + python3 + python3-numpy, nothing else; cached
# in FACEKEEP_BARE_ROOT, default /var/cache/facekeep/bare-SUITE) gets the zip unpacked, then
# `import facekeep._native` and a BlazeFace detection on the fixture image must give the one
# MakeHuman face (the model files travel in the zip too). In a root whose Python has no core
# in the zip (Debian 11's 3.9: the glibc floor of the release zip, scripts/build/release.sh),
# every bundled library of every core is loaded instead (the cores themselves need Blender's
# Python; check_floor.py checks their symbols).
#   bash scripts/ci/test-portable.sh [ZIP] [SUITE]    (SUITE: bookworm for cp311, trixie for cp313,
#                                                       sid for cp314, bullseye for the libraries)
# Needs root (debootstrap, chroot). Exit status non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/../.."
. scripts/build/debian_root.sh
ZIP=${1:-$(ls -t build/facekeep-addon-*.zip 2>/dev/null | head -1)}
SUITE=${2:-bookworm}
ROOT=${FACEKEEP_BARE_ROOT:-/var/cache/facekeep/bare-$SUITE}
PACKAGES="python3 python3-numpy"
[ -f "$ZIP" ] || { echo "test-portable: no add-on zip (build first)" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || { echo "test-portable: needs root" >&2; exit 1; }

ensure_root "$ROOT" "$SUITE" "$PACKAGES" || exit 1

if chroot "$ROOT" /bin/sh -c 'ls /usr/lib/x86_64-linux-gnu /usr/lib 2>/dev/null | grep -Ei "opencv|embree|libtbb"'; then
  echo "test-portable: the bare root holds OpenCV/Embree/TBB libraries; it proves nothing" >&2
  exit 1
fi
rm -rf "$ROOT/opt/facekeep" && mkdir -p "$ROOT/opt/facekeep"
python3 -m zipfile -e "$ZIP" "$ROOT/opt/facekeep"
cp tests/fixtures/makehuman_face_512.bmp "$ROOT/opt/facekeep/"
if [ "$SUITE" = bullseye ]; then
  chroot "$ROOT" /usr/bin/env -i PATH=/usr/bin:/bin LANG=C.UTF-8 python3 - <<'EOF'
import ctypes, glob, os, platform, sys
cores = sorted(glob.glob("/opt/facekeep/facekeep/_native.*.so"))
assert cores, "no core in the zip"
loaded = False
print(f"glibc {platform.libc_ver()[1]}, python {sys.version.split()[0]}: loading the libraries of {len(cores)} cores")
for folder in sorted(glob.glob("/opt/facekeep/facekeep/libs*/")):  # libs/ (shared), or libs_cpXY/
    libs = sorted(glob.glob(folder + "*.so*"))
    for lib in libs:
        ctypes.CDLL(lib)  # RTLD_NOW: every symbol and every dependency resolved here or it raises
    print(f"  {os.path.basename(folder.rstrip('/'))}/: {len(libs)} libraries loaded")
    loaded = True
assert loaded, "no bundled libraries"
print("portable: OK")
EOF
  exit $?
fi
chroot "$ROOT" /usr/bin/env -i PATH=/usr/bin:/bin LANG=C.UTF-8 python3 - <<'EOF'
import sys
sys.path.insert(0, "/opt/facekeep")
from facekeep import _native as fk
from facekeep.core.images import read_bmp
image = read_bmp("/opt/facekeep/makehuman_face_512.bmp")
det = fk.BlazeFace("/opt/facekeep/facekeep/models/face_detection_back_256x256_barracuda.onnx")
found = det.detect(image)
boxes = found.boxes
print(f"python {sys.version.split()[0]}, facekeep._native {fk.__version__} (api {fk.api}): {len(found)} face(s) {boxes.round(1).tolist()}")
assert len(found) == 1, "one face expected"
x, y, w, h, score = boxes[0]
assert abs(x + w / 2 - 257) < 20 and abs(y + h / 2 - 290) < 25 and score > 0.75, "the face where the fixture has it"
print("portable: OK")
EOF
