"""addon/cluster.py on a real Dask scheduler and two single-slot workers on 127.0.0.1 (random
ports, stopped at the end): the samples plus a corrupt file; one worker is SIGKILLed while it
runs a Blender. Every good input is processed once and whole, the corrupt one is reported, the
exit status is the local batch's (1: one failed), the summary is consistent (worker and wait
per file), nothing temporary is left; --resume then redoes none of the good inputs. Run by
tests/blender/run.sh like the others (this process only starts the others: system Python)."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

PY = "/usr/bin/python3"
FAST = ["--max-level", "0", "--resolution", "256", "--no-refine"]
procs = []


def start(cmd, **kw):
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         **kw)
    procs.append(p)
    return p


def children(pid):
    try:
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    except OSError:
        return []
    return [int(x) for x in out.split()]


def is_blender(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"blender" in f.read().split(b"\0")[0]
    except OSError:
        return False


def stop_all():
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


tmp = tempfile.mkdtemp(prefix="facekeep-cluster-")
try:
    sched_file = os.path.join(tmp, "scheduler.json")
    start(["dask-scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", sched_file])
    for _ in range(100):
        if os.path.exists(sched_file) and os.path.getsize(sched_file) > 0:
            break
        time.sleep(0.2)
    address = json.load(open(sched_file))["address"]
    workers = [start(["dask-worker", "--scheduler-file", sched_file, "--nthreads", "1", "--nworkers", "1",
                      "--resources", "blender=1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"])
               for _ in range(2)]
    corrupt = os.path.join(tmp, "corrupt.obj")
    with open(corrupt, "w") as f:
        f.write("this is no OBJ file\nv 1 2\nf 7 8 9\n")
    samples = [os.path.join(fkt.SAMPLES, n + ".blend") for n in ("victim", "mrfixit", "makehuman")]
    out = os.path.join(tmp, "out")
    cmd = [PY, os.path.join(fkt.ROOT, "addon", "cluster.py"), "detect"] + samples + [corrupt, "--output-dir", out,
                                                                                  "--scheduler", address] + FAST
    t0 = time.time()
    run = start(cmd)
    killed = None
    while run.poll() is None and killed is None and time.time() - t0 < 600:
        for w in workers:
            if any(is_blender(c) for c in children(w.pid)):
                os.kill(w.pid, signal.SIGKILL)
                killed = w
                break
        time.sleep(0.2)
    err = run.communicate(timeout=900)[1]
    print(err[-3000:])
    fkt.check(killed is not None, "a worker was killed while it ran a Blender")
    fkt.check(run.returncode == 1, f"exit status 1 (the corrupt file failed), got {run.returncode}")
    summary = json.load(open(os.path.join(out, "summary.json")))
    by_name = {e["name"]: e for e in summary["results"]}
    fkt.check(sorted(by_name) == ["corrupt", "makehuman", "mrfixit", "victim"] and summary["inputs"] == 4,
              f"one entry per input: {sorted(by_name)}")
    fkt.check(summary["counts"] == {"ok": 2, "no_face": 1, "error": 1, "interrupted": 0}, f"counts {summary['counts']}")
    fkt.check(by_name["corrupt"]["status"] == "error" and by_name["corrupt"]["message"], "the corrupt file is reported")
    for name in ("victim", "mrfixit", "makehuman"):
        e = by_name[name]
        fkt.check(e["worker"] and e["waited_seconds"] is not None, f"{name}: worker and wait recorded: {e}")
        blend = os.path.join(out, name + ".blend")
        with open(blend, "rb") as f:
            head = f.read(7)
        # plain, zstd (Blender 3.x compress) or gzip: the header of a .blend Blender finished writing
        fkt.check(head == b"BLENDER" or head[:4] == b"\x28\xb5\x2f\xfd" or head[:2] == b"\x1f\x8b",
                  f"{name}.blend is a whole .blend file ({head!r})")
        rep = json.load(open(os.path.join(out, name + ".report.json")))
        fkt.check(rep["run_id"] == summary["run_id"] and rep["status"] == e["status"], f"{name}: report of this run")
    left = [f for f in os.listdir(out) if ".fk-part" in f or f.endswith("@")]
    fkt.check(not left, f"no temporary files left: {left}")
    stamps = {n: os.path.getmtime(os.path.join(out, n + ".blend")) for n in ("victim", "mrfixit", "makehuman")}

    again = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=900)
    print(again.stderr[-1500:])
    summary2 = json.load(open(os.path.join(out, "summary.json")))
    fkt.check(summary2["skipped"] == 3, f"--resume skipped the 3 done inputs ({summary2['skipped']})")
    fkt.check(all(os.path.getmtime(os.path.join(out, n + ".blend")) == t for n, t in stamps.items()),
              "--resume rewrote none of the done outputs")
    fkt.check(again.returncode == 1, f"--resume: the corrupt file still fails (exit {again.returncode})")

    # Ctrl-C on the client while a Blender runs: the rest is cancelled, only whole files stay
    out2 = os.path.join(tmp, "out2")
    cmd2 = [a if a != out else out2 for a in cmd]
    run2 = start(cmd2)
    t0 = time.time()
    seen = False
    while run2.poll() is None and not seen and time.time() - t0 < 300:
        seen = any(is_blender(c) for w in workers if w.poll() is None for c in children(w.pid))
        time.sleep(0.2)
    os.kill(run2.pid, signal.SIGINT)
    err2 = run2.communicate(timeout=120)[1]
    print(err2[-1500:])
    fkt.check(seen and run2.returncode == 1, f"Ctrl-C: exit {run2.returncode} (a Blender was running: {seen})")
    s2 = json.load(open(os.path.join(out2, "summary.json")))
    fkt.check(s2["interrupted"] and s2["counts"]["interrupted"] >= 1, f"Ctrl-C: summary {s2['counts']}")
    left = [f for f in os.listdir(out2) if ".fk-part" in f or f.endswith("@")]
    fkt.check(not left, f"Ctrl-C: no temporary files left: {left}")
    time.sleep(2)
    running = [c for w in workers if w.poll() is None for c in children(w.pid) if is_blender(c)]
    fkt.check(not running, f"Ctrl-C: the tasks' Blenders were stopped ({running})")
finally:
    stop_all()
fkt.done()
