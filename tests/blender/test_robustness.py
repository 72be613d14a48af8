"""Edit Mode, meshes without faces, loose and non-manifold geometry, several characters,
linked data, an existing group (and undo), modifiers that change the vertex count, a
model without a face, NaN coordinates. Each case is a test_ function; fkt.run_tests runs them in order."""
import math
import os
import sys
import tempfile

import bmesh
import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402


def detect(undo=False):
    try:
        return bpy.ops.object.facekeep_detect('EXEC_DEFAULT', undo), ""
    except RuntimeError as exc:  # an error report, raised by bpy.ops for script callers
        return {'CANCELLED'}, str(exc)


def fresh(name="victim"):
    fkt.open_sample(name)
    props = bpy.context.scene.facekeep
    props.refine = False      # these checks are about robustness, not quality: fewer renders
    props.max_level = 1
    return props


# -- Edit Mode: the group survives leaving Edit Mode, and the mode comes back ------------------
def test_edit_mode():
    fresh()
    victim = bpy.data.objects["Victim"]
    fkt.select([victim])
    bpy.ops.object.mode_set(mode='EDIT')
    result, msg = detect()
    fkt.check(result == {'FINISHED'}, f"edit mode: finished ({msg})")
    fkt.check(victim.mode == 'EDIT', f"edit mode: mode restored ({victim.mode})")
    bpy.ops.object.mode_set(mode='OBJECT')
    fkt.check("FaceKeep" in victim.vertex_groups and fkt.group_weights([victim], "FaceKeep").max() > 0.9,
              "edit mode: the group holds the face")


# -- an existing group of the same name is replaced, and undo brings it back ------------------
def test_existing_group_and_undo():
    fresh()
    victim = bpy.data.objects["Victim"]
    fkt.select([victim])
    old = victim.vertex_groups.new(name="FaceKeep")
    old.add(list(range(len(victim.data.vertices))), 0.123, 'REPLACE')
    bpy.ops.ed.undo_push(message="before FaceKeep")
    result, msg = detect(undo=True)
    w = fkt.group_weights([victim], "FaceKeep")
    fkt.check(result == {'FINISHED'} and not np.allclose(w, 0.123), "existing group: replaced")
    fkt.check(len([g for g in victim.vertex_groups if g.name.startswith("FaceKeep")]) == 1,
              "existing group: still one group of that name")
    bpy.ops.ed.undo()
    victim = bpy.data.objects["Victim"]
    w = fkt.group_weights([victim], "FaceKeep")
    fkt.check(np.allclose(w, 0.123, atol=1e-3), f"existing group: undo restores it (mean {w.mean():.3f})")


# -- loose vertices and non-manifold geometry on the character; a second character ------------
def test_loose_nonmanifold_and_second_character():
    fresh()
    victim = bpy.data.objects["Victim"]
    bm = bmesh.new()
    bm.from_mesh(victim.data)
    bm.verts.new((0.5, 0.5, 0.2))                         # loose vertex
    a, b = bm.verts.new((0.3, 0.3, 0.1)), bm.verts.new((0.3, 0.4, 0.1))
    c, d = bm.verts.new((0.3, 0.35, 0.2)), bm.verts.new((0.4, 0.35, 0.15))
    bm.faces.new((a, b, c))
    bm.faces.new((a, b, d))
    bm.faces.new((a, b, bm.verts.new((0.2, 0.35, 0.15))))  # three faces on one edge: non-manifold
    bm.to_mesh(victim.data)
    bm.free()
    other = victim.copy()
    other.data = victim.data.copy()
    other.name = "Victim twin"
    other.location.x += 3.0
    bpy.context.scene.collection.objects.link(other)
    fkt.select([victim])
    result, msg = detect()
    fkt.check(result == {'FINISHED'}, f"loose/non-manifold: finished ({msg})")
    fkt.check(victim["facekeep"]["status"] == "ok", "loose/non-manifold: face found")
    fkt.check("FaceKeep" not in other.vertex_groups and "facekeep" not in other,
              "two characters: the unselected one is untouched")


# -- a modifier that changes the vertex count (Mirror): weights on the object's own vertices ---
def test_mirror_modifier():
    fresh()
    victim = bpy.data.objects["Victim"]
    bm = bmesh.new()
    bm.from_mesh(victim.data)
    bmesh.ops.delete(bm, geom=[v for v in bm.verts if v.co.x < -1e-4], context='VERTS')
    bm.to_mesh(victim.data)
    bm.free()
    mirror = victim.modifiers.new("Mirror", 'MIRROR')
    mirror.use_axis[0] = True
    mirror.use_clip = True
    fkt.select([victim])
    result, msg = detect()
    fkt.check(result == {'FINISHED'}, f"mirror: finished ({msg})")
    box = fkt.manifest("victim")["face_box"]
    co = np.array([victim.matrix_world @ v.co for v in victim.data.vertices])
    inside = ((co >= box["min"]) & (co <= box["max"])).all(1)
    w = fkt.group_weights([victim], "FaceKeep")
    fkt.check(len(w) == len(victim.data.vertices), "mirror: one weight per original vertex")
    fkt.check(w[inside].mean() > 0.5 and w[~inside].mean() < 0.1,
              f"mirror: the half face is important ({w[inside].mean():.2f} inside, {w[~inside].mean():.2f} outside)")


# -- a mesh without faces; NaN coordinates; a model without a face -----------------------------
def test_no_faces_nan_and_no_face():
    fresh()
    me = bpy.data.meshes.new("points")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1)], [])
    pts = bpy.data.objects.new("points", me)
    bpy.context.scene.collection.objects.link(pts)
    fkt.select([pts])
    before = fkt.datablocks()
    result, msg = detect()
    fkt.check(result == {'CANCELLED'} and "no faces" in msg, f"no faces: a clear message ({msg})")
    fkt.check(not fkt.diff_datablocks(before, fkt.datablocks()), "no faces: nothing changed")

    me = bpy.data.meshes.new("broken")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    me.vertices[1].co = (math.nan, 0, 0)
    broken = bpy.data.objects.new("broken", me)
    bpy.context.scene.collection.objects.link(broken)
    fkt.select([broken])
    result, msg = detect()
    fkt.check(result == {'CANCELLED'} and "NaN" in msg, f"NaN: a clear message ({msg})")

    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, location=(0, 2, 0.3))
    ball = bpy.context.active_object
    fkt.select([ball])
    result, msg = detect()
    fkt.check(result == {'FINISHED'}, f"no face: finished, not an error ({msg})")
    fkt.check(ball["facekeep"]["status"] == "no_face", f"no face: status no_face ({ball['facekeep']['status']})")
    fkt.check(fkt.group_weights([ball], "FaceKeep").max() == 0, "no face: all weights 0")


# -- an empty mesh among the character's objects (a game model's unused part: OpenArena's tony
#    has two surfaces without vertices): the others are detected, the empty one left as it is ----
def test_an_empty_part():
    fresh()
    victim = bpy.data.objects["Victim"]
    empty = bpy.data.objects.new("belt", bpy.data.meshes.new("belt"))
    bpy.context.scene.collection.objects.link(empty)
    empty.parent = victim
    fkt.select([victim, empty], active=victim)
    result, msg = detect()
    fkt.check(result == {'FINISHED'}, f"empty part: finished ({msg})")
    fkt.check(fkt.group_weights([victim], "FaceKeep").max() > 0.9, "empty part: the face is weighted")
    fkt.check(len(empty.data.vertices) == 0 and "FaceKeep" not in empty.vertex_groups,
              "empty part: no group on the mesh without vertices")
    result = bpy.ops.object.facekeep_make_lods('EXEC_DEFAULT')
    names = sorted(o.name for o in bpy.data.objects if "_LOD" in o.name)
    fkt.check(result == {'FINISHED'} and "Victim_LOD1" in names and not any(n.startswith("belt") for n in names),
              f"empty part: LODs of the victim only ({names})")


# -- linked (read-only) data: a clear message -------------------------------------------------
def test_linked_data():
    lib = os.path.join(tempfile.mkdtemp(), "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=lib)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    fkt.register()
    with bpy.data.libraries.load(lib, link=True) as (src, dst):
        dst.objects = ["Victim"]
    linked = dst.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    fkt.select([linked])
    result, msg = detect()
    fkt.check(result == {'CANCELLED'} and "linked" in msg, f"linked data: a clear message ({msg})")


def test_a_batch_input_gives_the_collector_back():
    """The batch runs an input without the cyclic garbage collector; it is on again after the
    input, also after one that failed, and off only while it runs."""
    import gc
    from facekeep.blender import batch
    gc.enable()
    states = []
    try:
        with batch._no_cyclic_gc():
            states.append(gc.isenabled())
            raise ValueError("a failing input")
    except ValueError:
        pass
    fkt.check(states == [False] and gc.isenabled(), f"collector off during the input, on after it ({states}, "
              f"{gc.isenabled()})")
    gc.disable()  # a caller that had it off keeps it off
    with batch._no_cyclic_gc():
        pass
    fkt.check(not gc.isenabled(), "collector left off when it was off")
    gc.enable()


fkt.run_tests(globals())
