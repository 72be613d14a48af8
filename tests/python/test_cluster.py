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


OPTIONS = {"settings": {"a": 1}, "objects": None, "decimate": None, "export": [], "lods": []}


def _done_item(tmp_path, status="ok", options=None):
    tmp_path.mkdir(parents=True, exist_ok=True)
    inp = tmp_path / "a.obj"
    inp.write_text("v 0 0 0\n")
    out = files.OutputDir(str(tmp_path / "out"), "R1")
    os.makedirs(out.path, exist_ok=True)
    item = batch.plan([str(inp)], [str(inp)], out, ())[0]
    blend = item.outputs[0]
    with open(blend, "w") as f:
        f.write("BLENDER")
    rep = {"input": str(inp), "name": item.name, "status": status, "options": options or OPTIONS,
           "outputs": [blend], "input_identity": files.content_identity(str(inp)).to_dict(versioned=False)}
    with open(item.report, "w") as f:
        json.dump(rep, f)
    return item, inp


def test_resume_skips_complete_outputs_of_the_same_input_and_options(tmp_path):
    item, inp = _done_item(tmp_path)
    assert cluster.is_done(item, OPTIONS)
    os.utime(inp)  # touched, same content: still done (the hash decides)
    assert cluster.is_done(item, OPTIONS)


def test_resume_redoes_when_any_output_option_changed(tmp_path):
    """A run after adding --lods, changing --objects, --export, --decimate or a setting is no
    resume of the earlier one."""
    item, inp = _done_item(tmp_path)
    for key, value in (("lods", [0.5, 0.25]), ("objects", ["Body"]), ("export", ["glb"]), ("decimate", 0.5),
                       ("settings", {"a": 2})):
        assert not cluster.is_done(item, dict(OPTIONS, **{key: value})), key


def test_resume_redoes_an_input_replaced_by_an_older_file(tmp_path):
    """`cp -p` or a restore from backup puts other content under the name with an older mtime
    (here also the same size): redone, since inputs are identified by content."""
    item, inp = _done_item(tmp_path)
    old = os.stat(inp)
    inp.write_text("v 1 0 0\n")  # same size, other content
    os.utime(inp, ns=(old.st_atime_ns - 10**12, old.st_mtime_ns - 10**12))
    assert not cluster.is_done(item, OPTIONS)


def test_resume_redoes_failures_and_missing_files(tmp_path):
    item, inp = _done_item(tmp_path, status="error")
    assert not cluster.is_done(item, OPTIONS)
    item, inp = _done_item(tmp_path / "x")
    os.remove(item.outputs[0])
    assert not cluster.is_done(item, OPTIONS)
    item, inp = _done_item(tmp_path / "y")
    rep = json.load(open(item.report))
    del rep["input_identity"]  # a report of an older FaceKeep: no identity, no resume
    json.dump(rep, open(item.report, "w"))
    assert not cluster.is_done(item, OPTIONS)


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


def _task_fails(tmp_path, blender, timeout, match, within):
    """run_task on a fake Blender raises `match`, within `within` seconds."""
    t = cluster.Task(str(tmp_path / "a.obj"), "a", str(tmp_path), "RUN", [blender], timeout, "stop", time.time())
    t0 = time.time()
    with pytest.raises(RuntimeError, match=match):
        entry.run_task(cluster.task_spec(t))
    assert time.time() - t0 < within


def test_task_timeout_kills_blender(tmp_path):
    _task_fails(tmp_path, _fake_blender(tmp_path, "sleep 30"), 1.0, "timed out", 10)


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


# -- the client against failures of the cluster itself (LocalCluster or a scheduler of its own)

CLIENT = os.path.join(os.path.dirname(batch.__file__), "..", "..", "cluster.py")
ADDON = os.path.abspath(os.path.join(os.path.dirname(batch.__file__), "..", ".."))


def _python_blender(tmp_path, body):
    """A fake Blender in Python that writes its report as FaceKeep does (through OutputDir,
    joined to the client's run): argv ... detect INPUT --output-dir DIR --join RUN --name NAME."""
    path = tmp_path / "fake-blender.py"
    path.write_text(f"""#!{__import__('sys').executable}
import json, os, sys, time, signal
sys.path.insert(0, {ADDON!r})
from facekeep.core import files
a = sys.argv
out_dir, run, name = a[a.index("--output-dir") + 1], a[a.index("--join") + 1], a[a.index("--name") + 1]
def report(status="ok"):
    out = files.OutputDir(out_dir, run, joined=True)
    out.write_json(os.path.join(out_dir, name + ".report.json"),
                   {{"input": a[a.index("detect") + 1], "name": name, "status": status, "run_id": run,
                     "outputs": []}})
""" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def _client(tmp_path, blender, *extra, n=1, timeout=120, **kw):
    import subprocess
    import sys
    inputs = []
    for i in range(n):
        inp = tmp_path / f"in{i}.obj"
        inp.write_text(f"v {i} 0 0\n")
        inputs.append(str(inp))
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, CLIENT, "detect", *inputs, "--output-dir", str(out), "--blender", blender,
                          *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    return p, out


def _summary(out):
    return json.load(open(out / "summary.json"))


def test_a_blender_that_writes_megabytes_to_stderr_is_not_blocked(tmp_path):
    """Real files warn about every missing texture: 1 MB on stderr, far more than a pipe holds,
    must neither block the task nor make it time out; its error message keeps the last line."""
    pytest.importorskip("distributed")
    noisy = "sys.stderr.write(('Warning: texture missing ' * 4 + '\\n') * 12000); sys.stderr.flush()\n"
    p, out = _client(tmp_path, _python_blender(tmp_path, noisy + "report()"), "--timeout", "60")
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert _summary(out)["counts"]["ok"] == 1
    (tmp_path / "x").mkdir()
    blender = _python_blender(tmp_path / "x", noisy + "print('facekeep: the last word', file=sys.stderr); sys.exit(3)")
    _task_fails(tmp_path, blender, 60, "exited \\(3\\): facekeep: the last word", 30)


def test_a_hung_worker_is_given_up_and_the_run_ends(tmp_path):
    """The worker process itself stops (SIGSTOP from its Blender here): the client does not wait
    for ever; after the task's timeout and a grace the input is an error naming a stopped or
    hung worker, the summary is written, the exit status is 1, and the client leaves no worker."""
    pytest.importorskip("distributed")
    late = tmp_path / "late"
    hang = (f"os.kill(os.getppid(), signal.SIGSTOP); time.sleep({entry.hang_limit(1) + 8})\ntry:\n    report()\n"
            f"except Exception as exc:\n    open({str(late)!r}, 'w').write(str(exc))")
    p, out = _client(tmp_path, _python_blender(tmp_path, hang), "--timeout", "1")
    t0 = time.time()
    _, err = p.communicate(timeout=120)
    assert p.returncode == 1, err
    (e,) = _summary(out)["results"]
    assert e["status"] == "error" and "stopped or hung" in e["message"], e
    assert time.time() - t0 < entry.hang_limit(1) + 40
    time.sleep(2)  # its Blender died with the worker the client killed (else its report() is refused)
    assert not late.exists() or "closed" in late.read_text()
    assert json.load(open(out / "in0.report.json"))["status"] == "error"


def test_a_lost_scheduler_is_named_and_statuses_stay_true_to_the_folder(tmp_path):
    """The scheduler dies while a task runs: the summary says the scheduler was lost (not 'failed
    twice: <task key>'), and a Blender still running afterwards cannot write an ok report over
    what the summary says: the report on disk agrees with the summary."""
    import subprocess
    import sys
    pytest.importorskip("distributed")
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"], stderr=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL)
    worker = None
    try:
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                   "--nthreads", "1", "--resources", "blender=1", "--no-dashboard",
                                   "--death-timeout", "60"], stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        body = f"os.kill({sched.pid}, signal.SIGKILL); time.sleep(8)\ntry:\n    report()\nexcept Exception as exc:\n" \
               f"    open({str(tmp_path / 'late')!r}, 'w').write(str(exc))"
        time.sleep(3)  # (the worker joins the scheduler)
        p, out = _client(tmp_path, _python_blender(tmp_path, body), "--scheduler", f"tcp://127.0.0.1:{port}",
                         "--timeout", "60")
        _, err = p.communicate(timeout=120)
        assert p.returncode == 1, err
        summary = _summary(out)
        (e,) = summary["results"]
        assert summary["scheduler_lost"] and "failed twice" not in e["message"], e
        # the client names the loss once Dask gives up reconnecting; a task that finished its
        # report before the client closed the run is ok, and the summary says what the folder holds
        assert e["status"] == "ok" if "scheduler was lost" not in e["message"] else e["status"] == "error", e
        for _ in range(40):  # the fake Blender's late report is refused (or it was killed with its worker)
            if (tmp_path / "late").exists() or worker.poll() is not None:
                break
            time.sleep(0.5)
        time.sleep(1)
        assert not (tmp_path / "late").exists() or "closed" in (tmp_path / "late").read_text()
        assert json.load(open(out / "in0.report.json"))["status"] == e["status"]
    finally:
        for proc in (sched, worker):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()


def test_sigterm_is_named_sigterm(tmp_path):
    import signal as sig
    pytest.importorskip("distributed")
    p, out = _client(tmp_path, _python_blender(tmp_path, "time.sleep(30); report()"), "--timeout", "60")
    for _ in range(200):  # until the task runs
        if p.poll() is not None or list(tmp_path.glob("out/.facekeep/run-*")):
            break
        time.sleep(0.1)
    time.sleep(4)
    p.send_signal(sig.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1, err
    s = _summary(out)
    assert s["interrupted"] and s["signal"] == "SIGTERM", s


def test_inputs_waiting_behind_others_on_a_worker_are_not_called_hung(tmp_path):
    """Dask hands a worker more resource-bound tasks than it runs at once; they wait there. A
    task's hang clock starts when it starts (it says so), not when the scheduler assigned it: 12
    inputs of 3 s on two single-slot workers, the last ones waiting longer than the hang limit
    (timeout 4 s: 14.2 s), all end ok."""
    pytest.importorskip("distributed")
    p, out = _client(tmp_path, _python_blender(tmp_path, "time.sleep(3); report()"), "--timeout", "4", n=12)
    _, err = p.communicate(timeout=300)
    s = _summary(out)
    assert p.returncode == 0 and s["counts"]["ok"] == 12, (s["counts"], err[-2000:])
