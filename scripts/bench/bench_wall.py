"""The whole `detect` command per sample, as a user runs it (a benchmark, not a test):

    /usr/bin/python3 scripts/bench/bench_wall.py [--repeat 3] [--blender blender] [--json OUT] [SAMPLE ...] [-- detect options]

Each repetition starts `blender --background ... --python addon/cli.py -- detect SAMPLE.blend
--output-dir TMP` and times it from outside; the report's per-stage seconds split that wall
time into Blender start-up (process start to our script), rendering (renders and their
setup), detection (the detectors), and the rest (file load, scoring, post-processing, saving,
Blender's exit). Prints the medians per sample and the share of wall time outside rendering
and start-up (issue 8's target: <= 15 %).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def one(blender, path, options):
    with tempfile.TemporaryDirectory() as out:
        cmd = [blender, "--background", "--factory-startup", "--disable-autoexec", "--python",
               os.path.join(ROOT, "addon", "cli.py"), "--", "detect", path, "--output-dir", out, *options]
        t = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t
        name = os.path.splitext(os.path.basename(path))[0]
        try:
            with open(os.path.join(out, name + ".report.json")) as f:
                report = json.load(f)
        except OSError:
            raise SystemExit(f"{path}: no report (exit {proc.returncode}): {proc.stderr[-500:]}")
    if "seconds" not in report:  # the file did not load (a sample name that is not in --samples-dir)
        raise SystemExit(f"{path}: {report.get('status')}: {report.get('message')}")
    s = report["seconds"]
    row = {"status": report["status"], "renders": report["renders"], "wall": wall,
           "startup": s.get("blender_startup") or 0.0, "render": s["render"] + s.get("render_setup", 0.0),
           "detect": s["detect"]}
    row["other"] = wall - row["startup"] - row["render"] - row["detect"]
    row["outside"] = (wall - row["startup"] - row["render"]) / wall
    return row


def main(argv):
    options = []
    if "--" in argv:
        argv, options = argv[:argv.index("--")], argv[argv.index("--") + 1:]
    p = argparse.ArgumentParser()
    p.add_argument("samples", nargs="*")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--blender", default="blender")
    p.add_argument("--json", default=None)
    p.add_argument("--samples-dir", default=os.path.join(ROOT, "blend_samples", "cache"))
    args = p.parse_args(argv)
    names = args.samples or sorted(os.path.splitext(n)[0] for n in os.listdir(args.samples_dir)
                                   if n.endswith(".blend"))
    rows = []
    print(f"{'sample':18s} {'status':7s} renders render_s detect_s other_s startup_s wall_s outside")
    for name in names:
        runs = [one(args.blender, os.path.join(args.samples_dir, name + ".blend"), options)
                for _ in range(args.repeat)]
        med = {k: statistics.median(r[k] for r in runs) for k in ("wall", "startup", "render", "detect", "other",
                                                                  "outside")}
        row = dict(sample=name, status=runs[0]["status"], renders=runs[0]["renders"], repeat=args.repeat,
                   walls=[round(r["wall"], 2) for r in runs], **{k: round(v, 3) for k, v in med.items()})
        rows.append(row)
        print(f"{name:18s} {row['status']:7s} {row['renders']:7d} {row['render']:8.2f} {row['detect']:8.2f} "
              f"{row['other']:7.2f} {row['startup']:9.2f} {row['wall']:6.2f} {100 * row['outside']:6.1f} %",
              flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"options": options, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
