#!/usr/bin/env bash
# The main job, end to end on a fresh Debian 12 machine: install what is missing,
# build, build the samples, run `detect` and `evaluate` on the MakeHuman body and
# the MORSE victim, and say where the report is. Output: out/ (or $1).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out}

bash scripts/build/deps.sh
bash scripts/build.sh >/dev/null
bash blend_samples/fetch.sh core
blender --background --factory-startup --python-exit-code 1 --python blend_samples/build_samples.py -- \
  makehuman victim 2>&1 | grep '^samples:'

run() { blender --background --factory-startup --disable-autoexec --python addon/cli.py -- "$@" 2> >(grep '^\[facekeep\]' >&2) >/dev/null; }
echo "== detect (writes the vertex group, a Decimate modifier at 0.1, a .weights file and a glTF LOD)"
run detect blend_samples/cache/makehuman.blend blend_samples/cache/victim.blend \
    --output-dir "$out/detect" --decimate 0.1 --export weights,glb
echo "== evaluate (plain Decimate against FaceKeep at 0.5, 0.25, 0.1, 0.05)"
run evaluate makehuman victim --output-dir "$out/evaluate"
echo
echo "Scenes with the FaceKeep group and modifier: $out/detect/*.blend (summary: $out/detect/summary.json)"
echo "Report: $(cd "$out/evaluate" && pwd)/report.html"
