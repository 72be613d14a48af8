"""Exporting the LOD: the character with its modifiers (the FaceKeep Decimate) applied, and
with Make LODs' objects, the chain of levels by the engines' own conventions:

- FBX: every level named `<object>_LOD0` (the original) ... `_LOD<n>` under one parent (the
  armature, or an empty named after the character): what Unity's importer turns into an LOD
  Group. The .blend keeps its own names: they are changed for the export only.
- GLB: MSFT_lod on each original's node with MSFT_screencoverage (core/gltf.py), the levels'
  nodes out of the scene, so a client without the extension draws the original alone.
- OBJ: every level as an object of its own (the format has no LODs).

The armatures the objects hang from are exported with them, so skins and skeletons survive.
"""
import contextlib
import os

import bpy

from ..core import files
from ..core import gltf
from ..core.errors import FaceKeepError
from ..core.formats import LodLink
from .compat import fix_numpy_bool


def export_lod(context, objects, path, fmt, atomic=None, lods=()):
    """Write `objects` (modifiers applied) to path as GLB, FBX or OBJ, and `lods` (their Make
    LODs objects) as their chain; the selection, the active object and every name are restored
    afterwards. The file is written under a temporary name and renamed (`atomic(path)`,
    core.files.atomic_path by default, which also refuses to replace the open .blend file), so
    a failure leaves no half-written file."""
    ext = {"GLB": ".glb", "FBX": ".fbx", "OBJ": ".obj"}[fmt]
    if not path.lower().endswith(ext):
        path = os.path.splitext(path)[0] + ext
    if atomic is None:
        def atomic(p):
            return files.atomic_path(p, protect=[bpy.data.filepath] if bpy.data.filepath else [])
    levels = chains(objects, lods)
    with atomic(path) as tmp:
        if fmt == "FBX" and levels:
            with _fbx_names(context, objects, lods) as extra:
                _export(context, list(objects) + list(lods) + extra, tmp, fmt)
        else:
            _export(context, list(objects) + list(lods), tmp, fmt)
        if fmt == "GLB" and levels:
            with open(tmp, "rb") as f:
                doc, binary = gltf.read_glb(f.read())
            gltf.chain(doc, [(o.name, [lod.name for lod, _ in lv], [link.screen_coverage for _, link in lv])
                             for o, lv in levels])
            with open(tmp, "wb") as f:
                f.write(gltf.write_glb(doc, binary))
    return path


def chains(objects, lods):
    """[(original, [(its LOD object, LodLink), ...] level by level)] for the originals with LODs
    among `lods`."""
    by_source = {}
    for lod in lods:
        link = LodLink.from_property(lod.get(LodLink.PROPERTY))
        if link is not None:
            by_source.setdefault(link.source, []).append((lod, link))
    return [(o, sorted(by_source[o.name], key=lambda x: x[1].level)) for o in objects if o.name in by_source]


def levels(objects, lods):
    """The LOD objects of `objects` level by level: [[level 1's], [level 2's], ...]."""
    by_level = {}
    for _, lv in chains(objects, lods):
        for lod, link in lv:
            by_level.setdefault(link.level, []).append(lod)
    return [by_level[k] for k in sorted(by_level)]


@contextlib.contextmanager
def _fbx_names(context, objects, lods):
    """For the export only: each original named `<name>_LOD0`, and the levels that hang from no
    parent under one empty named after the character. Yields the objects added (the empty)."""
    from .lod import lod_name
    renamed, moved, empty = [], [], None
    try:
        for o in objects:
            old, wanted = o.name, lod_name(o.name, 0)
            o.name = wanted
            renamed.append((o, old))
            if o.name != wanted:
                raise FaceKeepError(f"cannot name {old!r} {wanted!r} for the FBX's LOD chain: another object has "
                                    "that name; rename it")
        top = [o for o in list(objects) + list(lods) if o.parent is None]
        if top:
            empty = bpy.data.objects.new(renamed[0][1], None)
            context.scene.collection.objects.link(empty)
            for o in top:
                world = o.matrix_world.copy()
                o.parent = empty
                o.matrix_world = world
                moved.append((o, world))
        yield [empty] if empty is not None else []
    finally:
        for o, world in moved:
            o.parent = None
            o.matrix_world = world
        if empty is not None:
            bpy.data.objects.remove(empty)
        for o, old in reversed(renamed):
            o.name = old


def _with_armatures(objects):
    """The objects and every object they hang from (an armature: its skin goes with the meshes)."""
    out, seen = [], set()
    for o in objects:
        while o is not None and o.name not in seen:
            seen.add(o.name)
            out.append(o)
            o = o.parent
    return out


def _export(context, objects, tmp, fmt):
    view_layer = context.view_layer
    selected = [o for o in context.selected_objects]
    active = view_layer.objects.active
    objects = _with_armatures(objects)
    try:
        for o in selected:
            o.select_set(False)
        for o in objects:
            o.select_set(True)
        view_layer.objects.active = objects[0]
        if fmt == "GLB":
            fix_numpy_bool()
            res = bpy.ops.export_scene.gltf(filepath=tmp, export_format='GLB', use_selection=True,
                                            export_apply=True)
        elif fmt == "FBX":
            res = bpy.ops.export_scene.fbx(filepath=tmp, use_selection=True, use_mesh_modifiers=True)
        else:
            res = bpy.ops.wm.obj_export(filepath=tmp, export_selected_objects=True, apply_modifiers=True,
                                        export_materials=False)
        if 'FINISHED' not in res or not os.path.exists(tmp):
            raise FaceKeepError(f"the {fmt} exporter did not write a file")
    finally:
        for o in objects:
            o.select_set(False)
        for o in selected:
            o.select_set(True)
        view_layer.objects.active = active
