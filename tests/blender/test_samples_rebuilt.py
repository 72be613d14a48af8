"""The samples build and detect the same in every Blender CI runs.

The shared samples (blend_samples/cache/, built by the host's Blender 3.4) are what every other
test opens. In the Blender that built them this test detects on each and writes the numbers to
blend_samples/cache/detections.json. In any other Blender it builds the core samples itself
(blend_samples/build_samples.py into a temporary folder) and checks
- that they are the shared ones (blend_samples/compare_samples.py: geometry, normals, UVs,
  materials), and that detection in this Blender gives the same numbers on both (the build
  makes no difference: the victim, Mr. Fixit and the MORSE human give identical numbers in
  5.2.2; MakeHuman confidence 1.00 against 0.963, precision 0.990 against 0.982, recall 0.976
  against 0.992, a difference compare_samples does not show; hence confidence within 0.05,
  precision and recall within 0.03, the bounds set before any of this was measured);
- that detection on them gives 3.4's status, and for a face precision >= 0.9 and recall >= 0.8
  as 3.4's does (test_detect_samples' bar). The numbers themselves move with the renderer:
  measured, 4.3.2 within 0.01 of 3.4.1 on all four; 5.2.2 MakeHuman confidence 1.00 against
  0.93, the MORSE human 0.90 against 0.79 and recall 0.86 against 0.92, the same on the
  samples 3.4 built. They are printed, not bounded."""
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
BAR = {"precision": 0.9, "recall": 0.8}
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
            row, ref, theirs = detect(own, name), reference["samples"][name], detect(shared[name], name)
            print(f"{name}: built here {row}; built by {reference['blender']}, detected here {theirs}, "
                  f"detected there {ref}")
            fkt.check(row["status"] == theirs["status"] and all(abs(row[k] - theirs[k]) <= CLOSE[k] for k in CLOSE
                                                                if k in row and k in theirs),
                      f"{name}: detection here the same on the sample built here and on {reference['blender']}'s "
                      f"(status; {', '.join(f'{k} within {v}' for k, v in CLOSE.items())})")
            fkt.check(row["status"] == ref["status"], f"{name}: status {row['status']} as the reference's")
            for key, bar in BAR.items():
                if key in ref and ref[key] >= bar:
                    fkt.check(row.get(key, 0.0) >= bar, f"{name}: {key} {row.get(key, 0.0):.3f} >= {bar} "
                                                        f"as the reference's {ref[key]:.3f}")
    fkt.done()


main()
