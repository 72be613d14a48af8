"""Reading the character and its occluders out of the scene as world-space arrays."""
import dataclasses

import bpy
import numpy as np

from ..core.errors import FaceKeepError

RENDERABLE = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}


@dataclasses.dataclass
class Part:
    """One character object: where its vertices sit in the combined arrays, and how its
    evaluated vertices map back onto its own (original) vertices."""
    obj: bpy.types.Object
    start: int
    count: int                    # evaluated vertices
    original_count: int
    to_original: np.ndarray = None  # (original_count,) evaluated index per original vertex; None = identity


def character_objects(context, scope="ACTIVE_CHILDREN", names=None):
    """The character: named objects, the selected meshes, or the active object with its mesh children."""
    if names:
        missing = [n for n in names if n not in bpy.data.objects]
        if missing:
            raise FaceKeepError(f"no object named {', '.join(missing)}")
        objs = [bpy.data.objects[n] for n in names]
    elif scope == "SELECTED":
        objs = [o for o in context.selected_objects if o.type == 'MESH']
    else:
        active = context.active_object
        if active is None:
            raise FaceKeepError("no active object: select the character")
        objs = [active] if active.type == 'MESH' else []
        objs += [o for o in active.children_recursive if o.type == 'MESH']
    # the LODs FaceKeep made (children of the same armature) are not part of the character
    objs = [o for o in objs if o.type == 'MESH' and (names or "facekeep_lod" not in o)]
    if not objs:
        raise FaceKeepError("the selection holds no mesh object")
    for o in objs:
        if o.library is not None or o.data.library is not None:
            lib = (o.library or o.data.library).filepath
            raise FaceKeepError(f"'{o.name}' is linked from {lib} and cannot get a vertex group; "
                                "make it local (Object > Relations > Make Local) first")
        if o.override_library is not None and not o.data.is_editable:
            raise FaceKeepError(f"'{o.name}' is a library override whose mesh cannot be edited")
    return objs


def evaluated_arrays(obj, depsgraph, normals=False):
    """World-space positions (N, 3) float32, triangles (T, 3) int32 and local positions of an
    evaluated object; with normals=True also world-space vertex normals (N, 3)."""
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    try:
        n = len(me.vertices)
        co = np.empty(n * 3, np.float32)
        me.vertices.foreach_get("co", co)
        me.calc_loop_triangles()
        tris = np.empty(len(me.loop_triangles) * 3, np.int32)
        me.loop_triangles.foreach_get("vertices", tris)
        if normals:
            no = np.empty(n * 3, np.float32)
            me.vertices.foreach_get("normal", no)
    finally:
        ev.to_mesh_clear()
    m = np.array(ev.matrix_world, np.float64)
    world = (co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
    out = (world, tris.reshape(-1, 3), co.reshape(-1, 3))
    if normals:
        out += ((no.reshape(-1, 3) @ m[:3, :3].T).astype(np.float32),)
    return out


def world_arrays(objects):
    """Positions, normals and triangles of several evaluated objects, combined in world space."""
    dg = bpy.context.evaluated_depsgraph_get()
    pos, nor, tris, start = [], [], [], 0
    for o in objects:
        world, t, _, n = evaluated_arrays(o, dg, normals=True)
        pos.append(world)
        nor.append(n)
        tris.append(t + start)
        start += len(world)
    return np.concatenate(pos), np.concatenate(nor), np.concatenate(tris)


def nearest_map(original_local, evaluated_local):
    """For every original vertex, the nearest evaluated vertex (modifiers that change the count)."""
    from mathutils.kdtree import KDTree
    tree = KDTree(len(evaluated_local))
    for i, p in enumerate(evaluated_local.tolist()):
        tree.insert(p, i)
    tree.balance()
    return np.array([tree.find(p)[1] for p in original_local.tolist()], np.int64)


def read_character(context, objects):
    """Combined world-space arrays of the character and the Part list to map results back."""
    dg = context.evaluated_depsgraph_get()
    parts, pos, tris = [], [], []
    start = 0
    for o in objects:
        world, t, local = evaluated_arrays(o, dg)
        n_orig = len(o.data.vertices)
        part = Part(o, start, len(world), n_orig)
        if len(world) != n_orig and n_orig:
            orig = np.empty(n_orig * 3, np.float32)
            o.data.vertices.foreach_get("co", orig)
            part.to_original = nearest_map(orig.reshape(-1, 3), local)
        parts.append(part)
        pos.append(world)
        tris.append(t + start)
        start += len(world)
    positions = np.concatenate(pos) if pos else np.zeros((0, 3), np.float32)
    triangles = np.concatenate(tris) if tris else np.zeros((0, 3), np.int32)
    if len(positions) == 0:
        raise FaceKeepError("the character's meshes have no vertices")
    if len(triangles) == 0:
        raise FaceKeepError("the character's meshes have no faces (only loose vertices or edges)")
    if not np.isfinite(positions).all():
        bad = parts[[i for i, p in enumerate(parts)
                     if not np.isfinite(positions[p.start:p.start + p.count]).all()][0]].obj.name
        raise FaceKeepError(f"'{bad}' has vertices with NaN or infinite coordinates")
    return parts, positions, triangles


def rendered_objects(context):
    """Objects the temporary render scene shows: everything visible and renderable, plus what
    deforms it (armatures), so the render matches the user's view."""
    out = []
    for o in context.view_layer.objects:
        if o.type in {'CAMERA', 'LIGHT', 'LIGHT_PROBE', 'SPEAKER'}:
            continue
        if o.type in RENDERABLE and (not o.visible_get() or o.hide_render):
            continue
        out.append(o)
    return out


def read_occluders(context, objects):
    dg = context.evaluated_depsgraph_get()
    pos, tris, start = [], [], 0
    for o in objects:
        if o.type not in RENDERABLE:
            continue
        try:
            world, t, _ = evaluated_arrays(o, dg)
        except RuntimeError:  # an object without geometry (an empty curve)
            continue
        if len(t) == 0 or not np.isfinite(world).all():
            continue
        pos.append(world)
        tris.append(t + start)
        start += len(world)
    if not pos:
        return None, None
    return np.concatenate(pos), np.concatenate(tris)


def split_weights(parts, weights):
    """Per object, the weights of its own (original) vertices."""
    out = []
    for p in parts:
        w = weights[p.start:p.start + p.count]
        if p.to_original is not None:
            w = w[p.to_original]
        out.append((p.obj, np.asarray(w, np.float32)))
    return out


def landmark_anchors(parts, positions, landmarks):
    """The landmarks (world positions as the detection saw the character: posed, deformed)
    tied to the mesh itself: per landmark the object, its nearest original vertex and the
    offset from it in object space. A LOD, made from the rest-pose mesh, puts them back on
    that vertex wherever the pose or the root had moved it."""
    pts = {k: v["position"] for k, v in (landmarks or {}).items() if isinstance(v, dict) and "position" in v}
    if not pts or not parts:
        return {}
    seen = []  # (part, where each original vertex was seen: world)
    for p in parts:
        if p.original_count == 0:
            continue
        idx = p.to_original if p.to_original is not None else np.arange(p.count)
        seen.append((p, positions[p.start + idx]))
    out = {}
    for name, pos in pts.items():
        pos = np.asarray(pos, np.float64)
        best = None
        for p, world in seen:
            d = np.einsum("ij,ij->i", world - pos, world - pos)
            v = int(np.argmin(d))
            if best is None or d[v] < best[0]:
                best = (float(d[v]), p, v, world[v])
        _, p, v, at = best
        m = np.array(p.obj.matrix_world, np.float64)
        offset = np.linalg.solve(m[:3, :3], pos - at) if abs(np.linalg.det(m[:3, :3])) > 0 else np.zeros(3)
        out[name] = {"object": p.obj.name, "vertex": v, "offset": [float(x) for x in offset]}
    return out
