"""LOD objects from FaceKeep's simplifier: `<name>_LOD<k>` copies that keep a subset of the
original's vertices, so vertex groups, shape keys, skin weights and every other per-vertex
value survive exactly, and every corner keeps the UVs, colours and material of an original
corner of the same vertex and UV island.

The simplifier sees the mesh split at "wedges" (one per vertex, UV of every UV map and
material, as a glTF export would split it) and welded by position, so UV seams and material
borders stay closed and only slide along themselves (native/include/facekeep/simplify.h).
"""
import dataclasses

import bmesh
import bpy
import numpy as np

from ..core.errors import FaceKeepError

SUFFIX = "_LOD"


@dataclasses.dataclass
class Wedges:
    """A mesh split at its seams: wedge w is vertex `vertex[w]` with the corner data of loop
    `loop[w]`; triangles index wedges; `polygon` is each triangle's original face."""
    vertex: np.ndarray      # (W,) original vertex of every wedge
    loop: np.ndarray        # (W,) one original loop (face corner) holding the wedge's data
    positions: np.ndarray   # (W, 3) float32, object space
    triangles: np.ndarray   # (T, 3) wedge indices
    polygon: np.ndarray     # (T,) original face of every triangle


def wedges(mesh):
    """The wedges of a Blender mesh (object space)."""
    mesh.calc_loop_triangles()
    nt = len(mesh.loop_triangles)
    if nt == 0:
        raise FaceKeepError(f"mesh '{mesh.name}' has no faces")
    tri_loops = np.empty(nt * 3, np.int64)
    mesh.loop_triangles.foreach_get("loops", tri_loops)
    tri_poly = np.empty(nt, np.int64)
    mesh.loop_triangles.foreach_get("polygon_index", tri_poly)
    nl = len(mesh.loops)
    loop_vert = np.empty(nl, np.int64)
    mesh.loops.foreach_get("vertex_index", loop_vert)
    poly_mat = np.empty(len(mesh.polygons), np.int64)
    mesh.polygons.foreach_get("material_index", poly_mat)
    starts = np.empty(len(mesh.polygons), np.int64)
    totals = np.empty(len(mesh.polygons), np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    mesh.polygons.foreach_get("loop_total", totals)
    order = np.argsort(starts, kind="stable")  # faces own consecutive runs of loops
    loop_poly = np.repeat(order, totals[order])
    columns = [loop_vert.astype(np.float64), poly_mat[loop_poly].astype(np.float64)]
    for layer in mesh.uv_layers:
        uv = np.empty(nl * 2, np.float32)
        layer.data.foreach_get("uv", uv)
        columns += [uv[0::2].astype(np.float64), uv[1::2].astype(np.float64)]
    keys = np.stack(columns, axis=1)
    _, first, wedge_of_loop = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    vertex = loop_vert[first]
    return Wedges(vertex=vertex, loop=first, positions=co.reshape(-1, 3)[vertex],
                  triangles=wedge_of_loop.reshape(-1)[tri_loops].reshape(-1, 3), polygon=tri_poly)
