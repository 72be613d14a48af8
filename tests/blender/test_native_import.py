"""The native module imports inside Debian's Blender and works on a Blender mesh."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "addon"))

from facekeep import _native as fk  # noqa: E402

bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
me = bpy.context.active_object.data
pos = np.empty(len(me.vertices) * 3, np.float32)
me.vertices.foreach_get("co", pos)
me.calc_loop_triangles()
tris = np.empty(len(me.loop_triangles) * 3, np.int32)
me.loop_triangles.foreach_get("vertices", tris)
mesh = fk.Mesh(pos.reshape(-1, 3), tris.reshape(-1, 3))
assert mesh.vertex_count == len(me.vertices), mesh
assert mesh.component_count() == 1
print("native module OK in Blender", sys.version.split()[0], fk.__file__, mesh)
