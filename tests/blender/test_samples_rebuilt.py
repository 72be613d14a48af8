"""The samples build and detect the same in every Blender CI runs.

The shared samples (blend_samples/cache/, built by the host's Blender 3.4) are what every other
test opens. In the Blender that built them this test detects on each and writes the numbers to
blend_samples/cache/detections.json. In any other Blender it builds the core samples itself
(blend_samples/build_samples.py into a temporary folder), checks that they are the shared ones
(blend_samples/compare_samples.py: geometry, normals, UVs, materials) and that detection on
them gives the reference's status, and its confidence, precision and recall within 0.05, 0.03
and 0.03 (rendering differs a little between Blender versions: on 5.2 the victim and MakeHuman
moved by at most 0.011 when this was written)."""
import json
import os
import subprocess
import sys
import tempfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

sys.path.insert(0, os.path.join(fkt.ROOT, "blend_samples"))
import compare_samples  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

NAMES = ("makehuman", "victim", "mrfixit", "morse_human")
REFERENCE = os.path.join(fkt.SAMPLES, "detections.json")
CLOSE = {"confidence": 0.05, "precision": 0.03, "recall": 0.03}


def detect(path, name):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    fkt.register()
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    result = DetectJob(bpy.context, Settings(), objects=objects).run(report=lambda m: None)
    row = {"status": result.status, "confidence": round(float(result.metrics.confidence), 4)}
    box = fkt.manifest(name).get("face_box")
    if box is not None and result.status == "ok":
        precision, recall, *_ = fkt.face_metrics(objects, Settings().group_name, box)
        row.update(precision=round(float(precision), 4), recall=round(float(recall), 4))
    return row


def saved_by(path):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    return tuple(bpy.data.version[:2])


def main():
    shared = {n: os.path.join(fkt.SAMPLES, n + ".blend") for n in NAMES}
    missing = [p for p in shared.values() if not os.path.exists(p)]
    if missing:
        raise SystemExit(f"samples missing ({missing}): run blend_samples/build_samples.py")
    here = tuple(bpy.app.version[:2])
    builders = {saved_by(p) for p in shared.values()}
    if builders == {here}:
        rows = {n: detect(p, n) for n, p in shared.items()}
        with open(REFERENCE + ".part", "w") as f:
            json.dump({"blender": bpy.app.version_string, "samples": rows}, f, indent=1)
        os.replace(REFERENCE + ".part", REFERENCE)
        for n, row in rows.items():
            print(f"reference {n}: {row}")
        fkt.check(rows["makehuman"]["status"] == "ok" and rows["mrfixit"]["status"] != "ok",
                  f"the reference finds MakeHuman's face and none on Mr. Fixit ({rows})")
        fkt.done()
        return
    if not os.path.exists(REFERENCE):
        raise SystemExit(f"{REFERENCE} is missing: run this test first in the Blender that built the samples "
                         f"({sorted(builders)})")
    with open(REFERENCE) as f:
        reference = json.load(f)
    with tempfile.TemporaryDirectory() as out:
        build = subprocess.run([bpy.app.binary_path, "--background", "--factory-startup", "--python-exit-code", "1",
                                "--python", os.path.join(fkt.ROOT, "blend_samples", "build_samples.py"), "--",
                                "--out", out, *NAMES], capture_output=True, text=True, timeout=900)
        print("\n".join(line for line in build.stdout.splitlines() if line.startswith("samples:")))
        fkt.check(build.returncode == 0, f"Blender {bpy.app.version_string} builds the samples "
                                         f"(exit {build.returncode}{': ' + build.stderr[-800:] if build.returncode else ''})")
        for name in NAMES:
            own = os.path.join(out, name + ".blend")
            if not os.path.exists(own):
                fkt.check(False, f"{name}: built")
                continue
            diffs = compare_samples.compare(compare_samples.describe(shared[name]), compare_samples.describe(own))
            fkt.check(not diffs, f"{name}: built by {bpy.app.version_string} as by {reference['blender']} "
                                 f"({'; '.join(diffs) or 'the same'})")
            row, ref = detect(own, name), reference["samples"][name]
            print(f"{name}: here {row}, reference ({reference['blender']}) {ref}")
            fkt.check(row["status"] == ref["status"], f"{name}: status {row['status']} as the reference's")
            for key, tolerance in CLOSE.items():
                if key in ref and key in row:
                    fkt.check(abs(row[key] - ref[key]) <= tolerance,
                              f"{name}: {key} {row[key]:.3f} within {tolerance} of {ref[key]:.3f}")
    fkt.done()


main()
