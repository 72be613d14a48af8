"""Wall time of the batch on the built samples: the local pool (--jobs N) against a Dask
scheduler with N single-slot workers on this machine (the same total slots), what --resume
saves, and the scheduler's own overhead per task (a round trip of an empty task).

    /usr/bin/python3 scripts/bench/bench_cluster.py [--slots 2] [--repeat 1] [detect options]

Prints one table (seconds); numbers, not a test.
"""
import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SAMPLES = os.path.join(ROOT, "blend_samples", "cache")
BLENDER = [os.environ.get("BLENDER", "blender"), "--background", "--factory-startup", "--disable-autoexec",
           "--python", os.path.join(ROOT, "addon", "cli.py"), "--"]


def timed(cmd):
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return time.perf_counter() - t, p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--slots", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    args, options = ap.parse_known_args()
    inputs = sorted(os.path.join(SAMPLES, f) for f in os.listdir(SAMPLES) if f.endswith(".blend"))
    tmp = tempfile.mkdtemp(prefix="facekeep-bench-")
    procs = []
    sched = os.path.join(tmp, "scheduler.json")
    procs.append(subprocess.Popen(["dask-scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                   "--scheduler-file", sched], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True))
    while not (os.path.exists(sched) and os.path.getsize(sched)):
        time.sleep(0.2)
    address = json.load(open(sched))["address"]
    for _ in range(args.slots):
        procs.append(subprocess.Popen(["dask-worker", "--scheduler-file", sched, "--nthreads", "1", "--nworkers", "1",
                                       "--resources", "blender=1", "--no-dashboard", "--host", "127.0.0.1"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
    rows = {"local": [], "cluster": [], "resume": []}
    try:
        from distributed import Client
        with Client(address) as c:
            while len(c.scheduler_info()["workers"]) < args.slots:
                time.sleep(0.2)
            trips = []
            for _ in range(50):
                t = time.perf_counter()
                c.submit(time.time, pure=False, resources={"blender": 1}).result()
                trips.append(time.perf_counter() - t)
        for r in range(args.repeat):
            out = os.path.join(tmp, f"local{r}")
            rows["local"].append(timed(BLENDER + ["detect"] + inputs + ["--output-dir", out, "--jobs", str(args.slots)]
                                       + options)[0])
            out = os.path.join(tmp, f"cluster{r}")
            cmd = [sys.executable, os.path.join(ROOT, "addon", "cluster.py"), "detect"] + inputs + [
                "--output-dir", out, "--scheduler", address] + options
            rows["cluster"].append(timed(cmd)[0])
            summary = json.load(open(os.path.join(out, "summary.json")))
            rows["resume"].append(timed(cmd + ["--resume"])[0])
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGTERM)
    print(f"{len(inputs)} samples, {args.slots} slots, {args.repeat} run(s), medians in seconds")
    print("| local pool --jobs N | Dask, N single-slot workers | --resume of the Dask run | empty-task round trip |")
    print("|---|---|---|---|")
    print(f"| {statistics.median(rows['local']):.1f} | {statistics.median(rows['cluster']):.1f} | "
          f"{statistics.median(rows['resume']):.1f} | {1000 * statistics.median(trips):.1f} ms |")
    waits = [e.get("waited_seconds") or 0 for e in summary["results"]]
    print("cluster run per input (task s, waited s):",
          ", ".join(f"{e['name']} {e.get('task_seconds')}/{e.get('waited_seconds')}" for e in summary["results"]),
          f"; mean wait {statistics.mean(waits):.1f} s")


if __name__ == "__main__":
    main()
