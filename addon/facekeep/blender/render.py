"""A temporary render scene that shows the character's objects from FaceKeep's cameras.

The user's scene is never touched: a new scene links the same objects and has its
own camera, world, lights and render settings. Every data-block created here is
recorded and removed again by close(), also after an error or a cancel, and so is
the "Render Result" image when it did not exist before.
"""
import contextlib
import os
import sys
import tempfile

import bmesh
import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.errors import FaceKeepError
from ..core.images import read_bmp
from ..core.geometry import robust_box
from ..core.results import RenderedView
from . import compat
from .scene_io import world_scale

# A flat, dark world: the detector searches only the part of an image that differs from a flat
# background (native/src/detector.cpp), and a dark one keeps the silhouette's contrast.
BACKGROUND = (0.05, 0.05, 0.05)
SUN_ENERGY = 3.0  # with Workbench's studio light; the textured pass of EEVEE/Cycles is lit by it
# Framing: a full view shows the character with 6 % to spare (the detector's crop margin and
# the head's outline stay inside); a close-up shows its points with 50 % around them (the
# cascades need the face's context: brow, chin, ears). The camera stands 2 radii from the
# centre and clips at 0.01 and 4 radii, so any model size frames alike.
FULL_MARGIN = 1.06
CLOSEUP_MARGIN = 1.5
# The occlusion pass: AO over 0.3 model radii, then a cube: raw AO of a face is nearly white;
# measured (issue 3) MakeHuman 0 -> 3 boxes in 16 views, the victim 1 -> 2.
AO_DISTANCE = 0.3
AO_POWER = 3.0


@contextlib.contextmanager
def quiet_stdout():
    """Blender prints "Saved: ..." for every still it writes; a batch over a thousand files
    does not need 50 000 of those lines on its terminal."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _unique(collection, base):
    name, i = base, 1
    while name in collection:
        name, i = f"{base}.{i:03d}", i + 1
    return name


def _face_arrays(me, name, width):
    out = np.empty(len(me.polygons) * width, np.float32)
    me.polygons.foreach_get(name, out)
    return out.reshape(-1, width).astype(np.float64) if width > 1 else out.astype(np.float64)


def inside_out(me):
    """Whether the mesh's faces point inward: its signed volume seen from its centre is negative
    (the divergence theorem: the sum over faces of area x normal . (face centre - centre) / 3;
    faces only, so loose vertices do not count, and face centres held to their robust box, so
    a stray face far away does not outweigh the mesh). Renders cull back faces (an open face
    shell's inside must not read as a face), so an inside-out head would show the inside of
    its far side: the face seen through the back of the head, and its weights cast onto the
    back (a UFO:AI civilian head, female/head03a, is wound so: -0.88 of the unsigned volume;
    every sample and the other 38 held-out heads +0.45 to +1.00). No threshold: the sign.
    0.14 s for a million triangles (1.0 s when it summed tetrahedra over the triangulation)."""
    if len(me.polygons) == 0:
        return False
    centres = _face_arrays(me, "center", 3)
    lo, hi, _ = robust_box(centres)
    rel = np.clip(centres, lo, hi) - (lo + hi) / 2
    volume = _face_arrays(me, "area", 1) * np.einsum("ij,ij->i", _face_arrays(me, "normal", 3), rel)
    return float(volume.sum()) < 0.0


def _corner_faces(me):
    sizes = np.empty(len(me.polygons), np.int64)
    me.polygons.foreach_get("loop_total", sizes)
    return np.repeat(np.arange(len(me.polygons)), sizes)


def _corner_keys(me):
    """Per corner, one number for its (face, vertex): the same after the face is reversed."""
    vert = np.empty(len(me.loops), np.int64)
    me.loops.foreach_get("vertex_index", vert)
    return _corner_faces(me) * max(len(me.vertices), 1) + vert


def turn_outward(me):
    """Reverse every face of the mesh (a render copy). Custom normals stay with their corners
    (face, vertex) and are turned around when most of them then point against their faces
    (an inside-out export's normals point inward with its faces; a file whose faces alone are
    reversed keeps outward ones)."""
    custom = me.has_custom_normals
    if custom:
        old, old_keys = compat.corner_normals(me).astype(np.float64), _corner_keys(me)
    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.reverse_faces(bm, faces=bm.faces[:])
    bm.to_mesh(me)
    bm.free()
    if custom:
        order = np.argsort(old_keys)
        normals = old[order[np.searchsorted(old_keys[order], _corner_keys(me))]]
        if np.einsum("ij,ij->", normals, _face_arrays(me, "normal", 3)[_corner_faces(me)]) < 0:
            normals = -normals
        me.normals_split_custom_set(normals.tolist())
    me.update()


def unused_alpha_images(objects):
    """Images on these objects' materials whose alpha channel no material showing them uses
    (no image node of theirs has its Alpha output linked). Workbench's texture colour cuts
    holes wherever such an alpha is low, although Blender's own materials draw those images
    opaque: OpenArena's merman keeps a mask in its skin's alpha (mean 0.18), so its head and
    torso vanished from the textured pass; a texture with gloss in its alpha (Unity's
    smoothness-in-albedo) would punch holes into a face the same way."""
    used, unused, seen = set(), set(), set()

    def visit(tree):  # a material's nodes and the node groups inside them
        if tree is None or tree.as_pointer() in seen:
            return
        seen.add(tree.as_pointer())
        for node in tree.nodes:
            if node.type == 'TEX_IMAGE' and node.image is not None:
                (used if node.outputs["Alpha"].is_linked else unused).add(node.image)
            elif node.type == 'GROUP':
                visit(node.node_tree)

    for o in objects:
        for slot in getattr(o, "material_slots", ()):
            m = slot.material
            if m is not None and compat.uses_nodes(m):
                visit(m.node_tree)
    # (an image without an alpha plane, 8/24/48/96 bits per pixel, has nothing to cut; 16: grey + alpha)
    return [img for img in unused - used if img.alpha_mode != "NONE" and img.depth in (16, 32, 64, 128)]


def scales(objects):
    """'Body scaled 1e-30, ...': the objects' world scales, for a message about the size."""
    out = []
    for o in objects:
        if o.type != 'MESH':
            continue
        out.append(f"'{o.name}' scaled {world_scale(o):.3g}")
    return ", ".join(out[:4]) + (", ..." if len(out) > 4 else "")


class BlenderRenderer:
    """bake=True shows frozen copies of the evaluated meshes: a render then never
    re-evaluates the modifier stacks (a Subdivision Surface at level 3 on a 14k-vertex
    body cost 8 s per image when linked live). bake=False links the objects
    themselves, so modifier changes show (the evaluation's LOD renders)."""

    PROXY_TRIANGLES = 300_000

    def __init__(self, objects, character_points, settings, temp_dir=None, bake=True):
        self.objects = objects
        self.bake = bake
        self.settings = settings
        pts = np.asarray(character_points, np.float64)
        step = max(1, len(pts) // 20000)  # framing needs only a sample of the points
        self.points = pts[::step]
        lo, hi = pts.min(0), pts.max(0)
        self.centre = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo)) / 2
        # the cameras clip at 0.01 radius (_place_camera): below Blender's own smallest clip
        # distance a character renders as nothing, a silent "no face"
        smallest = bpy.types.Camera.bl_rna.properties["clip_start"].hard_min
        if 0.01 * radius < smallest:
            raise FaceKeepError(f"the character is {2 * radius:.3g} units across ({scales(objects)}): too small "
                                f"for Blender's cameras, which clip nearer than {smallest:g}; scale it up "
                                "(and apply the scale) before detecting")
        self.radius = max(radius, 1e-6)
        self.temp_dir = temp_dir or tempfile.gettempdir()
        self.created = []           # (collection, datablock) to remove, newest last
        self.scene = None
        self.had_render_result = "Render Result" in bpy.data.images
        self.path = None
        self.warnings = []  # what the run should report (an object rendered turned outward)
        self.alpha_modes = []  # (image, alpha mode) to put back: images drawn opaque while open

    # -- set-up and clean-up ------------------------------------------------------------

    def _new(self, collection, *args):
        block = collection.new(*args)
        self.created.append((collection, block))
        return block

    def open(self):
        s = self.settings
        self.scene = self._new(bpy.data.scenes, _unique(bpy.data.scenes, "FaceKeep render"))
        if self.bake:
            self._link_baked()
        else:
            for o in self.objects:
                self.scene.collection.objects.link(o)
        cam_data = self._new(bpy.data.cameras, "FaceKeep camera")
        cam_data.type = 'ORTHO'
        self.camera = self._new(bpy.data.objects, "FaceKeep camera", cam_data)
        self.scene.collection.objects.link(self.camera)
        self.scene.camera = self.camera
        world = self._new(bpy.data.worlds, "FaceKeep world")
        world.color = BACKGROUND
        compat.use_nodes(world)
        bg = world.node_tree.nodes.get("Background")
        bg.inputs["Color"].default_value = (*BACKGROUND, 1)
        bg.inputs["Strength"].default_value = 1.0
        self.world = world
        self.scene.world = world
        sun_data = self._new(bpy.data.lights, "FaceKeep light", 'SUN')
        sun_data.energy = SUN_ENERGY
        self.sun = self._new(bpy.data.objects, "FaceKeep light", sun_data)
        self.scene.collection.objects.link(self.sun)

        r = self.scene.render
        r.resolution_x = r.resolution_y = s.resolution
        r.resolution_percentage = 100
        r.film_transparent = False
        r.use_compositing = False
        r.use_sequencer = False
        r.image_settings.file_format = 'BMP'
        r.image_settings.color_mode = 'RGB'
        self.scene.view_settings.view_transform = 'Standard'
        self.scene.view_settings.look = 'None'
        self.scene.display_settings.display_device = 'sRGB'
        self.scene.cycles.samples = s.cycles_samples
        self.scene.cycles.use_denoising = False
        self.scene.cycles.device = 'CPU'
        self.scene.eevee.taa_render_samples = 8
        sh = self.scene.display.shading
        sh.light = 'STUDIO'
        sh.show_backface_culling = True  # the inside of an open shell must not read as a face
        sh.show_object_outline = False
        sh.show_specular_highlight = True
        if compat.engine_id(s.engine) == 'BLENDER_WORKBENCH':
            # the textured pass draws images as the materials do: opaque where no material
            # uses their alpha (put back in close())
            for img in unused_alpha_images(self.objects):
                try:
                    mode = img.alpha_mode
                    img.alpha_mode = 'NONE'
                except (AttributeError, TypeError, RuntimeError):  # linked, read-only
                    continue
                self.alpha_modes.append((img, mode))
        os.makedirs(self.temp_dir, exist_ok=True)
        fd, self.path = tempfile.mkstemp(prefix="facekeep_", suffix=".bmp", dir=self.temp_dir)
        os.close(fd)
        r.filepath = self.path
        return self

    def _link_baked(self):
        dg = bpy.context.evaluated_depsgraph_get()
        for o in self.objects:
            if o.type not in {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}:
                continue
            ev = o.evaluated_get(dg)
            try:
                me = bpy.data.meshes.new_from_object(ev, preserve_all_data_layers=True, depsgraph=dg)
            except RuntimeError:  # nothing to show (an empty curve)
                continue
            self.created.append((bpy.data.meshes, me))
            if inside_out(me):
                turn_outward(me)
                self.warnings.append(f"{o.name}: its faces point inward (flipped normals); FaceKeep rendered "
                                     "them turned outward (the object itself is unchanged)")
            copy = self._new(bpy.data.objects, "FaceKeep " + o.name, me)
            copy.matrix_world = ev.matrix_world.copy()
            self.scene.collection.objects.link(copy)
            self._proxy(copy)

    def _proxy(self, copy):
        """Every final render re-extracts its meshes for drawing (about 4 s per million
        triangles on llvmpipe): show a mesh above PROXY_TRIANGLES through a proxy decimated
        once (visibility still uses the full mesh)."""
        polygons = copy.data.polygons
        totals = np.empty(len(polygons), np.int32)
        polygons.foreach_get("loop_total", totals)
        tris = int(totals.sum()) - 2 * len(polygons)  # (a Python loop: 1.4 ms on MakeHuman, this 0.5)
        if tris <= self.PROXY_TRIANGLES:
            return
        mod = copy.modifiers.new("FaceKeep proxy", 'DECIMATE')
        mod.ratio = self.PROXY_TRIANGLES / tris
        with bpy.context.temp_override(scene=self.scene, view_layer=self.scene.view_layers[0]):
            dg = bpy.context.evaluated_depsgraph_get()
            proxy = bpy.data.meshes.new_from_object(copy.evaluated_get(dg), preserve_all_data_layers=True,
                                                    depsgraph=dg)
        self.created.append((bpy.data.meshes, proxy))
        copy.modifiers.remove(mod)
        copy.data = proxy

    def close(self):
        for img, mode in reversed(self.alpha_modes):
            try:
                img.alpha_mode = mode
            except ReferenceError:  # the image is gone
                pass
        self.alpha_modes.clear()
        for collection, block in reversed(self.created):
            try:
                collection.remove(block)
            except ReferenceError:  # already gone with its owner
                pass
        self.created.clear()
        if not self.had_render_result and "Render Result" in bpy.data.images:
            img = bpy.data.images["Render Result"]
            img.user_clear()
            bpy.data.images.remove(img)
        if self.path and os.path.exists(self.path):
            os.remove(self.path)
        self.scene = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()
        return False

    # -- one image ------------------------------------------------------------------------

    def _occlusion_material(self):
        if getattr(self, "_ao", None) is None:
            mat = self._new(bpy.data.materials, "FaceKeep occlusion")
            compat.use_nodes(mat)
            nt = mat.node_tree
            nt.nodes.clear()
            ao = nt.nodes.new("ShaderNodeAmbientOcclusion")
            ao.samples = 16
            ao.inputs["Distance"].default_value = AO_DISTANCE * self.radius
            # raw AO of a face is nearly white (its creases are small): a power curve gives
            # the cascades contrast to work with
            power = nt.nodes.new("ShaderNodeMath")
            power.operation = 'POWER'
            power.inputs[1].default_value = AO_POWER
            emit = nt.nodes.new("ShaderNodeEmission")
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            mix = nt.nodes.new("ShaderNodeMixShader")
            dark = nt.nodes.new("ShaderNodeBackground")  # back faces: the flat world colour
            dark.inputs["Color"].default_value = (*BACKGROUND, 1)
            out = nt.nodes.new("ShaderNodeOutputMaterial")
            nt.links.new(ao.outputs["AO"], power.inputs[0])
            nt.links.new(power.outputs["Value"], emit.inputs["Color"])
            nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
            nt.links.new(emit.outputs["Emission"], mix.inputs[1])
            nt.links.new(dark.outputs["Background"], mix.inputs[2])
            nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
            self._ao = mat
        return self._ao

    def _set_pass(self, pass_name):
        sc, s = self.scene, self.settings
        sh = sc.display.shading
        sc.view_layers[0].material_override = None
        if pass_name == "realistic":
            sc.render.engine = compat.engine_id(s.engine)
            sh.color_type = 'TEXTURE'
        elif pass_name == "shading":
            sc.render.engine = 'BLENDER_WORKBENCH'
            sh.color_type = 'SINGLE'
            sh.single_color = (0.8, 0.8, 0.8)
        elif pass_name == "weights":  # the evaluation's heat map: the active colour attribute
            sc.render.engine = 'BLENDER_WORKBENCH'
            sh.color_type = 'VERTEX'
        elif pass_name == "occlusion":
            sc.render.engine = 'CYCLES'
            sc.view_layers[0].material_override = self._occlusion_material()
        else:
            raise FaceKeepError(f"unknown pass {pass_name!r}")

    def _place_camera(self, direction, frame, up=None):
        up = Vector(self.settings.up if up is None else up)
        d = Vector(direction).normalized()
        if abs(d.dot(up)) > 0.99:
            up = Vector((0.0, -1.0, 0.0)) if abs(up.y) < 0.9 else Vector((0.0, 0.0, 1.0))
        x = up.cross(d).normalized()
        y = d.cross(x)
        pts = self.points if frame is None else np.asarray(frame, np.float64)
        rel = pts - self.centre
        px, py = rel @ np.array(x), rel @ np.array(y)
        cx, cy = (px.min() + px.max()) / 2, (py.min() + py.max()) / 2
        extent = max(px.max() - px.min(), py.max() - py.min(), 1e-6 * self.radius)
        margin = FULL_MARGIN if frame is None else CLOSEUP_MARGIN
        cam = self.camera
        cam.data.ortho_scale = extent * margin
        cam.data.clip_start = 0.01 * self.radius
        cam.data.clip_end = 4.0 * self.radius
        loc = Vector(self.centre) + x * cx + y * cy + d * (2.0 * self.radius)
        rot = Matrix((x, y, d)).transposed()  # columns: camera X, Y, Z (looks down -Z)
        cam.matrix_world = Matrix.Translation(loc) @ rot.to_4x4()
        # the sun shines from the camera's side, a little from above
        self.sun.matrix_world = (Matrix.Translation(loc) @
                                 Matrix((x, y, (d + 0.5 * y).normalized())).transposed().to_4x4())

    def render(self, direction, pass_name, frame=None, up=None):
        """up: the camera's up (the character's, unless a run found another); None: the settings'."""
        self._set_pass(pass_name)
        self._place_camera(direction, frame, up)
        with quiet_stdout():
            res = bpy.ops.render.render(write_still=True, scene=self.scene.name)
        if 'FINISHED' not in res:
            raise FaceKeepError(f"Blender could not render the {pass_name} pass")
        image = read_bmp(self.path)
        dg = self.scene.view_layers[0].depsgraph
        view = np.array(self.camera.matrix_world.inverted(), np.float32)
        proj = np.array(self.camera.calc_matrix_camera(dg, x=self.settings.resolution,
                                                       y=self.settings.resolution), np.float32)
        return RenderedView(image, view, proj)
