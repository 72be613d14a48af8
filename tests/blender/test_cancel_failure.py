"""A cancelled or failed run leaves the file exactly as it was."""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402
from facekeep.blender import job as job_module  # noqa: E402
from facekeep.blender.render import BlenderRenderer  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

fkt.open_sample("victim")
victim = bpy.data.objects["Victim"]
fkt.select([victim])
before = fkt.datablocks()
groups_before = victim.vertex_groups.keys()

# cancel: a job stepped part of the way, then aborted (what Esc does in the modal operator)
job = job_module.DetectJob(bpy.context, Settings(), objects=[victim])
job.start()
for _ in range(3):
    job.step()
fkt.check(any(s.name.startswith("FaceKeep render") for s in bpy.data.scenes), "the render scene exists mid-run")
job.abort()
fkt.check(not fkt.diff_datablocks(before, fkt.datablocks()),
          f"cancel leaves no data-block behind ({fkt.diff_datablocks(before, fkt.datablocks())})")
fkt.check(victim.vertex_groups.keys() == groups_before, "cancel writes no vertex group")
fkt.check("facekeep" not in victim, "cancel writes no metrics")

# failure: the renderer breaks on the 4th image; the operator reports it and changes nothing
real_render = BlenderRenderer.render
calls = {"n": 0}


def broken(self, *args, **kwargs):
    calls["n"] += 1
    if calls["n"] == 4:
        raise RuntimeError("simulated render failure")
    return real_render(self, *args, **kwargs)


BlenderRenderer.render = broken
try:
    result = bpy.ops.object.facekeep_detect()
    fkt.check(False, f"a render failure is reported as an error (got {result})")
except RuntimeError as exc:
    fkt.check("FaceKeep failed: RuntimeError: simulated render failure" in str(exc),
              f"the failure is reported with its cause ({exc})")
BlenderRenderer.render = real_render
fkt.check(not fkt.diff_datablocks(before, fkt.datablocks()),
          f"failure leaves no data-block behind ({fkt.diff_datablocks(before, fkt.datablocks())})")
fkt.check(victim.vertex_groups.keys() == groups_before, "failure writes no vertex group")

# an expected failure (no cascade) is a clear message, not a traceback; from a script,
# Blender turns the operator's error report into a RuntimeError carrying the message
props = bpy.context.scene.facekeep
props.cascade_alt2 = props.cascade_lbp_improved = False
try:
    bpy.ops.object.facekeep_detect()
    fkt.check(False, "no cascade selected: refused")
except RuntimeError as exc:
    fkt.check("no cascade files are selected" in str(exc), f"no cascade selected: clear message ({exc})")
fkt.check(not fkt.diff_datablocks(before, fkt.datablocks()), "no data-block after a refused run")
fkt.done()
