"""The LOD simplifier's importance curve swept (a benchmark, not a test):

    blender -b --factory-startup --python scripts/bench/sweep_importance.py -- [--ratios 0.1] \
        [--config NAME=VALUE,NAME=VALUE ...] [--json OUT] SAMPLE ...

Each --config sets constants of facekeep.core.lod (IMPORTANCE_FACTOR, FACE_COST, HEAD_COST,
HEAD_RADIUS, CORE_RADIUS, CORE_FALLOFF; FACE_LEVEL and HEAD_LEVEL follow from the costs)
for one evaluation of every sample (the evaluate command's measures: detection, then plain
Decimate and the simplifier at each ratio), and prints the simplifier's numbers against
plain Decimate at the same triangle count; "default" (no NAME=VALUE) is the shipped curve.
What it is for: choosing a constant on some samples and reporting on others (say which), and
bounds such as "the whole budget on the head" (IMPORTANCE_FACTOR=1e5,FACE_COST=1e5,HEAD_COST=1e5:
every collapse off the head comes first).
"""
import argparse
import json
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from facekeep.blender import evaluate  # noqa: E402
from facekeep.core import lod  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

NAMES = ("IMPORTANCE_FACTOR", "FACE_COST", "HEAD_COST", "HEAD_RADIUS", "CORE_RADIUS", "CORE_FALLOFF")
SHIPPED = {n: getattr(lod, n) for n in NAMES}


def configure(text):
    """'HEAD_COST=300,FACE_COST=61' -> the constants set (the rest shipped); returns the dict."""
    values = dict(SHIPPED)
    for pair in filter(None, (p.strip() for p in (text or "").split(","))):
        name, _, value = pair.partition("=")
        if name not in NAMES:
            raise SystemExit(f"unknown constant {name!r} (one of {', '.join(NAMES)})")
        values[name] = float(value)
    if max(values["FACE_COST"], values["HEAD_COST"]) > 1.0 + values["IMPORTANCE_FACTOR"]:
        raise SystemExit("FACE_COST and HEAD_COST can be at most 1 + IMPORTANCE_FACTOR (importance <= 1)")
    for name, value in values.items():
        setattr(lod, name, value)
    lod.FACE_LEVEL = (lod.FACE_COST - 1.0) / lod.IMPORTANCE_FACTOR
    lod.HEAD_LEVEL = (lod.HEAD_COST - 1.0) / lod.IMPORTANCE_FACTOR
    return values


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("samples", nargs="+")
    p.add_argument("--ratios", default="0.1")
    p.add_argument("--config", action="append", default=None)
    p.add_argument("--json", default=None)
    p.add_argument("--samples-dir", default=os.path.join(ROOT, "blend_samples", "cache"))
    args = p.parse_args(argv)
    ratios = sorted((float(r) for r in args.ratios.split(",")), reverse=True)
    with open(os.path.join(ROOT, "blend_samples", "manifest.json")) as f:
        manifest = {s["name"]: s for s in json.load(f)["samples"]}
    rows = []
    for text in args.config or [""]:
        values = configure(text)
        for name in args.samples:
            sample, _ = evaluate.evaluate_sample(name, manifest[name], os.path.join(args.samples_dir, name + ".blend"),
                                                 Settings(), ratios)
            for q in sample.ratios:
                s, pl, vs = q.simplifier, q.plain, q.simplifier_vs_plain
                row = {"config": text or "default", "constants": values, "sample": name, "ratio": q.ratio,
                       "triangles": s.triangles, "plain_triangles": pl.triangles,
                       "features": vs.features_error, "face": vs.face_error, "face_max": vs.face_max,
                       "body": vs.body_error, "image": vs.image,
                       "image_textured": round(s.face_image_error_textured / pl.face_image_error_textured, 4)
                       if pl.face_image_error_textured else None}
                rows.append(row)
                print(f"SWEEP {row['config']:40s} {name:18s} {q.ratio:5.3f} tris {row['triangles']:6d} "
                      + " ".join(f"{k} {row[k]:.3f}" if row[k] is not None else f"{k} -"
                                 for k in ("features", "face", "face_max", "body", "image", "image_textured")),
                      flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
