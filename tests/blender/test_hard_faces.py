"""Faces the samples do not cover (issue 8, "what real libraries hold"):

- a face that is only texture: a low-poly figure whose cube head has a face painted on its
  front (the MakeHuman fixture render as the texture, 8 vertices, no facial geometry) must be
  found and weighted on the face it is painted on, with its landmarks on that face;
- a hat brim over the eyes (a thin disc just above the MakeHuman eyes, part of the
  character): the face keeps its weights, the brim gets little;
- a head whose faces point inward (flipped normals, as one UFO:AI civilian head is wound):
  weighted as the same head wound outward, not on the back of the head;
- the painted face with a mask in its texture's alpha that the material does not use (as
  OpenArena's merman, or gloss in an albedo's alpha): found as without it, and the image's
  alpha mode is as it was afterwards.
"""
import math
import os
import sys

import bmesh
import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

from facekeep.blender import compat  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

FIXTURE = os.path.join(fkt.ROOT, "tests", "fixtures", "makehuman_face_512.bmp")
# the fixture's eyes in pixels (GoogleTest BlazeFace.FindsTheFixtureFace, checked by eye)
FIXTURE_EYES = ((227, 258), (285, 256))
HEAD = 0.3   # cube head size, metres
TOP = 1.7    # top of the head


def painted_figure():
    """A box body and a cube head whose front (-Y) shows the fixture image; every other face
    shows the image's background corner."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    me = bpy.data.meshes.new("figure")
    bm = bmesh.new()
    body = bmesh.ops.create_cube(bm, size=1.0)["verts"]
    bmesh.ops.scale(bm, vec=(0.45, 0.25, TOP - HEAD - 0.05), verts=body)
    bmesh.ops.translate(bm, vec=(0, 0, (TOP - HEAD - 0.05) / 2), verts=body)
    head = bmesh.ops.create_cube(bm, size=HEAD)["verts"]
    bmesh.ops.translate(bm, vec=(0, 0, TOP - HEAD / 2), verts=head)
    uv = bm.loops.layers.uv.new("UVMap")
    head_set = set(head)
    for f in bm.faces:
        front = f.normal.y < -0.9 and all(v in head_set for v in f.verts)
        for loop in f.loops:
            co = loop.vert.co
            loop[uv].uv = ((co.x + HEAD / 2) / HEAD, (co.z - (TOP - HEAD)) / HEAD) if front else (0.01, 0.99)
    bm.to_mesh(me)
    bm.free()
    obj = bpy.data.objects.new("Figure", me)
    bpy.context.scene.collection.objects.link(obj)
    mat = bpy.data.materials.new("Painted")
    compat.use_nodes(mat)
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(FIXTURE)
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    mat.node_tree.nodes.active = tex
    me.materials.append(mat)
    return obj


def test_a_face_painted_on_a_cube_head():
    obj = painted_figure()
    result = DetectJob(bpy.context, Settings(), objects=[obj]).run(report=lambda m: None)
    fkt.check(result.status == "ok", f"painted face: {result.message}")
    pos = np.array([v.co for v in obj.data.vertices])
    w = result.weights
    front = (pos[:, 1] < -HEAD / 2 + 1e-6) & (pos[:, 2] > TOP - HEAD - 1e-6)
    fkt.check(w[front].min() >= 0.5, f"the four corners of the painted face are important ({w[front].round(2)})")
    fkt.check(w[~front].max() < 0.5 * w[front].min() or w[~front].mean() < 0.25,
              f"the rest of the figure much less (max {w[~front].max():.2f}, mean {w[~front].mean():.2f})")
    marks = result.metrics.landmarks
    fkt.check(all(k in marks for k in ("right_eye", "left_eye", "mouth")), f"landmarks found ({sorted(marks)})")
    for name, (px, py) in zip(("right_eye", "left_eye"), FIXTURE_EYES):
        if name not in marks:
            continue
        p = np.asarray(marks[name]["position"])
        want = np.array([-HEAD / 2 + px / 512 * HEAD, -HEAD / 2, TOP - py / 512 * HEAD])
        err = float(np.linalg.norm(p - want))
        fkt.check(err < 0.05 * HEAD, f"{name} lands where it is painted ({p.round(3)} vs {want.round(3)}, "
                                     f"{err / HEAD:.3f} of the head)")
    fkt.check(result.metrics.up_axis == "Z", f"up axis {result.metrics.up_axis}")


def test_a_painted_face_whose_alpha_holds_a_mask():
    for in_group in (False, True):
        painted_face_with_a_mask(in_group)


def painted_face_with_a_mask(in_group):
    """in_group: the image node sits in a node group of the material (as some importers and
    shared shader setups have it)."""
    obj = painted_figure()
    tex = obj.data.materials[0].node_tree.nodes.active
    w, h = tex.image.size
    px = np.empty(w * h * 4, np.float32)
    tex.image.pixels.foreach_get(px)
    px = px.reshape(-1, 4)
    px[:, 3] = 0.0  # a mask nothing draws with (Workbench drops texels of alpha 0; the material shows them)
    img = bpy.data.images.new("Gloss in alpha", w, h, alpha=True)
    img.pixels.foreach_set(px.ravel())
    img.pack()
    tex.image = img
    if in_group:
        mat = obj.data.materials[0]
        group = bpy.data.node_groups.new("Albedo", "ShaderNodeTree")
        out = group.nodes.new("NodeGroupOutput")
        if hasattr(group, "interface"):  # Blender 4.0+
            group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
        else:
            group.outputs.new("NodeSocketColor", "Color")
        inner = group.nodes.new("ShaderNodeTexImage")
        inner.image = img
        group.links.new(inner.outputs["Color"], out.inputs[0])
        node = mat.node_tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        mat.node_tree.nodes.remove(tex)
        mat.node_tree.links.new(node.outputs[0], mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"])
    mode = img.alpha_mode
    result = DetectJob(bpy.context, Settings(), objects=[obj]).run(report=lambda m: None)
    fkt.check(result.status == "ok", f"painted face, mask in alpha{' (in a group)' * in_group}: {result.message}")
    pos = np.array([v.co for v in obj.data.vertices])
    front = (pos[:, 1] < -HEAD / 2 + 1e-6) & (pos[:, 2] > TOP - HEAD - 1e-6)
    fkt.check(result.weights[front].min() >= 0.5, f"mask in alpha: the painted face is important "
                                                  f"({result.weights[front].round(2)})")
    fkt.check(img.alpha_mode == mode, f"mask in alpha: the image's alpha mode is back ({img.alpha_mode})")


def test_a_hat_brim_over_the_eyes():
    fkt.open_sample("makehuman")
    objects = [o for o in bpy.context.scene.objects if o.type == 'MESH']
    base = DetectJob(bpy.context, Settings(), objects=objects).run(report=lambda m: None)
    fkt.check(base.status == "ok", f"makehuman without a hat: {base.message}")
    eyes = [np.asarray(base.metrics.landmarks[k]["position"]) for k in ("right_eye", "left_eye")]
    centre = (eyes[0] + eyes[1]) / 2
    eye_distance = float(np.linalg.norm(eyes[0] - eyes[1]))
    # a brim of 2.5 eye distances' radius, half an eye distance above the eyes, its front edge
    # one eye distance in front of them, tilted down 10 degrees at the front
    bpy.ops.mesh.primitive_cylinder_add(vertices=48, radius=2.5 * eye_distance, depth=0.005,
                                        location=(centre[0], centre[1] + 1.5 * eye_distance,
                                                  centre[2] + 0.5 * eye_distance),
                                        rotation=(math.radians(-10), 0, 0))
    brim = bpy.context.active_object
    brim.name = "Brim"
    bpy.context.view_layer.update()
    hatted = objects + [brim]
    result = DetectJob(bpy.context, Settings(), objects=hatted).run(report=lambda m: None)
    fkt.check(result.status == "ok", f"makehuman with a hat brim: {result.message}")
    n = sum(len(o.data.vertices) for o in objects)
    w_face, w_brim = result.weights[:n], result.weights[n:]
    core = base.weights >= 0.5
    kept = float(((w_face >= 0.5) & core).sum() / max(core.sum(), 1))
    fkt.check(kept >= 0.8, f"the face keeps its weights under the brim ({kept:.3f} of the w >= 0.5 set)")
    fkt.check(w_brim.mean() < 0.25 * w_face[core].mean(),
              f"the brim gets little (mean {w_brim.mean():.3f} vs the face's {w_face[core].mean():.3f})")


def test_an_inside_out_head():
    """The renders cull back faces, so an inside-out head showed the inside of its far side:
    the face seen through the back of the head, its weights cast onto the back (UFO:AI's
    civilians/female/head03a). The render copy is turned outward; the object is not."""
    fkt.open_sample("victim")
    objects = [o for o in bpy.context.scene.objects if o.type == 'MESH']
    base = DetectJob(bpy.context, Settings(), objects=objects).run(report=lambda m: None)
    fkt.check(base.status == "ok", f"the victim as built: {base.message}")
    from facekeep.blender.render import inside_out, turn_outward
    for o in objects:  # as a mirrored export: faces and custom normals point inward
        turn_outward(o.data)
        fkt.check(inside_out(o.data), f"{o.name} is inside out now")
    winding = [tuple(p.vertices) for p in objects[0].data.polygons[:20]]
    result = DetectJob(bpy.context, Settings(), objects=objects).run(report=lambda m: None)
    fkt.check(result.status == "ok", f"the victim inside out: {result.message}")
    fkt.check("point inward" in result.message, f"the run says the faces point inward: {result.message}")
    core, got = base.weights >= 0.5, result.weights >= 0.5
    overlap = float((core & got).sum() / max((core | got).sum(), 1))
    fkt.check(overlap >= 0.8, f"the same face as the victim wound outward (overlap {overlap:.3f} of w >= 0.5)")
    fkt.check([tuple(p.vertices) for p in objects[0].data.polygons[:20]] == winding, "the object's faces changed")


fkt.run_tests(dict(globals()))
fkt.done()
