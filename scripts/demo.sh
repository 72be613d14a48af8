#!/usr/bin/env bash
# The main job, as far as it exists: installs what is missing, builds, and runs
# the native core on a real render (face detection on the MakeHuman fixture) and
# on a synthetic character (scoring, clean-up, grouping, weights).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh >/dev/null
exec "${FACEKEEP_PYTHON:-/usr/bin/python3}" scripts/demo_native.py
