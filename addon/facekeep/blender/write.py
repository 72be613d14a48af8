"""Writing FaceKeep's results into the user's objects: vertex groups, metrics, the modifier."""

import numpy as np

from ..core import files
from ..core.formats import StoredResult

MODIFIER_NAME = "FaceKeep Decimate"
# Decimate mapping: the modifier reads a derived group, weight = DECIMATE_CAP * importance,
# so the face is never a hard lock (Blender's Collapse never collapses an edge touching a
# vertex whose inverted weight is 0; a cap of 1.0 locks the face and overshoots the ratio),
# and penalises an edge by length * (g1 + g2) * factor with factor = DECIMATE_STRENGTH *
# model height (the quadric cost grows with size squared, the penalty with size times
# factor, so a character in centimetres behaves like one in metres). The strength puts the
# face first; the sweep it was chosen by is in docs/measurements.md ("Decimate strength").
DECIMATE_CAP = 0.9
DECIMATE_STRENGTH = 3.0
QUANT = 1000  # weights are written in 1/1000 steps: one vertex_groups.add call per step


def set_group(obj, name, weights):
    """Replace (or create) vertex group `name` on obj with the given per-vertex weights;
    vertices with weight 0 are left out of the group."""
    vg = obj.vertex_groups.get(name)
    if vg is None:
        vg = obj.vertex_groups.new(name=name)
    else:
        vg.remove(list(range(len(obj.data.vertices))))
    q = np.rint(np.clip(weights, 0, 1) * QUANT).astype(np.int64)
    if len(q) == 0:  # a mesh without vertices: an empty group
        return vg
    order = np.argsort(q, kind="stable")
    qs = q[order]
    starts = np.flatnonzero(np.r_[True, qs[1:] != qs[:-1]])
    ends = np.r_[starts[1:], len(qs)]
    for a, b in zip(starts, ends):
        if qs[a] > 0:
            vg.add(order[a:b].tolist(), float(qs[a]) / QUANT, 'REPLACE')
    return vg


def group_weights(obj, name):
    """Per-vertex weights of group `name` (0 where a vertex is not in it)."""
    vg = obj.vertex_groups.get(name)
    out = np.zeros(len(obj.data.vertices), np.float32)
    if vg is None:
        return out
    gi = vg.index
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                out[v.index] = g.weight
                break
    return out


def store_metrics(obj, result, settings, group_name, anchors=None):
    """The run's metrics on obj (core.formats.StoredResult); anchors: the landmarks tied to the
    mesh's own vertices (scene_io.landmark_anchors), which Make LODs reads in the rest pose."""
    obj[StoredResult.PROPERTY] = StoredResult(
        status=result.status, confidence=float(result.metrics.confidence),
        review=result.metrics.review if result.status == "ok" else "", boxes=int(result.metrics.boxes),
        views=int(result.metrics.views), renders=int(result.metrics.renders),
        face_vertices=int(result.metrics.face_vertices), seconds=float(sum(result.timings.values())),
        group=group_name, metrics=result.metrics.to_dict(), timings=dict(result.timings),
        settings=settings.to_dict(), landmark_anchors=anchors or {}).to_property()


def stored(obj):
    """The StoredResult Detect Face left on obj, or None."""
    return StoredResult.from_property(obj.get(StoredResult.PROPERTY)) if obj is not None else None


def detected_up(objects, settings):
    """The up vector a finished run used: the one it found (stored in the objects' metrics)
    when the setting is AUTO, else the setting's."""
    from ..core.settings import UP_AXES
    if settings.up_axis == "AUTO":
        for o in objects:
            info = stored(o)
            if info is not None and info.metrics.get("up_axis") in UP_AXES:
                return UP_AXES[info.metrics["up_axis"]]
    return settings.up


def model_height(objects, up=(0, 0, 1)):
    up = np.asarray(up, float)
    vals = []
    for o in objects:
        m = np.array(o.matrix_world)
        for c in o.bound_box:
            p = m[:3, :3] @ np.array(c) + m[:3, 3]
            vals.append(p @ up)
    return max(vals) - min(vals) if vals else 1.0


def add_decimate(obj, group_name, ratio, height, strength=DECIMATE_STRENGTH, cap=DECIMATE_CAP):
    """Add or update the FaceKeep Decimate modifier on obj, driven by `group_name` (strength
    and cap: the mapping above; `evaluate` sweeps the strength)."""
    importance = group_weights(obj, group_name)
    derived = group_name + "_decimate"
    set_group(obj, derived, cap * importance)
    mod = obj.modifiers.get(MODIFIER_NAME)
    if mod is None or mod.type != 'DECIMATE':
        mod = obj.modifiers.new(MODIFIER_NAME, 'DECIMATE')
    mod.decimate_type = 'COLLAPSE'
    mod.ratio = ratio
    mod.vertex_group = derived
    mod.invert_vertex_group = True
    mod.vertex_group_factor = min(1000.0, strength * max(height, 1e-6))
    mod.use_collapse_triangulate = False
    return mod


def write_weights_file(path, items, importance, atomic=files.atomic_path):
    """The `.weights` file of items [(object name, weights)] (core/weights_file.py holds the
    format). `atomic(path)`: the context manager that gives the temporary name to write."""
    from ..core.weights_file import format_weights
    text = format_weights(items, importance)
    with atomic(path) as tmp:
        with open(tmp, "w", encoding="ascii") as f:
            f.write(text)
    return path
