#!/usr/bin/env bash
# The zip that is handed out (scripts/build/release.sh: cp311, cp313 and cp314 cores built in
# Debian 11) is tested as a user would get it:
# - no file of it needs a glibc above 2.31 (release.sh ends with check_floor.py);
# - every bundled library loads in a bare Debian 11 root (glibc 2.31, Python 3.9: the cores
#   need Blender's Python, so they are checked by their symbols only);
# - each core imports and finds the fixture face in a bare root of its own Python (Debian 12's
#   3.11, 13's 3.13, unstable's 3.14), with no OpenCV or Embree installed;
# - pytest on the host runs against the release cp311 core instead of this machine's build, and
#   the host's Blender installs the zip and detects the samples with that core.
#   bash scripts/ci/test-release.sh       Needs root. Exit status non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/../.."
t0=$(date +%s)
bash scripts/build/release.sh || exit 1
ZIP=$(ls -t build-release/facekeep-addon-*.zip | head -1)
status=0
for suite in bullseye bookworm trixie sid; do
  echo "== the release zip in a bare $suite root"
  bash scripts/ci/test-portable.sh "$ZIP" "$suite" || status=1
done
echo "== python tests on the release cp311 core"
FACEKEEP_ADDON_PARENT=build-release/stage "${FACEKEEP_PYTHON:-/usr/bin/python3}" -m pytest -q tests/python \
  -p no:cacheprovider || status=1
echo "== the release zip installed in this machine's Blender, and the samples detected with its core"
for t in test_addon_zip test_detect_samples; do
  if FACEKEEP_BUILD_DIR=build-release FACEKEEP_ADDON_PARENT="$(pwd)/build-release/stage" timeout 1200 \
       blender --background --factory-startup --python-exit-code 1 --python "tests/blender/$t.py" > "/tmp/release-$t.log" 2>&1; then
    echo "PASSED $t"
  else
    echo "FAILED $t (log follows)"; tail -n 30 "/tmp/release-$t.log"; status=1
  fi
done
echo "test-release: $(( $(date +%s) - t0 )) s in all, status $status"
exit $status
