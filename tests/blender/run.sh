#!/usr/bin/env bash
# Runs every tests/blender/test_*.py in its own `blender --background`, then
# ui_modal.py in a real window under Xvfb (when xvfb-run exists), and prints one
# closing line "blender: N passed, N failed".
set -u
cd "$(dirname "$0")/../.."
passed=0
failed=0
log_dir=${FACEKEEP_TEST_LOGS:-$(mktemp -d)}

run_one() {  # run_one NAME COMMAND...: run, count, show the log's tail on failure
  local name=$1
  shift
  if "$@" >"$log_dir/$name.log" 2>&1; then
    echo "PASSED $name"
    passed=$((passed + 1))
  else
    echo "FAILED $name (log follows)"
    tail -n 40 "$log_dir/$name.log"
    failed=$((failed + 1))
  fi
}

for t in tests/blender/test_*.py; do
  run_one "$(basename "$t" .py)" timeout 1200 blender --background --factory-startup --python-exit-code 1 --python "$t"
done
# the artist's path in a real window, where an X server can be had
if command -v xvfb-run >/dev/null; then
  run_one ui_modal timeout 600 xvfb-run -a -s "-screen 0 1600x1000x24" blender --factory-startup \
    --enable-event-simulate --python tests/blender/ui_modal.py
else
  echo "SKIPPED ui_modal (no xvfb-run)"
fi
echo "blender: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
