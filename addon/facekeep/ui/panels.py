"""The FaceKeep tab in the 3D View's sidebar."""
import bpy


class _FaceKeepPanel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "FaceKeep"


class VIEW3D_PT_facekeep(_FaceKeepPanel, bpy.types.Panel):
    bl_label = "FaceKeep"

    def draw(self, context):
        from .. import native_status
        layout = self.layout
        props = context.scene.facekeep
        mod, msg = native_status()
        if mod is None:
            box = layout.box()
            box.label(text="Native core missing", icon='ERROR')
            for line in (msg[i:i + 48] for i in range(0, len(msg), 48)):
                box.label(text=line)
            return
        col = layout.column()
        col.prop(props, "scope", text="")
        col.prop(props, "group_name", text="Group")
        col.operator("object.facekeep_detect", icon='USER')
        obj = context.active_object
        from ..blender.write import stored  # (lazily: numpy)
        info = stored(obj)
        if info:
            box = layout.box()
            ok = info.status == "ok"
            if ok and info.review:
                box.label(text="Face found: review it", icon='ERROR')
            else:
                box.label(text="Face found" if ok else "No face found", icon='CHECKMARK' if ok else 'INFO')
            col = box.column(align=True)
            col.label(text=f"Confidence: {info.confidence:.2f}" + (" (borderline)" if ok and info.review else ""))
            col.label(text=f"Boxes: {info.boxes}  Views: {info.views}")
            col.label(text=f"Face vertices: {info.face_vertices}")
            col.label(text=f"Time: {info.seconds:.1f} s")
        col = layout.column(align=True)
        col.prop(props, "decimate_ratio")
        col.operator("object.facekeep_add_decimate", text="Add Decimate", icon='MOD_DECIM')
        col = layout.column(align=True)
        col.prop(props, "lod_ratios", text="LODs")
        col.operator("object.facekeep_make_lods", text="Make LODs", icon='MOD_DECIM')
        levels = _lod_levels(obj)
        if levels:
            box = layout.box().column(align=True)
            for link in levels:
                box.label(text=f"LOD{link.level}: {link.triangles} tris, below {100 * link.screen_coverage:.3g} % "
                               "of the screen")
        layout.operator("object.facekeep_review", icon='WPAINT_HLT')
        col = layout.column(align=True)
        col.operator("object.facekeep_export_weights", text="Export Weights", icon='EXPORT')
        col.operator("object.facekeep_export_lod", text="Export LOD", icon='EXPORT')


def _lod_levels(obj):
    """The LodLinks of the LODs made of the active object (or of the object a LOD was made
    of, when the active one is a LOD), level by level."""
    if obj is None:
        return []
    from ..blender.lod import existing_lods
    from ..core.formats import LodLink
    own = LodLink.from_property(obj.get(LodLink.PROPERTY))
    source = own.source if own is not None else obj.name
    links = [LodLink.from_property(o.get(LodLink.PROPERTY)) for o in existing_lods(source)]
    return sorted((link for link in links if link is not None), key=lambda link: link.level)


class VIEW3D_PT_facekeep_settings(_FaceKeepPanel, bpy.types.Panel):
    bl_label = "Settings"
    bl_parent_id = "VIEW3D_PT_facekeep"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        props = context.scene.facekeep
        layout.use_property_split = True
        layout.prop(props, "engine")
        from ..core.settings import PASSES
        from .properties import CASCADE_FILES, cascade_property
        col = layout.column(heading="Passes", align=True)
        for p in PASSES:
            col.prop(props, "pass_" + p)
        layout.prop(props, "sampling")
        if props.sampling == "FIXED":
            layout.prop(props, "n_long")
            layout.prop(props, "n_lat")
        else:
            layout.prop(props, "hit_threshold")
            layout.prop(props, "max_level")
        layout.prop(props, "refine")
        layout.prop(props, "resolution")
        layout.prop(props, "up_axis")
        layout.prop(props, "detector")
        if props.detector != "CASCADES":
            from ..core.detectors import model_status
            path, message = model_status()
            layout.label(text=message, icon='CHECKMARK' if path else 'ERROR')
        col = layout.column(heading="Cascades", align=True)
        for key in CASCADE_FILES:
            col.prop(props, cascade_property(key))
        layout.prop(props, "importance")


classes = (VIEW3D_PT_facekeep, VIEW3D_PT_facekeep_settings)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
