"""LODs as careless or hostile input makes them (issue 26): a posed, moved rig keeps its face
core; `detect --lods` on FaceKeep's own output; bound deformers are left off and said; long
object names; duplicate faces; a mesh far from the origin; what a Subdivision really keeps."""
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
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core import lod as core_lod  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

FAST = ["--no-refine", "--max-level", "0", "--resolution", "256"]


def empty():
    bpy.ops.wm.read_homefile(use_empty=True)
    fkt.register()


def sphere(name, radius=1.0, location=(0, 0, 0), segments=32):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=segments // 2, radius=radius,
                                         location=location)
    o = bpy.context.active_object
    o.name = name
    return o


def world_vertices(o):
    co = np.array([v.co[:] for v in o.data.vertices], np.float64)
    m = np.array(o.matrix_world, np.float64)
    return co @ m[:3, :3].T + m[:3, 3]


def test_a_posed_moved_rig_keeps_its_face_core():
    """Detect Face on a character posed by its armature, whose root is moved and turned, finds
    the landmarks where the posed face is; Make LODs works on the rest-pose mesh and must find
    them there (the eyes-nose-mouth core and the head level), as on the unposed character."""
    fkt.open_sample("victim")
    meshes = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    rest = DetectJob(bpy.context, Settings(), objects=meshes).run(report=lambda m: None)
    want = {k: np.asarray(v["position"]) for k, v in rest.metrics.landmarks.items()}
    eyes = float(np.linalg.norm(want["right_eye"] - want["left_eye"]))
    fkt.check(len(want) >= 4 and eyes > 0, f"the unposed victim's landmarks ({sorted(want)})")
    mw0 = np.array(meshes[0].matrix_world, np.float64)
    lo = np.min([world_vertices(o).min(axis=0) for o in meshes], axis=0)
    hi = np.max([world_vertices(o).max(axis=0) for o in meshes], axis=0)
    bpy.ops.object.select_all(action='DESELECT')
    bpy.ops.object.armature_add(location=(0, 0, 0))
    arm = bpy.context.active_object
    bpy.ops.object.mode_set(mode='EDIT')
    bone = arm.data.edit_bones[0]
    bone.name, bone.head, bone.tail = "Root", (0, 0, lo[2]), (0, 0, hi[2])
    bpy.ops.object.mode_set(mode='OBJECT')
    for o in meshes:
        o.parent = arm
        o.matrix_parent_inverse = arm.matrix_world.inverted()
        m = o.modifiers.new("Armature", 'ARMATURE')
        m.object = arm
        o.vertex_groups.new(name="Root").add(list(range(len(o.data.vertices))), 1.0, 'REPLACE')
    arm.location = (3.0, -2.0, 0.5)  # the root moved and turned
    arm.rotation_euler = (0, 0, math.radians(40))
    pb = arm.pose.bones["Root"]
    pb.rotation_mode = 'XYZ'
    pb.rotation_euler = (math.radians(15), 0, math.radians(-25))  # and the body posed
    bpy.context.view_layer.update()
    posed = DetectJob(bpy.context, Settings(), objects=meshes).run(report=lambda m: None)
    fkt.check(posed.status == "ok", f"the posed victim's face is found ({posed.message})")
    seen = np.asarray(posed.metrics.landmarks["nose_tip"]["position"])
    # where the unposed landmarks are now on the rest-pose mesh: carried along by the moved root
    carry = np.array(meshes[0].matrix_world, np.float64) @ np.linalg.inv(mw0)
    want = {k: carry[:3, :3] @ v + carry[:3, 3] for k, v in want.items()}
    fkt.check(np.linalg.norm(seen - want["nose_tip"]) > 2 * eyes, "the posed landmarks are elsewhere in the world")
    got = lod._landmarks(meshes)
    far = max(float(np.linalg.norm(np.asarray(got[k]["position"]) - want[k])) for k in want if k in got)
    # (two detections from other views of the same face agree to a fraction of an eye distance;
    # the posed world positions are tens of eye distances away)
    fkt.check(set(want) <= set(got) and far < 0.5 * eyes,
              f"Make LODs finds them on the rest-pose mesh (farthest {far / eyes:.3f} eye distances off)")
    pos = np.concatenate([world_vertices(o) for o in meshes])
    core = core_lod.core_weights(pos, got)
    fkt.check(int((core >= 1).sum()) > 0 and abs(int((core >= 1).sum()) - int(
        (core_lod.core_weights(pos, {k: {"position": v} for k, v in want.items()}) >= 1).sum())) <= 3,
        f"the eyes-nose-mouth core is there ({int((core >= 1).sum())} vertices)")
    report = lod.make_lods(bpy.context, meshes, (0.25,), "FaceKeep")
    fkt.check(report.ratios[0].objects, "LODs of the posed character are made")


def test_detect_lods_on_its_own_output():
    """Re-running is what batch users do: a .blend FaceKeep wrote (with its LODs) is a valid
    input of `detect --lods`; its LODs are not taken as the character and are replaced."""
    empty()
    sphere("Ball", segments=16)
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "ball.blend")
        bpy.ops.wm.save_as_mainfile(filepath=src)
        cli = os.path.join(fkt.ROOT, "addon", "cli.py")

        def detect(inp, out):
            return subprocess.run([bpy.app.binary_path, "--background", "--factory-startup", "--disable-autoexec",
                                   "--python", cli, "--", "detect", inp, "--output-dir", out, "--lods", "0.5,0.25",
                                   *FAST], capture_output=True, text=True, timeout=600)
        first = detect(src, os.path.join(tmp, "o1"))
        fkt.check(first.returncode == 0, f"first run (exit {first.returncode}: {first.stderr[-300:]})")
        again = detect(os.path.join(tmp, "o1", "ball.blend"), os.path.join(tmp, "o2"))
        fkt.check(again.returncode == 0 and "ReferenceError" not in again.stderr,
                  f"a run on FaceKeep's own output (exit {again.returncode}: {again.stderr[-400:]})")
        rep = json.load(open(os.path.join(tmp, "o2", "ball.report.json")))
        fkt.check(rep["status"] != "error" and rep["lods"]["objects"] == ["Ball"],
                  f"the character is the ball alone ({rep.get('message')}, {rep.get('lods', {}).get('objects')})")
        bpy.ops.wm.open_mainfile(filepath=os.path.join(tmp, "o2", "ball.blend"))
        names = sorted(o.name for o in bpy.data.objects)
        fkt.check(names == ["Ball", "Ball_LOD1", "Ball_LOD2"], f"the LODs are replaced, not doubled ({names})")


def test_bound_deformers_are_left_off_and_said():
    """A Surface Deform and a Corrective Smooth bound on the original hold bind data of its
    vertices, which no longer fits a LOD: they are left off the LODs and the report says so; an
    unbound one stays."""
    empty()
    target = sphere("Cage", radius=1.2, segments=16)
    body = sphere("Body", segments=32)
    sd = body.modifiers.new("Skin", 'SURFACE_DEFORM')
    sd.target = target
    cs = body.modifiers.new("Smooth", 'CORRECTIVE_SMOOTH')
    cs.rest_source = 'BIND'
    free = body.modifiers.new("Free", 'CORRECTIVE_SMOOTH')  # rest from the original coordinates: no bind
    bpy.context.view_layer.objects.active = body
    with bpy.context.temp_override(object=body, active_object=body):
        bpy.ops.object.surfacedeform_bind(modifier="Skin")
        bpy.ops.object.correctivesmooth_bind(modifier="Smooth")
    fkt.check(sd.is_bound and cs.is_bind, "the original's modifiers are bound")
    report = lod.make_lods(bpy.context, [body], (0.5,), "FaceKeep")
    mods = [m.name for m in bpy.data.objects["Body_LOD1"].modifiers]
    fkt.check(mods == [free.name], f"the LOD keeps only the unbound one ({mods})")
    notes = lod.report_notes(report)
    fkt.check(any("Skin" in n and "Smooth" in n and "bound" in n for n in notes), f"and it is said: {notes}")


def test_long_object_names():
    """A 60-63 character name: `<name>_LOD<k>` is shortened predictably (never cut by Blender,
    no .001), and a re-run replaces the LODs instead of adding more; LODs are found by their
    link, not by their names."""
    empty()
    long = "Character_" + "x" * 53  # 63 characters, Blender's longest name
    o = sphere(long, segments=16)
    fkt.check(o.name == long, f"the test's name is kept by Blender ({len(o.name)})")
    for run in range(2):
        report = lod.make_lods(bpy.context, [o], (0.5, 0.25), "FaceKeep")
        made = report.ratios[0].objects + report.ratios[1].objects
        lods = sorted(x.name for x in bpy.data.objects if "facekeep_lod" in x)
        fkt.check(len(lods) == 2 and all(len(n.encode()) <= 63 and "." not in n for n in lods) and
                  sorted(made) == lods and all(n.endswith(("_LOD1", "_LOD2")) for n in lods),
                  f"run {run + 1}: two LODs named within 63 bytes ({lods})")
    bpy.data.objects[lods[0]].name = "Renamed by the artist"
    lod.make_lods(bpy.context, [o], (0.5, 0.25), "FaceKeep")
    lods = sorted(x.name for x in bpy.data.objects if "facekeep_lod" in x)
    fkt.check(len(lods) == 2, f"a renamed LOD is still found and replaced ({lods})")


def test_duplicate_faces():
    """Every face repeated, once exactly and once reversed (a double-sided card): the repeats are
    left out and said, and the LOD reaches its ratio instead of stopping at once."""
    empty()
    o = sphere("Double", segments=32)
    me = o.data
    co = [v.co[:] for v in me.vertices]
    faces = [tuple(p.vertices) for p in me.polygons]
    for label, extra in (("exact", faces), ("reversed", [f[::-1] for f in faces])):
        dup = bpy.data.meshes.new("Dup")
        dup.from_pydata(co, [], faces + extra)
        o.data = dup
        distinct = sum(len(f) - 2 for f in faces)
        report = lod.make_lods(bpy.context, [o], (0.5,), "FaceKeep")
        r = report.ratios[0]
        fkt.check(r.triangles <= 0.55 * distinct, f"{label} copies: {r.triangles} of {distinct} distinct kept")
        fkt.check(r.duplicate_triangles == distinct and any("repeat" in n for n in report.notes),
                  f"{label} copies are said ({lod.report_notes(report)})")


def _radial_error(o_lod, centre, radius):
    w = world_vertices(o_lod)
    return float(np.abs(np.linalg.norm(w - centre, axis=1) - radius).mean() / radius)


def test_a_mesh_far_from_the_origin():
    """A small sphere 1e5 units from the origin: its LODs are as good as at the origin (the
    character is simplified relative to its own centre)."""
    errors = {}
    for d in (0.0, 1e5, 1e6):
        empty()
        o = sphere("Far", radius=0.1, location=(d, 0, 0), segments=48)
        lod.make_lods(bpy.context, [o], (0.25,), "FaceKeep")
        errors[d] = _radial_error(bpy.data.objects["Far_LOD1"], np.array([d, 0, 0]), 0.1)
    # 1e6 away float32 holds a vertex only to 1/16 unit, more than the sphere's radius: Blender's
    # own mesh cannot be finer than that, so only 1e5 is compared
    fkt.check(errors[1e5] <= 2 * errors[0.0] + 1e-4,
              f"LOD error 1e5 away {errors[1e5]:.5f} against {errors[0.0]:.5f} at the origin (of the radius)")


def test_a_subdivision_reports_what_is_kept():
    """With a Subdivision modifier the LODs keep a different share of the triangles shown than
    of the base mesh's: the report gives what is really kept, and the note says so."""
    empty()
    o = sphere("Smooth", segments=24)
    o.modifiers.new("Subdivision", 'SUBSURF').levels = 1
    report = lod.make_lods(bpy.context, [o], (0.5, 0.1), "FaceKeep")
    dg = bpy.context.evaluated_depsgraph_get()

    def shown(obj):
        me = obj.evaluated_get(dg).to_mesh()
        me.calc_loop_triangles()
        n = len(me.loop_triangles)
        obj.evaluated_get(dg).to_mesh_clear()
        return n
    for r in report.ratios:
        real = shown(bpy.data.objects[r.objects[0]]) / shown(o)
        fkt.check(abs(r.kept - real) < 1e-3, f"at {r.ratio}: reported {r.kept}, shown {real:.4f}")


fkt.run_tests(globals())
