"""The samples' meshes for native/bench/vs_meshopt.cpp (a check, not a test):

    blender -b --factory-startup --python scripts/bench/dump_meshes.py -- OUT_DIR [SAMPLE ...]

Writes OUT_DIR/SAMPLE.fkmesh per built sample (blend_samples/cache): uint32 vertex count,
uint32 triangle count, float32 world positions, uint32 triangles, all its meshes in one.
"""
import os
import struct
import sys

import bpy
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "addon"))
from facekeep.blender import scene_io  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
out = args[0] if args else "build/bench-meshes"
names = args[1:] or ["makehuman", "victim", "mrfixit"]
os.makedirs(out, exist_ok=True)
for name in names:
    bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_samples", "cache", name + ".blend"))
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH' and not o.hide_render]
    pos, _, tris = scene_io.world_arrays(objects)
    with open(os.path.join(out, name + ".fkmesh"), "wb") as f:
        f.write(struct.pack("<II", len(pos), len(tris)))
        f.write(np.ascontiguousarray(pos, np.float32).tobytes())
        f.write(np.ascontiguousarray(tris, np.uint32).tobytes())
    print(f"{name}: {len(pos)} vertices, {len(tris)} triangles")
