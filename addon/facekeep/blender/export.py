"""Exporting the LOD: the character with its modifiers (the FaceKeep Decimate) applied."""
import os

import bpy

from ..core.errors import FaceKeepError
from .compat import fix_numpy_bool


def export_lod(context, objects, path, fmt):
    """Write `objects` (modifiers applied) to path as GLB, FBX or OBJ; the selection and the
    active object are restored afterwards. The file is written next to its target and
    renamed, so a failure leaves no half-written file."""
    ext = {"GLB": ".glb", "FBX": ".fbx", "OBJ": ".obj"}[fmt]
    if not path.lower().endswith(ext):
        path = os.path.splitext(path)[0] + ext
    tmp = path + ".part" + ext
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
            raise FaceKeepError(f"the {fmt} exporter did not write {path}")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
        for o in objects:
            o.select_set(False)
        for o in selected:
            o.select_set(True)
        view_layer.objects.active = active
    return path
