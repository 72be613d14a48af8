"""Exporting the LOD: the character with its modifiers (the FaceKeep Decimate) applied."""
import os

import bpy

from ..core import files
from ..core.errors import FaceKeepError
from .compat import fix_numpy_bool


def export_lod(context, objects, path, fmt, atomic=None):
    """Write `objects` (modifiers applied) to path as GLB, FBX or OBJ; the selection and the
    active object are restored afterwards. The file is written under a temporary name and
    renamed (`atomic(path)`, core.files.atomic_path by default, which also refuses to
    replace the open .blend file), so a failure leaves no half-written file."""
    ext = {"GLB": ".glb", "FBX": ".fbx", "OBJ": ".obj"}[fmt]
    if not path.lower().endswith(ext):
        path = os.path.splitext(path)[0] + ext
    if atomic is None:
        def atomic(p):
            return files.atomic_path(p, protect=[bpy.data.filepath] if bpy.data.filepath else [])
    with atomic(path) as tmp:
        _export(context, objects, tmp, fmt)
    return path


def _export(context, objects, tmp, fmt):
    view_layer = context.view_layer
    selected = [o for o in context.selected_objects]
    active = view_layer.objects.active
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
