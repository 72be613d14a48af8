"""Helpers for the tests that run inside `blender --background` (not a test itself)."""
import json
import os
import sys

import bpy
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
# the add-on as built here, or another copy of it (FACEKEEP_ADDON_PARENT: the folder holding
# facekeep/, e.g. build-release/stage with the release build's cores)
ADDON_PARENT = os.environ.get("FACEKEEP_ADDON_PARENT") or os.path.join(ROOT, "addon")
sys.path.insert(0, ADDON_PARENT)
SAMPLES = os.environ.get("FACEKEEP_SAMPLES", os.path.join(ROOT, "blend_samples", "cache"))

import facekeep  # noqa: E402

_failures = []


def check(cond, message):
    print(("ok   " if cond else "FAIL ") + message)
    if not cond:
        _failures.append(message)


def done():
    if _failures:
        raise SystemExit(f"{len(_failures)} check(s) failed: " + "; ".join(_failures))
    print("all checks passed")


def run_tests(namespace):
    """Run every test_* function of a test script in order; an exception fails that test only."""
    import traceback
    for name, fn in list(namespace.items()):
        if name.startswith("test_") and callable(fn):
            print(f"== {name}")
            try:
                fn()
            except Exception as exc:  # report and go on with the next test
                traceback.print_exc()
                check(False, f"{name} raised {type(exc).__name__}: {exc}")
    done()


def register():
    if not hasattr(bpy.types.Scene, "facekeep"):
        facekeep.register()


def open_sample(name):
    path = os.path.join(SAMPLES, name + ".blend")
    if not os.path.exists(path):
        raise SystemExit(f"sample {path} is missing: run blend_samples/build_samples.py")
    bpy.ops.wm.open_mainfile(filepath=path)
    register()
    return path


def manifest(name):
    with open(os.path.join(ROOT, "blend_samples", "manifest.json")) as f:
        return next(s for s in json.load(f)["samples"] if s["name"] == name)


def select(objects, active=None):
    for o in bpy.context.view_layer.objects:
        o.select_set(o in objects)
    bpy.context.view_layer.objects.active = active or objects[0]


def datablocks():
    """Names of every data-block, per collection of bpy.data."""
    out = {}
    for attr in dir(bpy.data):
        coll = getattr(bpy.data, attr, None)
        if isinstance(coll, bpy.types.bpy_prop_collection) and attr not in ("window_managers", "screens",
                                                                             "workspaces"):
            out[attr] = sorted(i.name for i in coll)
    return out


def diff_datablocks(before, after):
    changes = []
    for k in set(before) | set(after):
        b, a = set(before.get(k, [])), set(after.get(k, []))
        if a - b:
            changes.append(f"{k}: new {sorted(a - b)}")
        if b - a:
            changes.append(f"{k}: gone {sorted(b - a)}")
    return changes


def world_arrays(objects):
    from facekeep.blender.scene_io import world_arrays as wa
    pos, nor, _ = wa(objects)
    return pos, nor


def group_weights(objects, name):
    from facekeep.blender.write import group_weights as gw
    return np.concatenate([gw(o, name) for o in objects])


def face_metrics(objects, name, box):
    """precision and recall as the evaluation defines them (facekeep.core.report)."""
    from facekeep.core.report import detection_quality, inside_box
    pos, nor = world_arrays(objects)
    w = group_weights(objects, name)
    q = detection_quality(pos, nor, w, box)
    return q.precision, q.recall, w, pos, inside_box(pos, box)
