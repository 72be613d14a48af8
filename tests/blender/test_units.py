"""The same character 1 km from the origin, in millimetres and in micrometres (x 1e6), turned
90 and 180 degrees about its up axis, or lying on its back (its up is then +Y, found by the
AUTO up axis) gives the same result as upright at the origin in metres; a stray vertex at
1e20 gives a warning and the same face. Before issue 12 the first ended in "view is
singular"; before issue 8 the one lying on its back was scored with Z up (overlap 0.41)."""
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

SETTINGS = dict(refine=False, max_level=0, resolution=256)


def detect(transform=None, stray=None):
    fkt.open_sample("victim")
    objects = [o for o in bpy.context.scene.objects if o.type == 'MESH']
    if transform is not None:
        for o in objects:
            if o.parent is None:
                o.matrix_world = transform @ o.matrix_world
    if stray is not None:
        me = objects[0].data
        me.vertices.add(1)
        me.vertices[-1].co = stray
    bpy.context.view_layer.update()
    result = DetectJob(bpy.context, Settings(**SETTINGS), objects=objects).run(report=lambda m: None)
    return result


base = detect()
fkt.check(base.status == "ok", f"at the origin in metres: {base.message}")
core = base.weights >= 0.5
for name, m in (("1 km from the origin", Matrix.Translation((1000.0, -1000.0, 1000.0))),
                ("in millimetres", Matrix.Scale(1000.0, 4)),
                ("in micrometres", Matrix.Scale(1e6, 4)),
                ("in micrometres, 1 m off", Matrix.Translation((1e6, 0, 0)) @ Matrix.Scale(1e6, 4)),
                ("turned 90 degrees about its up axis", Matrix.Rotation(math.radians(90), 4, 'Z')),
                ("turned 180 degrees about its up axis", Matrix.Rotation(math.pi, 4, 'Z')),
                ("lying on its back", Matrix.Rotation(math.radians(-90), 4, 'X'))):
    r = detect(m)
    w = r.weights
    jaccard = float(((w >= 0.5) & core).sum() / max(((w >= 0.5) | core).sum(), 1))
    fkt.check(r.status == "ok" and r.metrics.boxes == base.metrics.boxes,
              f"{name}: {r.status}, {r.metrics.boxes} boxes (origin: {base.metrics.boxes})")
    want_up = "Y" if name == "lying on its back" else "Z"
    fkt.check(r.metrics.up_axis == want_up, f"{name}: up axis {r.metrics.up_axis} (expected {want_up})")
    fkt.check(jaccard >= 0.9 and abs(r.metrics.confidence - base.metrics.confidence) < 0.05,
              f"{name}: the same face (overlap {jaccard:.3f}, confidence {r.metrics.confidence:.2f} "
              f"vs {base.metrics.confidence:.2f})")

r = detect(stray=(1e20, 0.0, 0.0))
w = r.weights[:len(base.weights)]
jaccard = float(((w >= 0.5) & core).sum() / max(((w >= 0.5) | core).sum(), 1))
fkt.check(r.status == "ok" and r.metrics.outlier_vertices == 1 and "far outside" in r.message,
          f"a stray vertex at 1e20: found with a warning ({r.message[:160]})")
fkt.check(jaccard >= 0.9, f"a stray vertex at 1e20: the same face (overlap {jaccard:.3f})")
fkt.done()
