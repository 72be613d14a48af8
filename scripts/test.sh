#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test: GoogleTest (ctest),
# pytest on the module and core, and the scripts in tests/blender/ inside
# Blender. Exits non-zero when anything fails.
set -uo pipefail
cd "$(dirname "$0")/.."

bash scripts/deps.sh || exit 1
bash scripts/build.sh || exit 1

status=0
echo "== native tests (GoogleTest)"
ctest --test-dir "${FACEKEEP_BUILD_DIR:-build}" --output-on-failure -j2 || status=1

echo "== python tests (pytest, ${FACEKEEP_PYTHON:-/usr/bin/python3})"
"${FACEKEEP_PYTHON:-/usr/bin/python3}" -m pytest -q tests/python || status=1

echo "== blender tests"
bash tests/blender/run.sh || status=1

exit $status
