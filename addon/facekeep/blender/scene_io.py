"""Reading the character and its occluders out of the scene as world-space arrays."""
import dataclasses

import bpy
import numpy as np

from ..core.errors import FaceKeepError
from ..core.formats import LodLink
from ..core.results import landmark_positions

RENDERABLE = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}
WORLD_LIMIT = 1e17  # the largest coordinate the native core takes (native/src/check.h)


@dataclasses.dataclass
class Part:
    """One character object: where its vertices sit in the combined arrays, and how its
    evaluated vertices map back onto its own (original) vertices."""
    obj: bpy.types.Object
    start: int
    count: int                    # evaluated vertices
    original_count: int
    to_original: np.ndarray = None  # (original_count,) evaluated index per original vertex; None = identity


def world_scale(obj):
    """The largest scale of obj's world matrix (in float64: mathutils' own to_scale overflows
    past 1e19 and underflows below 1e-19)."""
    m = np.array(obj.matrix_world, np.float64)[:3, :3]
    return float(np.linalg.norm(m, axis=0).max())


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
    objs = [o for o in objs if o.type == 'MESH' and (names or LodLink.PROPERTY not in o)]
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


def surface_distances(points, positions, triangles):
    """Each point's distance to the nearest point of the triangles (mathutils' BVH tree)."""
    from mathutils.bvhtree import BVHTree
    tree = BVHTree.FromPolygons(np.asarray(positions, float).tolist(), np.asarray(triangles, int).tolist())
    out = np.empty(len(points))
    for i, p in enumerate(np.asarray(points, float).tolist()):
        hit = tree.find_nearest(p)
        out[i] = hit[3] if hit[0] is not None else np.inf
    return out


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
        bad = [p for p in parts if not np.isfinite(positions[p.start:p.start + p.count]).all()][0].obj
        if np.isfinite(np.array([v.co[:] for v in bad.data.vertices[:1000]])).all():
            raise FaceKeepError(f"'{bad.name}' is scaled {world_scale(bad):.3g}: its vertices "
                                "in the world are too large for a number (infinite); apply a smaller scale")
        raise FaceKeepError(f"'{bad.name}' has vertices with NaN or infinite coordinates")
    # an object most of which lies beyond what the core takes (a stray vertex out there is an
    # outlier the detection leaves out, and says so)
    reach = [(p, float(np.median(np.abs(positions[p.start:p.start + p.count]).max(axis=1)))) for p in parts if p.count]
    big = [(p, r) for p, r in reach if r > WORLD_LIMIT]
    if big:
        o, r = big[0][0].obj, big[0][1]
        raise FaceKeepError(f"'{o.name}' (scaled {world_scale(o):.3g}) lies {r:.3g} units from the origin, beyond "
                            f"the {WORLD_LIMIT:.0e} FaceKeep's core takes; apply a smaller scale or move it nearer "
                            "the origin")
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
    pts = landmark_positions(landmarks)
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


def _deformed_by_armature(o):
    if any(m.type == 'ARMATURE' and m.object is not None for m in o.modifiers):
        return True
    p = o
    while p.parent is not None:  # parented to an armature (or to one of its bones)
        if p.parent.type == 'ARMATURE':
            return True
        p = p.parent
    return False


def _world_box(o):
    m = np.array(o.matrix_world, np.float64)
    c = np.array([v[:] for v in o.bound_box], np.float64) @ m[:3, :3].T + m[:3, 3]
    return c.min(axis=0), c.max(axis=0)


def character_groups(objects):
    """The candidates for the character among a file's mesh objects, when nobody said which:
    ([group of objects, ...] to try in order, {object name: why it is not the character}).

    A mesh without faces (loose points) or hidden from render is never the character. When
    meshes are rigged (an Armature modifier or an armature above them), the rigged ones are the
    character and the rest are props. Otherwise the meshes fall into groups that touch in space (their boxes
    meet: a body, its head, eyes, hair and clothes do; a prop standing apart does not), lightest
    first (by faces): one dense prop can no longer make the character a small part of every
    view."""
    left_out, meshes = {}, []
    for o in objects:
        if o.type != 'MESH':
            continue
        if len(o.data.polygons) == 0:
            left_out[o.name] = "no faces (loose points or edges only)"
        elif o.hide_render:
            left_out[o.name] = "hidden from render (a helper, such as a rig's collision box)"
        else:
            meshes.append(o)
    if not meshes:
        return [], left_out
    rigged = [o for o in meshes if _deformed_by_armature(o)]
    if rigged:
        for o in meshes:
            if o not in rigged:
                left_out[o.name] = "not rigged, while the character is (a prop)"
        return [rigged], left_out
    boxes = [_world_box(o) for o in meshes]
    parent = list(range(len(meshes)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for i in range(len(meshes)):
        for j in range(i + 1, len(meshes)):
            (a0, a1), (b0, b1) = boxes[i], boxes[j]
            if np.all(a0 <= b1) and np.all(b0 <= a1):
                parent[root(i)] = root(j)
    groups = {}
    for i, o in enumerate(meshes):
        groups.setdefault(root(i), []).append(o)
    # the lightest first: a render costs about its triangles, so the props screened before the
    # character (batch.detect_character) cost no more than it each, however dense the rest is
    ordered = sorted(groups.values(), key=lambda g: sum(len(o.data.polygons) for o in g))
    return ordered, left_out
