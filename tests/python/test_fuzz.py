"""Seeded fuzzing of the native module (fuzz_native.py), every case in a child process: no case
may end the process with a signal, hang, or raise anything but ValueError / TypeError /
IndexError. A crashed or hung child is restarted after the case it died on, so one run
lists every bad case. Before the fixes of issue 12, 18 of the 400 cascade edits below
crashed with SIGSEGV and the API suite aborted inside Embree (SIGABRT) or hung."""
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "fuzz_native.py")
CHILD_SECONDS = 240  # a child runs hundreds of cases; one that hangs is caught by this


def run_suite(suite, seed, count):
    outcomes, bad, start = {}, [], 0
    while start < count:
        env = dict(os.environ, FUZZ_START=str(start))
        try:
            p = subprocess.run([sys.executable, SCRIPT, suite, str(seed), str(count)], capture_output=True,
                               text=True, env=env, timeout=CHILD_SECONDS)
            out, code = p.stdout, p.returncode
        except subprocess.TimeoutExpired as exc:
            out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            code = "hang"
        for line in out.splitlines():
            if line.startswith("case "):
                _, n, outcome = line.split(" ", 2)
                outcomes[int(n)] = outcome
        if code == 0:
            break
        started = [int(l.split()[1]) for l in out.splitlines() if l.startswith("start ")]
        if not started:
            pytest.fail(f"the {suite} fuzzer did not start (exit {code}): {p.stderr[-2000:]}")
        case = started[-1]
        bad.append((case, code))
        start = case + 1
    allowed = {"ok", "ValueError", "TypeError", "IndexError"}
    for n, outcome in sorted(outcomes.items()):
        if outcome not in allowed:
            bad.append((n, outcome))
    return outcomes, bad


@pytest.mark.parametrize("suite, count", [("cascades", 400), ("api", 3000)])
def test_native_fuzz(suite, count):
    outcomes, bad = run_suite(suite, 2026, count)
    assert not bad, f"{suite}: cases that crashed, hung or raised something else: {bad[:20]}"
    assert len(outcomes) == count
    # the suite reaches past argument checking: some cases run through to the end
    assert sum(1 for o in outcomes.values() if o == "ok") > count // 20
