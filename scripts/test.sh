#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test: GoogleTest (ctest),
# pytest on the module and core, and the scripts in tests/blender/ inside
# Blender. Exits non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/.."

bash scripts/build/deps.sh || exit 1
bash scripts/build.sh || exit 1

status=0
echo "== native tests (GoogleTest)"
ctest --test-dir "${FACEKEEP_BUILD_DIR:-build}" --output-on-failure -j2 || status=1

echo "== python tests (pytest, ${FACEKEEP_PYTHON:-/usr/bin/python3})"
"${FACEKEEP_PYTHON:-/usr/bin/python3}" -m pytest -q tests/python || status=1

echo "== samples (MakeHuman body, MORSE victim, Mr. Fixit, the rigged MORSE human)"
if bash blend_samples/fetch.sh core && blender --background --factory-startup --python-exit-code 1 \
     --python blend_samples/build_samples.py -- makehuman victim mrfixit morse_human >/dev/null 2>&1; then
  echo "samples ready in blend_samples/cache/"
else
  echo "samples could not be built" >&2
  status=1
fi

echo "== glTF consumers (the LOD-chain test reads the GLBs with them)"
if bash scripts/build/fetch_consumers.sh; then
  export FACEKEEP_REQUIRE_CONSUMERS=1
else
  status=1
fi

echo "== blender tests"
bash tests/blender/run.sh || status=1

exit $status
