"""core/cluster.py without Blender or a scheduler: what the tasks get, what --resume skips,
the progress line, the task's failure and stop paths (with a fake Blender)."""
import json
import os
import stat
import time

import importlib.util

import pytest

from facekeep.core import batch, cluster, files

# the task lives in addon/cluster.py (the client's __main__, sent to workers by value)
_spec = importlib.util.spec_from_file_location(
    "facekeep_cluster_main", os.path.join(os.path.dirname(batch.__file__), "..", "..", "cluster.py"))
entry = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(entry)


def test_forwarded_options_drop_the_clients_own():
    argv = ["--output-dir", "/o", "--resume", "--scheduler", "tcp://h:1", "--max-level", "0", "--timeout=30",
            "--export", "glb", "--shard", "0/2", "--no-refine", "--blender", "/b"]
    assert cluster.forwarded_options(argv) == ["--max-level", "0", "--export", "glb", "--no-refine"]


def test_task_command():
    t = cluster.Task("/in/a.blend", "a_1", "/out", "RUN", ["blender", "-b"], 60, "stop", 0.0, ["--up", "Z"])
    assert t.argv() == ["blender", "-b", "--", "detect", "/in/a.blend", "--output-dir", "/out", "--join", "RUN",
                        "--name", "a_1", "--up", "Z"]


def _done_item(tmp_path, status="ok", settings=None, age=0.0):
    tmp_path.mkdir(parents=True, exist_ok=True)
    inp = tmp_path / "a.obj"
    inp.write_text("v 0 0 0\n")
    out = files.OutputDir(str(tmp_path / "out"), "R1")
    os.makedirs(out.path, exist_ok=True)
    item = batch.plan([str(inp)], [str(inp)], out, ())[0]
    blend = item.outputs[0]
    with open(blend, "w") as f:
        f.write("BLENDER")
    rep = {"input": str(inp), "name": item.name, "status": status, "settings": settings or {"a": 1},
           "outputs": [blend]}
    with open(item.report, "w") as f:
        json.dump(rep, f)
    if age:
        t = time.time() - age
        os.utime(blend, (t, t))
        os.utime(item.report, (t, t))
    return item, inp


def test_resume_skips_complete_newer_outputs(tmp_path):
    item, inp = _done_item(tmp_path)
    assert cluster.is_done(item, {"a": 1}, [])
    assert not cluster.is_done(item, {"a": 2}, [])  # other settings: redo


def test_resume_redoes_failures_missing_files_and_older_outputs(tmp_path):
    item, inp = _done_item(tmp_path, status="error")
    assert not cluster.is_done(item, {"a": 1}, [])
    item, inp = _done_item(tmp_path / "x")
    os.remove(item.outputs[0])
    assert not cluster.is_done(item, {"a": 1}, [])
    item, inp = _done_item(tmp_path / "y", age=100)  # the input changed after the outputs were made
    assert not cluster.is_done(item, {"a": 1}, [])


def test_progress_line():
    assert cluster.progress_line(0, 10, 5, False) == "0/10 done, 5 s, ETA ?"
    assert cluster.progress_line(5, 10, 50, False) == "5/10 done, 50 s, ETA 0:50"
    assert cluster.progress_line(5, 10, 50, True).startswith("[###############...............] 5/10")


def _fake_blender(tmp_path, body):
    path = tmp_path / "fake-blender"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def test_task_raises_when_blender_fails_without_a_report(tmp_path):
    blender = _fake_blender(tmp_path, "echo 'facekeep: boom' >&2; exit 3")
    t = cluster.Task(str(tmp_path / "a.obj"), "a", str(tmp_path), "RUN", [blender], 30, "stop", time.time())
    with pytest.raises(RuntimeError, match=r"exited \(3\): facekeep: boom"):
        entry.run_task(cluster.task_spec(t))


def test_task_timeout_kills_blender(tmp_path):
    blender = _fake_blender(tmp_path, "sleep 30")
    t = cluster.Task(str(tmp_path / "a.obj"), "a", str(tmp_path), "RUN", [blender], 1.0, "stop", time.time())
    t0 = time.time()
    with pytest.raises(RuntimeError, match="timed out"):
        entry.run_task(cluster.task_spec(t))
    assert time.time() - t0 < 10


def test_task_returns_the_report_of_its_run(tmp_path):
    rep = {"name": "a", "status": "ok", "run_id": "RUN", "input": "x"}
    script = f"cat > {tmp_path}/a.report.json <<'E'\n{json.dumps(rep)}\nE"
    t = cluster.Task(str(tmp_path / "a.obj"), "a", str(tmp_path), "RUN", [_fake_blender(tmp_path, script)], 30,
                     "stop", time.time() - 2)
    got = entry.run_task(cluster.task_spec(t))
    assert got["status"] == "ok" and got["waited_seconds"] >= 2 and "task_seconds" in got
    # a report of another run does not count
    t.run_id = "OTHER"
    with pytest.raises(RuntimeError):
        entry.run_task(cluster.task_spec(t))


def test_a_file_that_crashes_blender_twice_is_an_error(tmp_path):
    """The whole client on a LocalCluster with a fake Blender that segfaults: the task is
    retried once (two runs), then the input is `error` with the reason, exit status 1."""
    import subprocess
    import sys
    pytest.importorskip("distributed")
    count = tmp_path / "runs"
    blender = _fake_blender(tmp_path, f"echo x >> {count}; kill -SEGV $$")
    inp = tmp_path / "a.obj"
    inp.write_text("v 0 0 0\n")
    out = tmp_path / "out"
    cli = os.path.join(os.path.dirname(batch.__file__), "..", "..", "cluster.py")
    p = subprocess.run([sys.executable, cli, "detect", str(inp), "--output-dir", str(out), "--blender", blender],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stderr
    summary = json.load(open(out / "summary.json"))
    (entry,) = summary["results"]
    assert entry["status"] == "error" and "failed twice" in entry["message"] and "-11" in entry["message"]
    assert count.read_text().count("x") == 2
    assert json.load(open(out / "a.report.json"))["status"] == "error"
