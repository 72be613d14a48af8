"""Make LODs (object.facekeep_make_lods) and `detect --lods`: names, triangle counts within
5 % of the ratio, and what a kept vertex carries over bit for bit (vertex groups, shape-key
offsets, a custom attribute; its UVs where it kept its place, else read where it moved to);
the Armature modifier still deforms the LOD with the same pose; re-running replaces the LODs;
bad ratios and a missing face group are clear errors; the batch flag writes the LODs into the
.blend and the glb."""
import json
import math
import os
import subprocess
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

from facekeep.blender import lod, write  # noqa: E402

RATIOS = (0.5, 0.25, 0.1)


def character():
    """A rigged, UV-mapped, shape-keyed head on a body: 2 objects, an armature with two bones."""
    bpy.ops.wm.read_homefile(use_empty=True)
    fkt.register()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.12, location=(0, 0, 1.6))
    head = bpy.context.active_object
    head.name = "Head"
    bpy.ops.mesh.primitive_cylinder_add(vertices=48, radius=0.2, depth=1.2, location=(0, 0, 0.8))
    body = bpy.context.active_object
    body.name = "Body"
    bpy.ops.object.select_all(action='DESELECT')
    bpy.ops.object.armature_add(location=(0, 0, 0))
    arm = bpy.context.active_object
    bpy.ops.object.mode_set(mode='EDIT')
    root = arm.data.edit_bones[0]
    root.name, root.head, root.tail = "Spine", (0, 0, 0.2), (0, 0, 1.4)
    neck = arm.data.edit_bones.new("Neck")
    neck.head, neck.tail, neck.parent = (0, 0, 1.4), (0, 0, 1.8), root
    bpy.ops.object.mode_set(mode='OBJECT')
    for o, bone in ((head, "Neck"), (body, "Spine")):
        o.parent = arm
        m = o.modifiers.new("Armature", 'ARMATURE')
        m.object = arm
        vg = o.vertex_groups.new(name=bone)
        vg.add(list(range(len(o.data.vertices))), 1.0, 'REPLACE')
        co = np.empty(len(o.data.vertices) * 3, np.float32)
        o.data.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        # a weight that varies per vertex, to see each kept vertex keep its own
        other = o.vertex_groups.new(name="Detail")
        for i in range(len(co)):
            other.add([i], float(i % 97) / 96.0, 'REPLACE')
        a = o.data.attributes.new("orig_index", 'INT', 'POINT')
        a.data.foreach_set("value", np.arange(len(co), dtype=np.int32))
        o.shape_key_add(name="Basis")
        k = o.shape_key_add(name="Puff")
        k.data.foreach_set("co", (co * 1.1).ravel())
        o.data.uv_layers.new(name="UVMap")
    # the "face": the front of the head
    hco = np.array([v.co for v in head.data.vertices])
    write.set_group(head, "FaceKeep", np.clip(-hco[:, 1] / 0.12, 0, 1).astype(np.float32))
    write.set_group(body, "FaceKeep", np.zeros(len(body.data.vertices), np.float32))
    bpy.ops.object.select_all(action='DESELECT')
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    return arm, head, body


def triangles(me):
    me.calc_loop_triangles()
    return len(me.loop_triangles)


def check_uvs(src, dst, orig):
    """A LOD corner of a vertex that kept its place has a UV that vertex has in the original; one
    of a vertex that moved (off UV seams) has the UV of the original surface where it is now
    (Blender's own BVH nearest point, UVs interpolated there), not its own, which would drag the
    texture along."""
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree
    from mathutils.geometry import barycentric_transform
    src_me, dst_me = src.data, dst.data
    suv = np.empty(len(src_me.loops) * 2, np.float32)
    src_me.uv_layers[0].data.foreach_get("uv", suv)
    suv = suv.reshape(-1, 2)
    svert = np.empty(len(src_me.loops), np.int64)
    src_me.loops.foreach_get("vertex_index", svert)
    have = {(int(v), float(u), float(w)) for v, (u, w) in zip(svert, suv)}
    duv = np.empty(len(dst_me.loops) * 2, np.float32)
    dst_me.uv_layers[0].data.foreach_get("uv", duv)
    duv = duv.reshape(-1, 2)
    dvert = np.empty(len(dst_me.loops), np.int64)
    dst_me.loops.foreach_get("vertex_index", dvert)
    sco = np.array([v.co[:] for v in src_me.vertices])
    dco = np.array([v.co[:] for v in dst_me.vertices])
    moved = np.any(dco != sco[orig], axis=1)
    bad = sum((int(orig[v]), float(u), float(w)) not in have for v, (u, w) in zip(dvert, duv) if not moved[v])
    fkt.check(bad == 0, f"{dst.name}: {bad} corners of unmoved vertices with a UV their vertex never had")
    src_me.calc_loop_triangles()
    tree = BVHTree.FromPolygons([Vector(c) for c in sco], [tuple(t.vertices) for t in src_me.loop_triangles])
    # vertices with one UV in the original (on no seam: the nearest point may be of another
    # island for a seam vertex's other UVs, and FaceKeep reads each in its own island)
    one_uv = np.array([len(set(map(tuple, suv[svert == i]))) == 1 for i in range(len(sco))])
    near, own, count = 0, 0, 0
    for li, v in enumerate(dvert):
        if not moved[v] or not one_uv[orig[v]]:
            continue
        loc, _, ti, _ = tree.find_nearest(Vector(dco[v]))
        lt = src_me.loop_triangles[ti]
        corners = [Vector(sco[i]) for i in lt.vertices]
        uvs = [Vector((*suv[lp], 0.0)) for lp in lt.loops]
        want = np.array(barycentric_transform(loc, *corners, *uvs)[:2])
        mine = suv[svert == orig[v]]  # the UVs the vertex has in the original
        count += 1
        near += np.abs(duv[li] - want).max() < 2e-3
        own += np.abs(mine - want).max(axis=1).min() < 2e-3
    fkt.check(near >= 0.9 * count, f"{dst.name}: {near} of {count} moved corners off seams read their UV where they "
                                   f"are now ({own} would with their own)")
    return count


def test_names_counts_and_carried_data():
    arm, head, body = character()
    res = bpy.ops.object.facekeep_make_lods()
    fkt.check(res == {'FINISHED'}, f"operator: {res}")
    coll = bpy.data.collections.get("Armature LODs")
    fkt.check(coll is not None and len(coll.objects) == 6, f"the LOD collection: {[c.name for c in bpy.data.collections]}")
    total = triangles(head.data) + triangles(body.data)
    checked_uvs = 0
    for k, ratio in enumerate(RATIOS, start=1):
        lods = [bpy.data.objects.get(lod.lod_name(o.name, k)) for o in (head, body)]
        fkt.check(all(lods), f"LOD{k} objects exist: {[o.name for o in bpy.data.objects]}")
        if not all(lods):
            continue
        n = sum(triangles(o.data) for o in lods)
        fkt.check(abs(n - ratio * total) <= 0.05 * ratio * total, f"LOD{k}: {n} triangles for ratio {ratio} of {total}")
        for src, dst in zip((head, body), lods):
            orig = np.empty(len(dst.data.vertices), np.int32)
            dst.data.attributes["orig_index"].data.foreach_get("value", orig)
            # groups: same names, each kept vertex its own weights
            fkt.check([g.name for g in dst.vertex_groups] == [g.name for g in src.vertex_groups],
                      f"{dst.name}: groups {[g.name for g in dst.vertex_groups]}")
            sw = write.group_weights(src, "Detail")
            dw = write.group_weights(dst, "Detail")
            fkt.check(np.array_equal(sw[orig], dw), f"{dst.name}: Detail weights differ on kept vertices")
            # shape keys: the same offset from the basis per kept vertex
            keys = dst.data.shape_keys
            fkt.check(keys is not None and [b.name for b in keys.key_blocks] == ["Basis", "Puff"],
                      f"{dst.name}: shape keys")
            if keys is not None:
                def offset(me, name, count):
                    a, b = np.empty(count * 3, np.float32), np.empty(count * 3, np.float32)
                    me.shape_keys.key_blocks[name].data.foreach_get("co", a)
                    me.shape_keys.key_blocks["Basis"].data.foreach_get("co", b)
                    return (a - b).reshape(-1, 3)
                so = offset(src.data, "Puff", len(src.data.vertices))[orig]
                do = offset(dst.data, "Puff", len(dst.data.vertices))
                fkt.check(np.abs(so - do).max() < 1e-6, f"{dst.name}: Puff offsets differ by {np.abs(so - do).max()}")
            checked_uvs += check_uvs(src, dst, orig)
            fkt.check(dst.parent == src.parent and any(m.type == 'ARMATURE' and m.object == arm for m in dst.modifiers),
                      f"{dst.name}: parent / Armature modifier not carried")
            fkt.check(write.MODIFIER_NAME not in dst.modifiers and "facekeep" not in dst, f"{dst.name}: FaceKeep data copied")
    fkt.check(checked_uvs > 0, "no moved vertex off the UV seams to check")  # the head's: hundreds per LOD
    # the face gets more of the head's budget than a plain simplification gives it
    lod3 = bpy.data.objects[lod.lod_name("Head", 3)]
    orig = np.empty(len(lod3.data.vertices), np.int32)
    lod3.data.attributes["orig_index"].data.foreach_get("value", orig)
    front = np.array([head.data.vertices[i].co.y < 0 for i in orig])
    fkt.check(front.mean() > 0.6, f"Head_LOD3: {front.mean():.2f} of its vertices on the face side")


def test_seams_and_sharp_edges_survive_on_kept_edges():
    arm, head, body = character()
    flagged = {}
    for o, field in ((head, "use_seam"), (body, "use_edge_sharp")):
        co = np.array([v.co for v in o.data.vertices])
        for e in o.data.edges:  # a meridian of seams on the head, a ring of sharp edges on the body
            a, b = e.vertices
            on = (abs(co[a, 0]) < 1e-6 and abs(co[b, 0]) < 1e-6) if o is head else abs(co[a, 2] - co[b, 2]) < 1e-6 and co[a, 2] > 0
            setattr(e, field, bool(on))
        flagged[o.name] = {tuple(sorted(e.vertices)) for e in o.data.edges if getattr(e, field)}
        fkt.check(flagged[o.name], f"{o.name}: no {field} edge to carry")
    fkt.check(bpy.ops.object.facekeep_make_lods() == {'FINISHED'}, "operator")
    carried = 0
    for src, field in ((head, "use_seam"), (body, "use_edge_sharp")):
        for k in range(1, len(RATIOS) + 1):
            dst = bpy.data.objects[lod.lod_name(src.name, k)]
            orig = np.empty(len(dst.data.vertices), np.int32)
            dst.data.attributes["orig_index"].data.foreach_get("value", orig)
            for e in dst.data.edges:
                pair = tuple(sorted(int(orig[v]) for v in e.vertices))
                want = pair in flagged[src.name]
                fkt.check(getattr(e, field) == want, f"{dst.name}: edge {pair} {field} {getattr(e, field)}, the source's {want}")
                fkt.check(not e.use_seam or field == "use_seam", f"{dst.name}: edge {pair} got a seam")
                carried += want
    fkt.check(carried > 0, "no flagged edge survived to be checked")


def test_armature_deforms_the_lod():
    arm, head, body = character()
    bpy.ops.object.facekeep_make_lods()
    lod1 = bpy.data.objects[lod.lod_name("Head", 1)]
    pb = arm.pose.bones["Neck"]
    pb.rotation_mode = 'XYZ'
    pb.rotation_euler = (math.radians(40), 0, 0)
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()

    def world(o):
        ev = o.evaluated_get(dg)
        me = ev.to_mesh()
        co = np.array([ev.matrix_world @ v.co for v in me.vertices])
        ev.to_mesh_clear()
        return co
    orig = np.empty(len(lod1.data.vertices), np.int32)
    lod1.data.attributes["orig_index"].data.foreach_get("value", orig)
    rest = np.array([lod1.matrix_world @ v.co for v in lod1.data.vertices])
    posed = world(lod1)
    src_rest = np.array([head.matrix_world @ v.co for v in head.data.vertices])[orig]
    src_posed = world(head)[orig]
    # the same rigid rotation: each kept vertex moves as its original does (up to its own LOD offset)
    fkt.check(np.linalg.norm(posed - rest, axis=1).max() > 0.05, "the posed LOD did not move")
    moved = (posed - rest) - (src_posed - src_rest)
    fkt.check(np.abs(moved).max() < 0.02, f"LOD and original move differently: {np.abs(moved).max():.4f}")


def test_rerun_replaces():
    arm, head, body = character()
    bpy.ops.object.facekeep_make_lods()
    before = sorted(o.name for o in bpy.data.objects)
    bpy.context.scene.facekeep.lod_ratios = "0.3"
    bpy.ops.object.facekeep_make_lods()
    names = sorted(o.name for o in bpy.data.objects if "_LOD" in o.name)
    fkt.check(names == ["Body_LOD1", "Head_LOD1"], f"after re-running with one ratio: {names} (before {before})")
    fkt.check(not any(n.endswith(".001") for n in (o.name for o in bpy.data.objects)), "duplicate names")


def cancelled_with(text):
    """Run Make LODs; True when it stopped with an error report holding text (in the background
    an operator's error report comes back as a RuntimeError)."""
    try:
        res = bpy.ops.object.facekeep_make_lods()
    except RuntimeError as exc:
        return text in str(exc) and "Traceback" not in str(exc)
    return res == {'CANCELLED'} and text is None


def test_repeated_triangles_keep_the_custom_normals():
    """A LOD whose triangles repeat one over the same three vertices, or repeat a vertex (the
    vertex subset makes both where an input has vertices split at one position), still gets its
    custom normals: those triangles are dropped before the mesh is built, so every corner keeps
    its original corner's normal (the UFO:AI female head's 0.5 LOD lost them and rendered
    faceted)."""
    from facekeep.blender import compat
    bpy.ops.wm.read_homefile(use_empty=True)
    fkt.register()
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2, radius=1.0)
    obj = bpy.context.active_object
    me = obj.data
    for p in me.polygons:
        p.use_smooth = False  # faces flagged flat, shaded smooth by custom normals (as imported game heads)
    if hasattr(me, "use_auto_smooth"):
        me.use_auto_smooth = True
    co = np.array([v.co[:] for v in me.vertices])
    me.normals_split_custom_set([tuple(co[lp.vertex_index] / np.linalg.norm(co[lp.vertex_index])) for lp in me.loops])
    want = compat.corner_normals(me)
    w = lod.wedges(me)
    n = len(w.triangles)
    tris = np.vstack([w.triangles, w.triangles[:1], w.triangles[1:2, [0, 0, 1]]])  # a repeat, a repeated vertex
    source = np.r_[np.arange(n), 0, 1]
    new, kept = lod.build_lod_mesh(obj, w, tris, w.positions, "Repeats", source)
    fkt.check(len(new.polygons) == n, f"{len(new.polygons)} faces for {n} distinct triangles")
    fkt.check(new.has_custom_normals, "the LOD has no custom normals")
    got = compat.corner_normals(new)
    lv = np.array([kept[lp.vertex_index] for lp in new.loops])
    expect = co[lv] / np.linalg.norm(co[lv], axis=1, keepdims=True)
    fkt.check(np.abs(got - expect).max() < 1e-3, f"corner normals off by {np.abs(got - expect).max():.4f}")
    fkt.check(np.abs(want - co[[lp.vertex_index for lp in me.loops]] / np.linalg.norm(
        co[[lp.vertex_index for lp in me.loops]], axis=1, keepdims=True)).max() < 1e-3, "the source's normals are smooth")


def test_bad_input_is_a_clear_error():
    arm, head, body = character()
    bpy.context.scene.facekeep.lod_ratios = "0.5,2"
    fkt.check(cancelled_with("between 0 and 1"), "ratio 2")
    bpy.context.scene.facekeep.lod_ratios = "0.5"
    head.vertex_groups.remove(head.vertex_groups["FaceKeep"])
    fkt.check(cancelled_with("run Detect Face first"), "no face group")
    fkt.check(not any("_LOD" in o.name for o in bpy.data.objects), "LODs made anyway")


def test_hostile_meshes_are_clear_errors_or_lods():
    """An object scaled to 0 and one with a NaN vertex stop Make LODs with an error naming the
    object (a LinAlgError / the native ValueError before), leaving no LOD and the input as it
    was; one triangle at 0.5 keeps its triangle; a two-triangle card the shared budget leaves
    nothing at 0.02 is listed as dropped, and the others still get their LODs."""
    for case in ("zero scale", "nan"):
        bpy.ops.wm.read_homefile(use_empty=True)
        fkt.register()
        bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
        obj = bpy.context.active_object
        obj.name = "Odd"
        obj.vertex_groups.new(name="FaceKeep")
        if case == "zero scale":
            obj.scale = (1.0, 0.0, 1.0)
        else:
            obj.data.vertices[3].co = (float("nan"), 0.0, 0.0)
        bpy.context.view_layer.update()
        before = len(obj.data.vertices)
        fkt.check(cancelled_with("Odd: "), f"{case}: a clear error naming the object")
        fkt.check(not any("_LOD" in o.name for o in bpy.data.objects), f"{case}: LODs made anyway")
        fkt.check(len(obj.data.vertices) == before and "FaceKeep" in obj.vertex_groups, f"{case}: the input changed")
    bpy.ops.wm.read_homefile(use_empty=True)
    fkt.register()
    me = bpy.data.meshes.new("One")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    one = bpy.data.objects.new("One", me)
    bpy.context.collection.objects.link(one)
    report = lod.make_lods(bpy.context, [one], (0.5,), "FaceKeep")
    fkt.check(report.ratios[0].objects == ["One_LOD1"] and len(bpy.data.objects["One_LOD1"].data.polygons) == 1,
              f"one triangle at 0.5: {report.ratios}")
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32)
    body = bpy.context.active_object
    body.name = "Body"
    bpy.ops.mesh.primitive_plane_add(size=0.1, location=(0, -1.2, 0))
    card = bpy.context.active_object
    card.name = "Card"
    report = lod.make_lods(bpy.context, [body, card], (0.5, 0.02), "FaceKeep")
    r1, r2 = report.ratios
    fkt.check(r1.objects == ["Body_LOD1", "Card_LOD1"] and r1.dropped == [], f"at 0.5: {r1}")
    fkt.check(r2.objects == ["Body_LOD2"] and r2.dropped == ["Card"], f"at 0.02: {r2}")
    notes = lod.report_notes(report)
    fkt.check(any("no triangles were left for Card" in n for n in notes), f"the dropped card is a note: {notes}")


def test_a_ratio_the_seams_do_not_allow_is_said():
    """A grid whose every quad is its own UV island (every edge a UV seam, as on some game
    meshes): the simplifier stops above the target rather than open a seam, the report keeps
    both counts and the note says so; the LOD is made all the same."""
    bpy.ops.wm.read_homefile(use_empty=True)
    fkt.register()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=10, y_subdivisions=10)
    grid = bpy.context.active_object
    grid.name = "Tiles"
    uv = grid.data.uv_layers.active.data
    for poly in grid.data.polygons:
        for k, li in enumerate(poly.loop_indices):
            uv[li].uv = (poly.index + (k in (1, 2)) * 0.5, (k in (2, 3)) * 0.5)
    report = lod.make_lods(bpy.context, [grid], (0.1,), "FaceKeep")
    r = report.ratios[0]
    fkt.check(r.target_triangles == round(0.1 * r.input_triangles) and r.triangles > r.target_triangles,
              f"stopped above the target: {r.triangles} of {r.target_triangles}")
    notes = lod.report_notes(report)
    fkt.check(any("stopped at" in n and str(r.target_triangles) in n for n in notes), f"said: {notes}")
    fkt.check(r.objects == ["Tiles_LOD1"], f"the LOD is made: {r.objects}")


def test_batch_flag():
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(fkt.SAMPLES, "victim.blend")
        out = os.path.join(tmp, "out")
        cmd = [bpy.app.binary_path, "--background", "--factory-startup", "--disable-autoexec", "--python",
               os.path.join(fkt.ROOT, "addon", "cli.py"), "--", "detect", src, "--output-dir", out,
               "--lods", "0.5,0.25,0.1", "--export", "glb", "--max-level", "0", "--resolution", "256",
               "--no-refine"]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        fkt.check(p.returncode == 0, f"detect --lods: exit {p.returncode}: {p.stderr[-800:]}")
        report = json.load(open(os.path.join(out, "victim.report.json")))
        fkt.check([r["ratio"] for r in report["lods"]["ratios"]] == [0.5, 0.25, 0.1], f"report: {report.get('lods')}")
        bpy.ops.wm.open_mainfile(filepath=os.path.join(out, "victim.blend"))
        names = sorted(o.name for o in bpy.data.objects if o.type == 'MESH')
        fkt.check(names == ["Victim", "Victim_LOD1", "Victim_LOD2", "Victim_LOD3"], f"objects in the .blend: {names}")
        bpy.ops.wm.read_homefile(use_empty=True)
        from facekeep.blender.compat import fix_numpy_bool
        fix_numpy_bool()  # Debian's glTF importer uses np.bool, gone in NumPy 1.24
        bpy.ops.import_scene.gltf(filepath=os.path.join(out, "victim.glb"))
        got = sorted(o.name for o in bpy.data.objects if o.type == 'MESH')
        fkt.check(got == names, f"meshes in the glb: {got}")
        bad = subprocess.run(cmd[:-7] + ["--lods", "0,0.5"], capture_output=True, text=True, timeout=300)
        fkt.check(bad.returncode == 2 and "--lods" in bad.stderr, f"--lods 0,0.5: exit {bad.returncode} {bad.stderr[-300:]}")


fkt.run_tests(globals())
