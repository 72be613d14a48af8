#!/usr/bin/env bash
# The add-on zip's native core loads where Debian's OpenCV and Embree are not installed: a
# minimal Debian root (debootstrap minbase + python3 + python3-numpy, nothing else; cached
# in FACEKEEP_BARE_ROOT, default /var/cache/facekeep/bare-SUITE) gets the zip unpacked, then
# `import facekeep._native` and a BlazeFace detection on the fixture image must give the one
# MakeHuman face (the model files travel in the zip too).
#   bash scripts/ci/test-portable.sh [ZIP] [SUITE]    (SUITE: bookworm for cp311, trixie for cp313, sid for cp314)
# Needs root (debootstrap, chroot). Exit status non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/../.."
ZIP=${1:-$(ls -t build/facekeep-addon-*.zip 2>/dev/null | head -1)}
SUITE=${2:-bookworm}
ROOT=${FACEKEEP_BARE_ROOT:-/var/cache/facekeep/bare-$SUITE}
MIRROR=${FACEKEEP_DEBIAN_MIRROR:-http://deb.debian.org/debian}
PACKAGES="python3 python3-numpy"
[ -f "$ZIP" ] || { echo "test-portable: no add-on zip (build first)" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || { echo "test-portable: needs root" >&2; exit 1; }

if [ ! -f "$ROOT/.facekeep-packages" ] || [ "$(cat "$ROOT/.facekeep-packages")" != "$PACKAGES" ]; then
  echo "== bare $SUITE root: building $ROOT"
  rm -rf --one-file-system "$ROOT.new"
  debootstrap --variant=minbase "$SUITE" "$ROOT.new" "$MIRROR" >/dev/null || { echo "debootstrap failed" >&2; exit 1; }
  cp /etc/resolv.conf "$ROOT.new/etc/resolv.conf"
  # a mirror snapshot of unstable may be older than its Release file's Valid-Until
  echo 'Acquire::Check-Valid-Until "false";' > "$ROOT.new/etc/apt/apt.conf.d/99facekeep"
  chroot "$ROOT.new" /bin/sh -c "apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
      --no-install-recommends $PACKAGES >/dev/null && apt-get clean" || { echo "apt-get failed" >&2; exit 1; }
  echo "$PACKAGES" > "$ROOT.new/.facekeep-packages"
  rm -rf --one-file-system "$ROOT"
  mv "$ROOT.new" "$ROOT"
fi

if chroot "$ROOT" /bin/sh -c 'ls /usr/lib/x86_64-linux-gnu /usr/lib 2>/dev/null | grep -Ei "opencv|embree|libtbb"'; then
  echo "test-portable: the bare root holds OpenCV/Embree/TBB libraries; it proves nothing" >&2
  exit 1
fi
rm -rf "$ROOT/opt/facekeep" && mkdir -p "$ROOT/opt/facekeep"
python3 -m zipfile -e "$ZIP" "$ROOT/opt/facekeep"
cp tests/fixtures/makehuman_face_512.bmp "$ROOT/opt/facekeep/"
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
