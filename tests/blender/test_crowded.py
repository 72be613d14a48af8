"""Crowded and odd scenes through the batch (issue 26): a character sharing its file with a dense
prop and millions of loose points is found, and the report says which parts were taken as the
character; a rigged character's unrigged props are left out; absurd object scales are named."""
import json
import os
import subprocess
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

CLI = os.path.join(fkt.ROOT, "addon", "cli.py")


def detect(src, out, *extra):
    p = subprocess.run([bpy.app.binary_path, "--background", "--factory-startup", "--disable-autoexec", "--python",
                        CLI, "--", "detect", src, "--output-dir", out, *extra], capture_output=True, text=True,
                       timeout=900)
    name = os.path.splitext(os.path.basename(src))[0]
    path = os.path.join(out, name + ".report.json")
    return p, (json.load(open(path)) if os.path.exists(path) else None)


def test_a_dense_prop_and_loose_points_do_not_hide_the_face():
    """The victim (2k vertices) with a 130k-vertex sphere 3 m away and 2M loose points around:
    the face is found as on the victim alone, the character is the victim, and the report
    says why the others were left out."""
    fkt.open_sample("victim")
    bpy.ops.mesh.primitive_uv_sphere_add(segments=512, ring_count=256, radius=0.5, location=(3.0, 0, 1.0))
    bpy.context.active_object.name = "Prop"
    me = bpy.data.meshes.new("Dust")
    pts = np.random.default_rng(0).uniform(-50, 50, (2_000_000, 3)).astype(np.float32)
    me.vertices.add(len(pts))
    me.vertices.foreach_set("co", pts.ravel())
    bpy.context.collection.objects.link(bpy.data.objects.new("Dust", me))
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "crowded.blend")
        bpy.ops.wm.save_as_mainfile(filepath=src)
        p, rep = detect(src, os.path.join(tmp, "out"))
        fkt.check(p.returncode == 0 and rep and rep["status"] == "ok",
                  f"the face is found ({rep and rep['message']}; exit {p.returncode}: {p.stderr[-300:]})")
        ch = rep["character"]
        fkt.check(ch["objects"] == ["Victim"] and set(ch["left_out"]) == {"Prop", "Dust"}
                  and "no faces" in ch["left_out"]["Dust"], f"the report names the character and the rest ({ch})")
        fkt.check(not any("far outside" in w for w in rep["message"].split(";")),
                  f"the character's own vertices are not outliers ({rep['message'][:200]})")


def test_a_rigged_character_leaves_its_props_and_floor_out():
    empty = bpy.ops.wm.read_homefile
    empty(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.2, location=(0, 0, 1.6))
    head = bpy.context.active_object
    head.name = "Head"
    bpy.ops.mesh.primitive_plane_add(size=10)
    bpy.context.active_object.name = "Floor"
    bpy.ops.object.armature_add()
    arm = bpy.context.active_object
    head.parent = arm
    head.modifiers.new("Armature", 'ARMATURE').object = arm
    from facekeep.blender import scene_io
    groups, left_out = scene_io.character_groups([o for o in bpy.data.objects])
    fkt.check([[o.name for o in g] for g in groups] == [["Head"]] and "Floor" in left_out,
              f"the rigged head is the character, the floor a prop ({groups}, {left_out})")


def test_absurd_scales_are_named():
    """An object scaled 1e-30 (silently 'no face' before) and one scaled 1e30 (a range error
    naming neither before): an error naming the object and its scale."""
    for scale, word in ((1e-30, "too small"), (1e30, "scaled 1e+30")):  # (a stray vertex far out: test_units)
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.mesh.primitive_uv_sphere_add()
        o = bpy.context.active_object
        o.name = "Tiny" if scale < 1 else "Huge"
        o.scale = (scale,) * 3
        with tempfile.TemporaryDirectory() as tmp:
            src = os.path.join(tmp, "odd.blend")
            bpy.ops.wm.save_as_mainfile(filepath=src)
            p, rep = detect(src, os.path.join(tmp, "out"), "--max-level", "0", "--no-refine")
            msg = rep["message"] if rep else ""
            fkt.check(p.returncode == 1 and rep["status"] == "error" and o.name in msg and word in msg,
                      f"scale {scale:g}: {msg[:240]} (exit {p.returncode})")


fkt.run_tests(globals())
