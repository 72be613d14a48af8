"""Detection on the built samples, measured (a benchmark, not a test):

    blender -b --factory-startup --python scripts/bench/bench_detect.py -- [--set name=value ...] [--json OUT] [SAMPLE ...]

Per sample: status, confidence, precision and recall on the manifest's face box (as the
evaluation defines them), renders, seconds per stage (render, detect, other) and the
landmarks found. Settings are the defaults unless --set changes them (e.g.
--set detector=CNN --set resolution=256). Prints a table; --json writes the rows.
"""
import argparse
import json
import os
import sys
import time

import bpy
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
# (FACEKEEP_ADDON_PARENT: another copy of the add-on, e.g. build-release/stage with the release cores)
sys.path.insert(0, os.environ.get("FACEKEEP_ADDON_PARENT") or os.path.join(ROOT, "addon"))

from facekeep.blender import scene_io, write  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core.report import detection_quality  # noqa: E402
from facekeep.core.settings import from_pairs  # noqa: E402


def parse(argv):
    p = argparse.ArgumentParser()
    p.add_argument("samples", nargs="*", default=None)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--json", default=None)
    p.add_argument("--samples-dir", default=os.path.join(ROOT, "blend_samples", "cache"))
    args = p.parse_args(argv)
    return args, from_pairs(args.set)


def measure(name, entry, path, settings):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    t0 = time.perf_counter()
    job = DetectJob(bpy.context, settings, objects=objects)
    result = job.run(report=lambda m: None)
    wall = time.perf_counter() - t0
    t = result.timings
    row = {"sample": name, "status": result.status, "confidence": result.metrics.confidence,
           "renders": result.metrics.renders, "views": result.metrics.views, "wall": round(wall, 2),
           "render": round(t["render"] + t.get("render_setup", 0.0), 2), "detect": round(t["detect"], 2),
           "landmarks": sorted(result.metrics.landmarks), "face_direction": result.metrics.face_direction,
           "sources": result.metrics.sources_agreeing, "up_axis": result.metrics.up_axis}
    row["other"] = round(wall - row["render"] - row["detect"], 2)
    if entry.get("face_box"):
        pos, nor, _ = scene_io.world_arrays(objects)
        w = np.concatenate([write.group_weights(o, settings.group_name) for o in objects])
        q = detection_quality(pos, nor, w, entry["face_box"])
        row.update(precision=q.precision, recall=q.recall)
    return row


def main(argv):
    args, settings = parse(argv)
    with open(os.path.join(ROOT, "blend_samples", "manifest.json")) as f:
        manifest = {s["name"]: s for s in json.load(f)["samples"]}
    names = args.samples or [n for n in manifest if os.path.exists(os.path.join(args.samples_dir, n + ".blend"))]
    rows = []
    for name in names:
        rows.append(measure(name, manifest[name], os.path.join(args.samples_dir, name + ".blend"), settings))
        r = rows[-1]
        print(f"BENCH {r['sample']:18s} {r['status']:7s} conf {r['confidence']:.2f} "
              f"P {r.get('precision', float('nan')):.3f} R {r.get('recall', float('nan')):.3f} "
              f"renders {r['renders']:3d} wall {r['wall']:6.2f} render {r['render']:6.2f} detect {r['detect']:5.2f} "
              f"other {r['other']:5.2f} landmarks {len(r['landmarks'])} up {r['up_axis']} {r['sources']}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"settings": settings.to_dict(), "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
