"""LOD objects from FaceKeep's simplifier: `<name>_LOD<k>` copies that keep a subset of the
original's vertices, so vertex groups, shape keys, skin weights and every other per-vertex
value survive exactly, and every corner keeps the UVs, colours and material of an original
corner of the same vertex and UV island.

The simplifier sees the mesh split at "wedges" (one per vertex, UV of every UV map and
material, as a glTF export would split it) and welded by position, so UV seams and material
borders stay closed and only slide along themselves (native/include/facekeep/simplify.h).
"""
import dataclasses
import time

import bpy
import numpy as np

from ..core import lod as core_lod
from ..core.errors import FaceKeepError
from ..core.formats import LodLevel, LodLink, LodReport, StoredResult
from ..core.geometry import unique_rows
from ..core.results import landmark_positions
from . import compat, write

SUFFIX = "_LOD"
# attribute data types -> (foreach field, values per element)
_FIELDS = {"FLOAT": ("value", 1), "INT": ("value", 1), "BOOLEAN": ("value", 1), "INT8": ("value", 1),
           "FLOAT_VECTOR": ("vector", 3), "FLOAT_COLOR": ("color", 4), "BYTE_COLOR": ("color", 4),
           "FLOAT2": ("vector", 2), "INT32_2D": ("value", 2)}
_DTYPES = {"INT": np.int32, "BOOLEAN": bool, "INT8": np.int32, "INT32_2D": np.int32}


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
    columns = [loop_vert, poly_mat[loop_poly]]
    for layer in mesh.uv_layers:
        uv = np.empty(nl * 2, np.float32)
        layer.data.foreach_get("uv", uv)
        columns += [uv[0::2], uv[1::2]]
    first, wedge_of_loop = unique_rows(columns)
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    vertex = loop_vert[first]
    return Wedges(vertex=vertex, loop=first, positions=co.reshape(-1, 3)[vertex],
                  triangles=wedge_of_loop.reshape(-1)[tri_loops].reshape(-1, 3), polygon=tri_poly)


NAME_BYTES = 63  # Blender's longest ID name (bytes of UTF-8); a longer one is cut and may get ".001"


def lod_name(obj_name, k):
    """`<name>_LOD<k>`, the name shortened (whole characters) so that the whole fits Blender's
    63 bytes: the same name in every run, never cut by Blender."""
    suffix = f"{SUFFIX}{k}"
    raw = obj_name.encode("utf-8")
    room = NAME_BYTES - len(suffix.encode())
    if len(raw) > room:
        obj_name = raw[:room].decode("utf-8", errors="ignore")
    return obj_name + suffix


# modifiers whose bind data holds the original's vertices: on a LOD they would silently stop
# deforming (a bind that no longer fits), so they are left out and the report says so
def _bound(m):
    if m.type in ('SURFACE_DEFORM', 'MESH_DEFORM'):
        return bool(getattr(m, "is_bound", False))
    if m.type == 'LAPLACIANDEFORM':
        return bool(getattr(m, "is_bind", False))
    if m.type == 'CORRECTIVE_SMOOTH':
        return getattr(m, "rest_source", "ORCO") == 'BIND' and bool(getattr(m, "is_bind", False))
    return False


def _attribute_values(attr, n):
    field, width = _FIELDS[attr.data_type]
    out = np.empty(n * width, _DTYPES.get(attr.data_type, np.float32))
    attr.data.foreach_get(field, out)
    return out.reshape(n, width) if width > 1 else out


def _copy_attributes(src, dst, domain, index):
    """dst's `domain` attributes from src's, element i of dst taking element index[i] of src.
    UV maps are done by the caller (3.4 keeps them outside `attributes`); Blender's own
    internal ones (names starting with '.', position, material_index, sharp_face) are skipped."""
    skip = {"position", "material_index", "sharp_face", "sharp_edge", "UVMap"} | {u.name for u in src.uv_layers}
    n_src = {"POINT": len(src.vertices), "FACE": len(src.polygons), "CORNER": len(src.loops),
             "EDGE": len(src.edges)}[domain]
    for attr in src.attributes:
        if attr.domain != domain or attr.name.startswith(".") or attr.name in skip or attr.data_type not in _FIELDS:
            continue
        values = _attribute_values(attr, n_src)[index]
        target = dst.attributes.get(attr.name) or dst.attributes.new(attr.name, attr.data_type, domain)
        field, _ = _FIELDS[attr.data_type]
        target.data.foreach_set(field, values.ravel())


def _vertex_group_weights(mesh, count):
    """(V, G) weights of every vertex group (0 where a vertex is not in it)."""
    out = np.zeros((len(mesh.vertices), count), np.float32)
    for v in mesh.vertices:
        for g in v.groups:
            if g.group < count:
                out[v.index, g.group] = g.weight
    return out


def copy_group_weights(names, src_mesh, obj, kept, weights=None):
    """The vertex groups `names` (the source object's, in order: since Blender 3.0 they belong
    to the mesh, so take them before obj gets its new one) on obj's current mesh, with the
    weights its vertices had as `kept` (their indices) in src_mesh (weights: src_mesh's
    _vertex_group_weights, when the caller has read them already)."""
    if not names:
        return
    if weights is None:
        weights = _vertex_group_weights(src_mesh, len(names))
    weights = weights[kept]
    for gi, gname in enumerate(names):
        vg = obj.vertex_groups.get(gname) or obj.vertex_groups.new(name=gname)
        col = weights[:, gi]
        for value in np.unique(col[col > 0]):
            vg.add(np.flatnonzero(col == value).tolist(), float(value), 'REPLACE')


def build_lod_mesh(obj, w, triangles, positions, name, source, resample=None):
    """A new mesh for obj: the wedges' triangles (wedge indices), positions (W, 3) object space,
    source: the input triangle (index into w.triangles) each one was; resample: (triangle (W,)
    into w.triangles or -1, barycentric weights (W, 3)): where a wedge that moved reads its UVs
    (the simplifier's resample_triangle), so that the texture stays where it was on the surface."""
    src = obj.data
    # what Mesh.validate() would remove, removed here first so that every per-corner array below
    # stays aligned with the mesh's corners: triangles with a repeated vertex and repeats of a
    # triangle over the same three vertices (the vertex subset can make both where an input has
    # vertices split at one position; the UFO:AI female head's 0.5 LOD had two, and its custom
    # normals were dropped for the count mismatch: it rendered faceted)
    tri_vertices = w.vertex[triangles]
    distinct = ((tri_vertices[:, 0] != tri_vertices[:, 1]) & (tri_vertices[:, 1] != tri_vertices[:, 2]) &
                (tri_vertices[:, 0] != tri_vertices[:, 2]))
    keep = np.zeros(len(triangles), bool)
    keep[unique_rows(np.sort(tri_vertices, axis=1).T)[0]] = True
    keep &= distinct
    if not keep.all():
        triangles, source = triangles[keep], np.asarray(source)[keep]
    used_wedges = triangles.ravel()
    verts_of_corner = w.vertex[used_wedges]
    kept, new_index = np.unique(verts_of_corner, return_inverse=True)
    # a vertex's wedges share one position (one welded node)
    pos_of_vertex = np.empty((len(kept), 3), np.float32)
    pos_of_vertex[new_index] = positions[used_wedges]
    me = bpy.data.meshes.new(name)
    compat.mesh_from_triangles(me, pos_of_vertex, new_index.reshape(-1, 3))
    src_loops = w.loop[used_wedges]  # the original corner whose data each new corner takes
    moved = np.zeros(len(used_wedges), bool)
    if resample is not None and len(src.uv_layers):
        near = resample[0][used_wedges]
        moved = near >= 0
        corner_loops = w.loop[w.triangles[near[moved]]]  # (M, 3): the loops of the triangle read
        corner_weights = resample[1][used_wedges][moved]
    for layer in src.uv_layers:
        uv = np.empty(len(src.loops) * 2, np.float32)
        layer.data.foreach_get("uv", uv)
        uv = uv.reshape(-1, 2)
        corner_uv = uv[src_loops]
        if moved.any():  # where a moved corner is now on the input surface, its UVs from there
            corner_uv[moved] = np.einsum("mk,mkj->mj", corner_weights, uv[corner_loops])
        new = me.uv_layers.new(name=layer.name)
        new.data.foreach_set("uv", corner_uv.ravel())
    if src.uv_layers.active is not None and src.uv_layers.active.name in me.uv_layers:
        me.uv_layers.active = me.uv_layers[src.uv_layers.active.name]
    _copy_attributes(src, me, "POINT", kept)
    _copy_attributes(src, me, "CORNER", src_loops)
    polys = w.polygon[source]
    _copy_attributes(src, me, "FACE", polys)
    for field, dtype in (("material_index", np.int32), ("use_smooth", bool)):
        vals = np.empty(len(src.polygons), dtype)
        src.polygons.foreach_get(field, vals)
        me.polygons.foreach_set(field, vals[polys])
    for m in src.materials:
        me.materials.append(m)
    _copy_edge_flags(src, me, kept)
    for attr in ("use_auto_smooth", "auto_smooth_angle"):  # before 4.1
        if hasattr(src, attr):
            setattr(me, attr, getattr(src, attr))
    # custom normals that are what shades a model smooth (imported ones on faces flagged flat:
    # the UFO:AI heads, Sydney): every corner keeps its original corner's, as plain Decimate
    # keeps them; without them such a LOD renders faceted (UFO:AI male head at 0.5: 1 - SSIM
    # 2.5x plain's, 0.8x with them). Faces flagged smooth shade from the LOD's own geometry:
    # measured, MakeHuman's custom normals on its 0.1 LOD gave 1 - SSIM 0.79x plain's, its own 0.45x.
    smooth = np.empty(len(src.polygons), bool)
    src.polygons.foreach_get("use_smooth", smooth)
    keep = src.has_custom_normals and not smooth.all()
    normals = compat.corner_normals(src)[src_loops] if keep else None
    me.validate(clean_customdata=False)
    if normals is not None and len(me.loops) == len(normals):
        me.normals_split_custom_set(normals.tolist())
    me.update()
    return me, kept


def _edge_keys(mesh, vertex_of=None):
    """Every edge of `mesh` as one int64, its two vertices (through vertex_of, if given) in order."""
    ev = np.empty(len(mesh.edges) * 2, np.int64)
    mesh.edges.foreach_get("vertices", ev)
    ev = ev.reshape(-1, 2)
    if vertex_of is not None:
        ev = vertex_of[ev]
    return ev.min(axis=1) * (2 ** 31) + ev.max(axis=1)


def _copy_edge_flags(src, me, kept):
    """Seams and sharp edges: on me's edges that run between the same two vertices (kept: me's
    vertex -> src's) as a flagged edge of src."""
    if not len(src.edges) or not len(me.edges):
        return
    flags = {}
    for field in ("use_seam", "use_edge_sharp"):
        values = np.empty(len(src.edges), bool)
        src.edges.foreach_get(field, values)
        flags[field] = values
    flagged = flags["use_seam"] | flags["use_edge_sharp"]
    if not flagged.any():
        return
    src_keys = _edge_keys(src)[flagged]
    order = np.argsort(src_keys)
    src_keys = src_keys[order]
    mine = _edge_keys(me, np.asarray(kept))
    at = np.minimum(np.searchsorted(src_keys, mine), len(src_keys) - 1)
    found = src_keys[at] == mine
    for field, values in flags.items():
        out = np.zeros(len(me.edges), bool)
        out[found] = values[flagged][order][at[found]]
        me.edges.foreach_set(field, out)


def _remove_object(o):
    me = o.data if o.type == 'MESH' else None
    bpy.data.objects.remove(o, do_unlink=True)
    if me is not None and me.users == 0:
        bpy.data.meshes.remove(me)


def existing_lods(obj_name):
    """The LODs made of object `obj_name`, found by their link (the custom property naming
    their source), not by their names (Blender may have cut or numbered those)."""
    out = []
    for o in bpy.data.objects:
        link = LodLink.from_property(o.get(LodLink.PROPERTY))
        if link is not None and link.source == obj_name:
            out.append(o)
    return out


def lod_collection(context, character_name):
    name = f"{character_name} LODs"
    coll = bpy.data.collections.get(name)
    if coll is None:
        coll = bpy.data.collections.new(name)
        context.scene.collection.children.link(coll)
    elif coll.name not in context.scene.collection.children and not any(
            coll.name in c.children for c in bpy.data.collections):
        context.scene.collection.children.link(coll)
    return coll


def _landmarks(objects, centre=(0.0, 0.0, 0.0)):
    """The detection's landmarks where the simplifier sees the character: on the rest-pose mesh
    (each on the vertex it was found on, scene_io.landmark_anchors: a posed or moved rig has
    them elsewhere in the world), relative to `centre`. Metrics of an older run, without
    anchors, give their world positions as found."""
    by_name = {o.name: o for o in objects}
    centre = np.asarray(centre, np.float64)
    for o in objects:
        info = write.stored(o)
        if info is None:
            continue
        anchors, found = info.landmark_anchors, info.metrics.get("landmarks") or {}
        seen = landmark_positions(found)
        out = {}
        for name, mark in found.items():
            a = anchors.get(name)
            src = by_name.get(a.get("object")) if isinstance(a, dict) else None
            if src is not None and 0 <= int(a.get("vertex", -1)) < len(src.data.vertices):
                mw = np.array(src.matrix_world, np.float64)
                local = np.array(src.data.vertices[int(a["vertex"])].co, np.float64) + np.asarray(a["offset"], float)
                pos = mw[:3, :3] @ local + mw[:3, 3]
            elif name in seen:
                pos = seen[name]
            else:
                continue
            out[name] = dict(mark, position=[float(x) for x in pos - centre])
        return out
    return {}


def plan_lods(objects, group_name, ratios, factor=None, keep_positions=False, native=None):
    """The LOD triangles of every object at every ratio, one simplification over the whole
    character per ratio (so the budget moves between objects: the eyes, the head, the body).
    Returns [(ratio, {object name: (wedges, triangles (t, 3) wedge indices, positions (W, 3)
    object space, source triangles, resample: (triangle (W,) into w.triangles or -1, weights
    (W, 3)), where a moved wedge's UVs are read)}, core.formats.LodLevel with the simplifier's
    numbers and the level's errors and screen coverage)] per ratio, and the character's size
    (world units) the coverages use."""
    if native is None:
        from .. import _native as native
    factor = core_lod.IMPORTANCE_FACTOR if factor is None else factor
    parts, start, world, tris, faces, repeats = [], 0, [], [], [], []
    for o in objects:
        w = wedges(o.data)
        mw = np.array(o.matrix_world, np.float64)
        _check_input(o, w, mw)
        world.append(w.positions.astype(np.float64) @ mw[:3, :3].T + mw[:3, 3])
        tris.append(w.triangles + start)
        repeats.append(_repeated_polygons(o.data)[w.polygon])
        faces.append(write.group_weights(o, group_name)[w.vertex])
        parts.append((o, w, start, mw))
        start += len(w.positions)
    # relative to the character's own centre, in double precision before the float32 the
    # simplifier takes: a character far from the origin keeps every bit of its detail
    world64 = np.concatenate(world)
    centre = (world64.min(axis=0) + world64.max(axis=0)) / 2 if len(world64) else np.zeros(3)
    positions = (world64 - centre).astype(np.float32)
    triangles = np.concatenate(tris)
    face = np.concatenate(faces)
    importance = core_lod.importance(positions, face, _landmarks(objects, centre))
    size = float(np.ptp(world64, axis=0).max()) if len(world64) else 0.0
    # a face repeated over the same three corners (an exact copy, or one turned the other way:
    # a double-sided card) makes every edge of it non-manifold, which stops the simplifier:
    # the repeats are left out and said
    distinct = _distinct_triangles(positions, triangles) & ~np.concatenate(repeats)
    duplicates = int(len(triangles) - distinct.sum())
    kept_input = np.flatnonzero(distinct)
    plans = []
    for ratio in ratios:
        t = time.perf_counter()
        # at least one triangle: a ratio of a tiny mesh (0.5 of one triangle) keeps it, as Decimate does
        target = max(1, int(round(ratio * len(kept_input))))
        try:
            res = native.simplify(positions, triangles[kept_input], importance, target_triangles=target,
                                  importance_factor=factor, keep_positions=keep_positions, measure_distances=True)
        except ValueError as exc:  # what the checks above cannot see (e.g. a world position out of range)
            raise FaceKeepError(f"the character's meshes cannot be simplified: {exc}") from None
        seconds = time.perf_counter() - t
        source_all = kept_input[res.source]
        near_all = np.where(res.resample_triangle >= 0, kept_input[np.maximum(res.resample_triangle, 0)], -1)
        per_object = {}
        owner = np.searchsorted([p[2] for p in parts], res.triangles[:, 0], side="right") - 1
        for i, (o, w, s0, mw) in enumerate(parts):
            mine = owner == i
            local = res.positions[s0:s0 + len(w.positions)].astype(np.float64) + centre
            inv = np.linalg.inv(mw)
            local = (local @ inv[:3, :3].T + inv[:3, 3]).astype(np.float32)
            t0 = _tri_offset(parts, i)
            near = near_all[s0:s0 + len(w.positions)]
            resample = (np.where(near >= 0, near - t0, -1), res.resample_weights[s0:s0 + len(w.positions)])
            per_object[o.name] = (w, res.triangles[mine] - s0, local, source_all[mine] - t0, resample)
        face_max, body_mean, body_max, unmeasured = core_lod.level_errors(res.distances, face >= 0.5)
        plans.append((ratio, per_object, LodLevel(
            ratio=ratio, triangles=int(len(res.triangles)), target_triangles=target,
            input_triangles=int(len(triangles)), duplicate_triangles=duplicates, error=float(res.error),
            seconds=round(seconds, 4), face_error=face_max, body_error_mean=body_mean, body_error_max=body_max,
            unmeasured_vertices=unmeasured,
            screen_coverage=core_lod.screen_coverage(face_max, body_mean, size))))
    coverages = core_lod.chain([level.screen_coverage for _, _, level in plans])
    for (_, _, level), c in zip(plans, coverages):
        level.screen_coverage = round(c, 6)
    return plans, size


def _repeated_polygons(mesh):
    """True for every face of `mesh` over the same corner positions as an earlier face, in any
    order (a copy, or one turned the other way, whose quads may triangulate across the other
    diagonal)."""
    n = len(mesh.polygons)
    out = np.zeros(n, bool)
    if n == 0:
        return out
    co = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    node = unique_rows(co.reshape(-1, 3).T)[1]
    loop_vert = np.empty(len(mesh.loops), np.int64)
    mesh.loops.foreach_get("vertex_index", loop_vert)
    starts = np.empty(n, np.int64)
    totals = np.empty(n, np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    mesh.polygons.foreach_get("loop_total", totals)
    for k in np.unique(totals):
        polys = np.flatnonzero(totals == k)
        corners = np.sort(node.reshape(-1)[loop_vert[starts[polys][:, None] + np.arange(k)]], axis=1)
        first = np.zeros(len(polys), bool)
        first[unique_rows(corners.T)[0]] = True
        out[polys[~first]] = True
    return out


def _distinct_triangles(positions, triangles):
    """True for the first of every set of triangles over the same three positions (in any
    order: a reversed copy is a repeat too)."""
    if len(triangles) == 0:
        return np.zeros(0, bool)
    node = unique_rows(np.asarray(positions).T)[1]
    corners = np.sort(node.reshape(-1)[triangles], axis=1)
    keep = np.zeros(len(triangles), bool)
    keep[unique_rows(corners.T)[0]] = True
    return keep


def _check_input(obj, w, mw):
    """What would stop the LOD of obj, as a clear error naming it: vertices that are not finite
    numbers, a transform that cannot be undone (a scale of 0 flattens the object: its LOD could
    not be put back in its own space)."""
    bad = ~np.isfinite(w.positions).all(axis=1)
    if bad.any():
        raise FaceKeepError(f"{obj.name}: {int(bad.sum())} vertices have non-finite (NaN or infinite) coordinates; "
                            "fix them before making LODs")
    if not np.isfinite(mw).all() or abs(np.linalg.det(mw[:3, :3])) <= 1e-12 * max(np.abs(mw[:3, :3]).max(), 1e-300) ** 3:
        raise FaceKeepError(f"{obj.name}: its transform has a scale of 0 (or is not finite), so its LOD cannot be "
                            "placed back on it; fix or apply the scale first")


def _evaluated_triangles(obj, depsgraph):
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    try:
        me.calc_loop_triangles()
        return len(me.loop_triangles)
    finally:
        ev.to_mesh_clear()


def _tri_offset(parts, i):
    return int(sum(len(p[1].triangles) for p in parts[:i]))


def _copy_shape_keys(obj, lod_obj, kept, moved):
    keys = obj.data.shape_keys
    if keys is None:
        return
    n = len(obj.data.vertices)
    basis = np.empty(n * 3, np.float32)
    obj.data.vertices.foreach_get("co", basis)
    offset = moved - basis.reshape(-1, 3)[kept]  # where the LOD moved a vertex, its keys move along
    made = {}
    for kb in keys.key_blocks:
        co = np.empty(n * 3, np.float32)
        kb.data.foreach_get("co", co)
        new = lod_obj.shape_key_add(name=kb.name, from_mix=False)
        new.data.foreach_set("co", (co.reshape(-1, 3)[kept] + offset).ravel())
        for attr in ("value", "slider_min", "slider_max", "vertex_group", "mute", "interpolation"):
            setattr(new, attr, getattr(kb, attr))
        made[kb.name] = new
    for kb in keys.key_blocks:
        if kb.relative_key is not None and kb.relative_key.name in made:
            made[kb.name].relative_key = made[kb.relative_key.name]
    lod_obj.data.shape_keys.use_relative = keys.use_relative


def report_notes(report):
    """What an artist should hear about a make_lods LodReport: objects a ratio left without
    triangles, and ratios the simplifier could not reach (it stops when every collapse left
    would open a UV seam or an open border or flip a triangle: a low-poly game mesh made of
    separate parts, as OpenArena's, stops at 0.1 with about 1.4x the triangles asked)."""
    notes = []
    for r in report.ratios:
        if r.triangles > r.target_triangles:
            notes.append(f"at {r.ratio:g} the simplifier stopped at {r.triangles} triangles of the "
                         f"{r.target_triangles} asked (UV seams, open borders and non-manifold edges hold the rest)")
        if r.evaluated_input_triangles != r.input_triangles and abs(r.kept - r.ratio) > 0.1 * r.ratio:
            notes.append(f"at {r.ratio:g} the LODs keep {r.kept:g} of the triangles shown (the modifiers, "
                         "e.g. a Subdivision, apply after the simplification)")
        if r.duplicate_triangles and r is report.ratios[0]:
            notes.append(f"{r.duplicate_triangles} triangles repeat another over the same three corners (copies "
                         "or reversed copies); they were left out of the LODs")
        if r.dropped:
            notes.append(f"at {r.ratio:g} no triangles were left for {', '.join(r.dropped)} (no LOD made)")
    for name, mods in sorted(report.unbound_modifiers.items()):
        notes.append(f"{name}: {', '.join(mods)} left off its LODs (bound to the original's vertices, the bind "
                     "would not fit a LOD; bind it again on each LOD if it is needed)")
    if report.ratios and report.screen_height:
        notes.append("switch to " + ", ".join(f"LOD{r.level} below {_percent(r.screen_coverage)}" for r in report.ratios)
                     + f" of the screen height (the character's share of a {report.screen_height}-pixel screen)")
    return notes


def _percent(share):
    """0.0123 -> '1.2 %', 0.5 -> '50 %'."""
    p = 100.0 * share
    return f"{p:.2g} %" if p < 10 else f"{p:.0f} %"


def make_lods(context, objects, ratios, group_name, factor=None, progress=None):
    """`<object>_LOD<k>` for every character object and ratio (k = 1.. in the order given), in
    the collection '<character> LODs' (the top parent of the first object); existing LODs of these objects are replaced. The
    objects need the face group (run Detect Face first); an object without it gets LODs of
    a plain simplification. Returns a core.formats.LodReport (a LodLevel per ratio, with the
    objects made and those the budget left no triangle: no LOD of them at that ratio; its notes).
    Nothing changes when it raises (bad input is checked first)."""
    ratios = tuple(ratios)
    objects = [o for o in objects if o.type == 'MESH' and len(o.data.polygons) and LodLink.PROPERTY not in o]
    if not objects:
        raise FaceKeepError("no mesh with faces to make LODs of")
    plans, size = plan_lods(objects, group_name, ratios, factor)
    for o in objects:
        for old in existing_lods(o.name):
            _remove_object(old)
    root = objects[0]
    while root.parent is not None:  # the character's name: its armature's, or the mesh's own
        root = root.parent
    coll = lod_collection(context, root.name)
    report = LodReport(screen_height=core_lod.SCREEN_HEIGHT, size=round(size, 6))
    unbound = {}  # object -> the bound modifiers left off its LODs
    group_weights = {}  # object -> its vertex groups' weights, read once for all levels
    for k, (ratio, per_object, level) in enumerate(plans, start=1):
        made, dropped = [], []
        for o in objects:
            w, tri, local, source, resample = per_object[o.name]
            if len(tri) == 0:  # the budget left it nothing (a small open card, at a low ratio)
                dropped.append(o.name)
                continue
            me, kept = build_lod_mesh(o, w, tri, local, lod_name(o.name, k), source, resample)
            lod = o.copy()
            lod.data = me
            lod.name = lod_name(o.name, k)
            if StoredResult.PROPERTY in lod:
                del lod[StoredResult.PROPERTY]
            for m in list(lod.modifiers):
                if m.name == write.MODIFIER_NAME:
                    lod.modifiers.remove(m)
                elif _bound(m):
                    unbound.setdefault(o.name, []).append(f"{m.name} ({m.type.replace('_', ' ').title()})")
                    lod.modifiers.remove(m)
            # vertex groups: same names, same order, the kept vertices' weights
            if o.vertex_groups:
                if o.name not in group_weights:
                    group_weights[o.name] = _vertex_group_weights(o.data, len(o.vertex_groups))
                copy_group_weights([g.name for g in o.vertex_groups], o.data, lod, kept, group_weights[o.name])
                if o.vertex_groups.active_index >= 0:
                    lod.vertex_groups.active_index = o.vertex_groups.active_index
            moved = np.empty((len(kept), 3), np.float32)
            me.vertices.foreach_get("co", moved.ravel())
            _copy_shape_keys(o, lod, kept, moved)
            lod[LodLink.PROPERTY] = LodLink(source=o.name, ratio=ratio, level=k, triangles=int(len(tri)),
                                            screen_coverage=level.screen_coverage).to_property()
            for c in list(lod.users_collection):
                c.objects.unlink(lod)
            coll.objects.link(lod)
            made.append(lod.name)
            if progress:
                progress(k, len(plans))
        report.ratios.append(dataclasses.replace(level, level=k, objects=made, dropped=dropped))
    # what a viewer or an exporter draws: the triangles after the modifiers (a Subdivision
    # multiplies the simplified base mesh's, and not in proportion), of the LODs and the original
    context.view_layer.update()
    dg = context.evaluated_depsgraph_get()
    shown = sum(_evaluated_triangles(o, dg) for o in objects)
    for r in report.ratios:
        r.evaluated_triangles = sum(_evaluated_triangles(bpy.data.objects[n], dg) for n in r.objects)
        r.evaluated_input_triangles = shown
        r.kept = round(r.evaluated_triangles / shown, 4) if shown else 0.0
    report.objects = [o.name for o in objects]
    report.unbound_modifiers = {name: sorted(set(mods)) for name, mods in unbound.items()}
    report.notes = report_notes(report)
    return report
