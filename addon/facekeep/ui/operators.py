"""Operators: they only orchestrate; the work is in blender/ and core/."""
import os

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import FaceKeepError
from .properties import preferences


def _character(context):
    from ..blender import scene_io
    return scene_io.character_objects(context, context.scene.facekeep.scope)


def _has_mesh_selection(context):
    obj = context.active_object
    if obj is None:
        return False
    return obj.type == 'MESH' or any(o.type == 'MESH' for o in obj.children_recursive) or \
        any(o.type == 'MESH' for o in context.selected_objects)


def _with_faces(objects, group_name):
    """The character's meshes that have faces (a part without any, as a game model's unused
    surface, has nothing to simplify and gets no group from Detect Face); each must have the
    face group."""
    objects = [o for o in objects if len(o.data.polygons)]
    if not objects:
        raise FaceKeepError("the selected meshes have no faces")
    missing = [o.name for o in objects if group_name not in o.vertex_groups]
    if missing:
        raise FaceKeepError(f"no '{group_name}' group on {', '.join(missing)}: run Detect Face first")
    return objects


class _CharacterOperator:
    """Operators on the character: poll, collect it, turn expected failures into reports."""

    @classmethod
    def poll(cls, context):
        return _has_mesh_selection(context)

    def execute(self, context):
        try:
            return self.run(context, _character(context))
        except FaceKeepError as exc:
            self.report({'ERROR'}, f"FaceKeep: {exc}")
            return {'CANCELLED'}


class OBJECT_OT_facekeep_detect(bpy.types.Operator):
    """Find the character's face and write it into a vertex group (Esc cancels)"""
    bl_idname = "object.facekeep_detect"
    bl_label = "Detect Face"
    bl_options = {'REGISTER', 'UNDO'}

    _job = None
    _timer = None
    _restore_mode = None

    @classmethod
    def poll(cls, context):
        return context.scene is not None and _has_mesh_selection(context)

    def _make_job(self, context):
        from .. import native_status
        from ..blender.job import DetectJob, mode_guard
        if native_status()[0] is None:
            raise FaceKeepError(native_status()[1])
        props = context.scene.facekeep
        prefs = preferences(context)
        settings = props.to_settings(prefs)
        objects = _character(context)
        self._restore_mode = mode_guard(context)
        temp = bpy.path.abspath(prefs.temp_dir) if prefs and prefs.temp_dir else None
        return DetectJob(context, settings, objects=objects, temp_dir=temp)

    def _report_result(self, context, result):
        kind = {'INFO'} if result.status == "ok" else {'WARNING'}
        self.report(kind, f"FaceKeep: {result.message} ({result.timings.get('total', 0):.1f} s)")

    def execute(self, context):
        try:
            job = self._make_job(context)
            result = job.run(report=print)
        except FaceKeepError as exc:
            self._restore()
            self.report({'ERROR'}, f"FaceKeep: {exc}")
            return {'CANCELLED'}
        except Exception as exc:  # the job has rolled back; say what broke instead of a traceback
            self._restore()
            self.report({'ERROR'}, f"FaceKeep failed: {type(exc).__name__}: {exc}")
            return {'CANCELLED'}
        self._restore()
        self._report_result(context, result)
        return {'FINISHED'}

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        try:
            self._job = self._make_job(context)
            self._job.start()
        except FaceKeepError as exc:
            self._cleanup(context)
            self.report({'ERROR'}, f"FaceKeep: {exc}")
            return {'CANCELLED'}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set("FaceKeep: rendering views... (Esc to cancel)")
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        if event.type == 'ESC':
            self._cleanup(context)
            self.report({'WARNING'}, "FaceKeep: cancelled, nothing was changed")
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            progress = self._job.step()
            if progress is not None:
                context.window_manager.progress_update(int(100 * progress.done / max(progress.total, 1)))
                context.workspace.status_text_set(
                    f"FaceKeep: {progress.done}/{progress.total} renders, {progress.message} (Esc to cancel)")
                return {'RUNNING_MODAL'}
            result = self._job.finish()
        except FaceKeepError as exc:
            self._cleanup(context)
            self.report({'ERROR'}, f"FaceKeep: {exc}")
            return {'CANCELLED'}
        except Exception as exc:  # never leave the temporary scene behind
            self._cleanup(context)
            self.report({'ERROR'}, f"FaceKeep failed: {type(exc).__name__}: {exc}")
            return {'CANCELLED'}
        self._cleanup(context, abort=False)
        self._report_result(context, result)
        return {'FINISHED'}

    def _restore(self):
        if self._restore_mode:
            self._restore_mode()
            self._restore_mode = None

    def _cleanup(self, context, abort=True):
        if self._job is not None and abort:
            self._job.abort()
        self._job = None
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
            wm.progress_end()
        if context.workspace:
            context.workspace.status_text_set(None)
        self._restore()


class OBJECT_OT_facekeep_add_decimate(_CharacterOperator, bpy.types.Operator):
    """Add or update a Decimate (Collapse) modifier that keeps the FaceKeep region denser"""
    bl_idname = "object.facekeep_add_decimate"
    bl_label = "Add Decimate"
    bl_options = {'REGISTER', 'UNDO'}

    def run(self, context, objects):
        from ..blender import write
        props = context.scene.facekeep
        objects = _with_faces(objects, props.group_name)
        height = write.model_height(objects, write.detected_up(objects, props.to_settings()))
        for o in objects:
            write.add_decimate(o, props.group_name, props.decimate_ratio, height)
        self.report({'INFO'}, f"FaceKeep: Decimate at ratio {props.decimate_ratio:g} on {len(objects)} object(s)")
        return {'FINISHED'}


class OBJECT_OT_facekeep_make_lods(_CharacterOperator, bpy.types.Operator):
    """Make <object>_LOD1, _LOD2, ... copies at the panel's ratios with FaceKeep's simplifier,
    which spends the triangles where the face group says (vertex groups, shape keys, UVs and
    modifiers carried over); re-running replaces them"""
    bl_idname = "object.facekeep_make_lods"
    bl_label = "Make LODs"
    bl_options = {'REGISTER', 'UNDO'}

    def run(self, context, objects):
        from ..blender import lod
        from ..core import lod as core_lod
        props = context.scene.facekeep
        try:
            ratios = core_lod.parse_ratios(props.lod_ratios)
        except ValueError as exc:
            raise FaceKeepError(str(exc)) from None
        objects = _with_faces(objects, props.group_name)
        wm = context.window_manager
        wm.progress_begin(0, len(ratios))
        try:
            report = lod.make_lods(context, objects, ratios, props.group_name,
                                   progress=lambda k, n: wm.progress_update(k))
        finally:
            wm.progress_end()
        counts = ", ".join(f"{r.ratio:g}: {r.triangles}" for r in report.ratios)
        notes = "; ".join(report.notes)
        self.report({'WARNING'} if notes else {'INFO'},
                    f"FaceKeep: LODs of {len(objects)} object(s), triangles {counts}" + (f"; {notes}" if notes else ""))
        return {'FINISHED'}


class OBJECT_OT_facekeep_review(bpy.types.Operator):
    """Show the FaceKeep weights in Weight Paint mode to inspect and touch them up"""
    bl_idname = "object.facekeep_review"
    bl_label = "Review Weights"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == 'MESH' and context.scene.facekeep.group_name in obj.vertex_groups

    def execute(self, context):
        obj = context.active_object
        obj.vertex_groups.active_index = obj.vertex_groups[context.scene.facekeep.group_name].index
        if obj.mode != 'WEIGHT_PAINT':
            bpy.ops.object.mode_set(mode='WEIGHT_PAINT')
        return {'FINISHED'}


class OBJECT_OT_facekeep_export_weights(_CharacterOperator, bpy.types.Operator, ExportHelper):
    """Export Simplygon-style decimation weights (1 + A * importance per vertex, per object)"""
    bl_idname = "object.facekeep_export_weights"
    bl_label = "Export Weights"
    filename_ext = ".weights"
    filter_glob: StringProperty(default="*.weights", options={'HIDDEN'})

    def run(self, context, objects):
        from ..blender import write
        props = context.scene.facekeep
        items = [(o.name, write.group_weights(o, props.group_name)) for o in objects]
        from ..core import files
        write.write_weights_file(self.filepath, items, props.importance,
                                 atomic=lambda p: files.atomic_path(p, protect=[bpy.data.filepath]))
        self.report({'INFO'}, f"FaceKeep: wrote {os.path.basename(self.filepath)}")
        return {'FINISHED'}


class OBJECT_OT_facekeep_export_lod(_CharacterOperator, bpy.types.Operator, ExportHelper):
    """Export the character with its modifiers applied (the decimated LOD), and its Make LODs
    levels as one LOD chain (FBX: _LOD0.._LODn names; GLB: MSFT_lod)"""
    bl_idname = "object.facekeep_export_lod"
    bl_label = "Export LOD"
    filename_ext = ".glb"
    format: EnumProperty(name="Format", items=[("GLB", "glTF binary", ""), ("FBX", "FBX", ""), ("OBJ", "OBJ", "")],
                         default="GLB")
    filter_glob: StringProperty(default="*.glb;*.fbx;*.obj", options={'HIDDEN'})

    def run(self, context, objects):
        from ..blender import export, lod
        lods = [x for o in objects for x in lod.existing_lods(o.name)]
        path = export.export_lod(context, objects, self.filepath, self.format, lods=lods)
        self.report({'INFO'}, f"FaceKeep: wrote {os.path.basename(path)}")
        return {'FINISHED'}


classes = (OBJECT_OT_facekeep_detect, OBJECT_OT_facekeep_add_decimate, OBJECT_OT_facekeep_make_lods,
           OBJECT_OT_facekeep_review,
           OBJECT_OT_facekeep_export_weights, OBJECT_OT_facekeep_export_lod)


def menu_func(self, context):
    layout = self.layout
    layout.separator()
    layout.operator(OBJECT_OT_facekeep_detect.bl_idname, icon='USER')
    layout.operator(OBJECT_OT_facekeep_add_decimate.bl_idname)
    layout.operator(OBJECT_OT_facekeep_make_lods.bl_idname)
    layout.operator(OBJECT_OT_facekeep_review.bl_idname)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.VIEW3D_MT_object.append(menu_func)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(menu_func)
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
