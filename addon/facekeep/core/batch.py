"""Batch runs over many files (no bpy): arguments, scheduling of Blender workers, summary.

The command runs in one Blender process (the coordinator) that starts worker
Blender processes (--jobs of them) on chunks of the inputs. A worker writes one
report per input; when a worker dies (Blender itself crashed on a file), the
coordinator marks the input it was on as an error and hands the rest of its
chunk to a new worker, so one bad file never stops the others.
Exit status: 0 every input processed (a model without a face counts as
processed), 1 some input failed, 2 usage error.
"""
import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

from .errors import FaceKeepError
from .settings import PASSES, UP_AXES, Settings

INPUT_EXTENSIONS = (".blend", ".glb", ".gltf", ".fbx", ".obj", ".dae", ".zae", ".stl", ".ply")
EXPORTS = ("weights", "glb", "fbx", "obj")


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _csv(kind, allowed=None):
    def parse(text):
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if allowed and t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"{kind}: expected a comma list of {', '.join(allowed or ['names'])}, "
                                             f"got {text!r}")
        return tuple(items)
    return parse


def _shard(text):
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard takes K/N, got {text!r}") from None
    if n < 1 or not 0 <= k < n:
        raise argparse.ArgumentTypeError(f"--shard K/N needs 0 <= K < N, got {text!r}")
    return k, n


def _ratios(text):
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--ratios takes a comma list of numbers, got {text!r}") from None
    if not values or not all(0 < v <= 1 for v in values):
        raise argparse.ArgumentTypeError(f"--ratios must lie in (0, 1], got {text!r}")
    return values


def add_settings_options(p):
    d = Settings()
    g = p.add_argument_group("detection settings (as in the panel)")
    g.add_argument("--engine", choices=("WORKBENCH", "EEVEE", "CYCLES"), default=d.engine, type=str.upper)
    g.add_argument("--passes", type=_csv("passes", PASSES), default=d.passes, help="comma list of " + ",".join(PASSES))
    g.add_argument("--sampling", choices=("DYNAMIC", "FIXED"), default=d.sampling, type=str.upper)
    g.add_argument("--n-long", type=int, default=d.n_long)
    g.add_argument("--n-lat", type=int, default=d.n_lat)
    g.add_argument("--hit-threshold", type=int, default=d.hit_threshold)
    g.add_argument("--max-level", type=int, default=d.max_level)
    g.add_argument("--resolution", type=int, default=d.resolution)
    g.add_argument("--up", choices=tuple(UP_AXES), default=d.up_axis, type=str.upper)
    g.add_argument("--cascades", type=_csv("cascades"), default=d.cascades,
                   help="comma list of cascade files (relative to --cascade-dir, or absolute)")
    g.add_argument("--cascade-dir", default="")
    g.add_argument("--importance", type=float, default=d.importance)
    g.add_argument("--group-name", default=d.group_name)
    g.add_argument("--no-refine", action="store_true", help="skip the close-up views")


def settings_from(args):
    s = Settings(engine=args.engine, passes=tuple(args.passes), sampling=args.sampling, n_long=args.n_long,
                 n_lat=args.n_lat, hit_threshold=args.hit_threshold, max_level=args.max_level,
                 resolution=args.resolution, up_axis=args.up, cascades=tuple(args.cascades),
                 cascade_dir=args.cascade_dir, importance=args.importance, group_name=args.group_name,
                 refine=not args.no_refine)
    if getattr(args, "decimate", None):
        s.decimate_ratio = args.decimate
    try:
        return s.validate()
    except FaceKeepError as exc:
        raise UsageError(str(exc)) from None


def parser():
    p = _Parser(prog="facekeep", description="FaceKeep batch commands (run inside blender --background)")
    sub = p.add_subparsers(dest="command")
    det = sub.add_parser("detect", help="find the face of every input and write the results")
    det.add_argument("inputs", nargs="+", metavar="INPUT")
    det.add_argument("--output-dir", required=True)
    det.add_argument("--objects", type=_csv("objects"), default=None, help="names of the character objects")
    det.add_argument("--decimate", type=float, default=None, metavar="RATIO", help="add the Decimate modifier")
    det.add_argument("--export", type=_csv("exports", EXPORTS), default=(), help="comma list of " + ",".join(EXPORTS))
    det.add_argument("--jobs", type=int, default=1, help="Blender processes in parallel")
    det.add_argument("--shard", type=_shard, default=None, metavar="K/N", help="process inputs K, K+N, ... (K from 0)")
    det.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    add_settings_options(det)
    ev = sub.add_parser("evaluate", help="decimate samples plainly and with FaceKeep, and measure both")
    ev.add_argument("samples", nargs="+", metavar="SAMPLE", help="sample names from blend_samples/manifest.json")
    ev.add_argument("--output-dir", required=True)
    ev.add_argument("--ratios", type=_ratios, default=(0.5, 0.25, 0.1, 0.05))
    ev.add_argument("--samples-dir", default=None, help="where the built .blend samples are")
    add_settings_options(ev)
    return p


def parse(argv):
    args = parser().parse_args(argv)
    if args.command is None:
        raise UsageError("facekeep: give a command: detect or evaluate")
    args.output_dir = os.path.abspath(args.output_dir)  # Blender's savers refuse relative paths
    if args.command == "detect":
        if args.jobs < 1:
            raise UsageError("--jobs must be >= 1")
        if args.decimate is not None and not 0 < args.decimate <= 1:
            raise UsageError("--decimate RATIO must be in (0, 1]")
        for path in args.inputs:
            if not path.lower().endswith(INPUT_EXTENSIONS):
                raise UsageError(f"{path}: unsupported input type (use {', '.join(INPUT_EXTENSIONS)})")
        args.inputs = [os.path.abspath(p) for p in args.inputs]
    settings_from(args)  # validates
    return args


def output_names(inputs):
    """A file name stem per input; inputs with the same stem get a short hash of their path."""
    stems = [os.path.splitext(os.path.basename(p))[0] for p in inputs]
    out = []
    for path, stem in zip(inputs, stems):
        if stems.count(stem) > 1:
            stem += "_" + hashlib.sha1(os.path.abspath(path).encode()).hexdigest()[:8]
        out.append(stem)
    return out


def write_json_atomic(path, data):
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp_", suffix=".json", dir=d)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2, sort_keys=True)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def report_path(output_dir, name):
    return os.path.join(output_dir, name + ".report.json")


def worker_options(args):
    """The coordinator's options as a worker's command line (without inputs, --jobs, --shard)."""
    out = ["--output-dir", args.output_dir, "--engine", args.engine, "--passes", ",".join(args.passes),
           "--sampling", args.sampling, "--n-long", str(args.n_long), "--n-lat", str(args.n_lat),
           "--hit-threshold", str(args.hit_threshold), "--max-level", str(args.max_level),
           "--resolution", str(args.resolution), "--up", args.up, "--cascades", ",".join(args.cascades),
           "--importance", repr(args.importance), "--group-name", args.group_name]
    if args.cascade_dir:
        out += ["--cascade-dir", args.cascade_dir]
    if args.no_refine:
        out.append("--no-refine")
    if args.objects:
        out += ["--objects", ",".join(args.objects)]
    if args.decimate is not None:
        out += ["--decimate", repr(args.decimate)]
    if args.export:
        out += ["--export", ",".join(args.export)]
    return out


def _worker_cmd(blender, cli, args, inputs):
    return [blender, "--background", "--factory-startup", "--python", cli, "--", "detect", *inputs,
            *worker_options(args), "--worker"]


def coordinate(args, blender, cli, log=None):
    """Run the inputs (after --shard) in up to --jobs worker processes; write summary.json;
    return the exit status."""
    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    t0 = time.time()
    inputs = list(args.inputs)
    if args.shard:
        k, n = args.shard
        inputs = inputs[k::n]
    os.makedirs(args.output_dir, exist_ok=True)
    names = dict(zip(list(args.inputs), output_names(list(args.inputs))))  # stable across shards
    pending = list(inputs)
    jobs = max(1, min(args.jobs, len(pending)))
    chunk = max(1, -(-len(pending) // jobs))
    running = []  # (process, chunk)
    crashed = {}

    def start(batch):
        cmd = _worker_cmd(blender, cli, args, batch)
        env = dict(os.environ, FACEKEEP_BATCH_TOTAL=str(len(inputs)),
                   FACEKEEP_BATCH_NAMES=json.dumps({p: names[p] for p in batch}))
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=None, env=env)
        running.append((proc, batch))

    while pending or running:
        while pending and len(running) < jobs:
            batch, pending[:] = pending[:chunk], pending[chunk:]
            start(batch)
        time.sleep(0.2)
        for proc, batch in list(running):
            if proc.poll() is None:
                continue
            running.remove((proc, batch))
            missing = [p for p in batch if not os.path.exists(report_path(args.output_dir, names[p]))]
            if missing:
                # the worker died on missing[0]: record it, run the rest again
                bad = missing[0]
                crashed[bad] = proc.returncode
                for ext in (".blend", ".weights", ".glb", ".fbx", ".obj"):  # nothing half-made survives
                    stale = os.path.join(args.output_dir, names[bad] + ext)
                    if os.path.exists(stale):
                        os.remove(stale)
                write_json_atomic(report_path(args.output_dir, names[bad]), {
                    "input": os.path.abspath(bad), "name": names[bad], "status": "error",
                    "message": f"Blender exited ({proc.returncode}) while processing this file"})
                log(f"[facekeep] error {bad}: Blender exited ({proc.returncode})")
                pending[:0] = missing[1:]

    entries = []
    for path in inputs:
        rp = report_path(args.output_dir, names[path])
        try:
            with open(rp) as f:
                rep = json.load(f)
        except (OSError, ValueError):
            rep = {"status": "error", "message": "no report was written"}
        entries.append({"input": os.path.abspath(path), "name": names[path], "status": rep.get("status", "error"),
                        "message": rep.get("message", ""), "confidence": rep.get("confidence"),
                        "report": os.path.abspath(rp), "outputs": rep.get("outputs", [])})
    counts = {s: sum(1 for e in entries if e["status"] == s) for s in ("ok", "no_face", "error")}
    summary = {"command": "detect", "inputs": len(inputs), "counts": counts, "seconds": round(time.time() - t0, 2),
               "jobs": jobs, "shard": list(args.shard) if args.shard else None,
               "settings": settings_from(args).to_dict(), "results": entries}
    write_json_atomic(os.path.join(args.output_dir, "summary.json"), summary)
    log(f"[facekeep] {counts['ok']} ok, {counts['no_face']} no face, {counts['error']} failed "
        f"of {len(inputs)} in {summary['seconds']} s; summary: {os.path.join(args.output_dir, 'summary.json')}")
    return 1 if counts["error"] else 0
