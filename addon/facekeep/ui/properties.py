"""The panel's settings, stored on the scene, and their conversion to core Settings."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core.settings import Settings

CASCADE_FILES = {
    "ALT2": "haarcascades/haarcascade_frontalface_alt2.xml",
    "DEFAULT": "haarcascades/haarcascade_frontalface_default.xml",
    "ALT": "haarcascades/haarcascade_frontalface_alt.xml",
    "LBP_IMPROVED": "lbpcascades/lbpcascade_frontalface_improved.xml",
    "LBP": "lbpcascades/lbpcascade_frontalface.xml",
}


class FaceKeepSettings(bpy.types.PropertyGroup):
    engine: EnumProperty(
        name="Engine", description="Render engine of the realistic (textured) pass",
        items=[("WORKBENCH", "Workbench", "Fast: texture colours with studio light"),
               ("EEVEE", "EEVEE", "Materials with real-time lighting"),
               ("CYCLES", "Cycles", "Path-traced materials (slow on the CPU)")],
        default="WORKBENCH")
    pass_realistic: BoolProperty(name="Realistic", default=True,
                                 description="Render with materials and textures")
    pass_shading: BoolProperty(name="Shading", default=True,
                               description="Render the untextured grey model with studio light")
    pass_occlusion: BoolProperty(name="Occlusion", default=False,
                                 description="Render ambient occlusion only (Cycles, slower)")
    sampling: EnumProperty(
        name="Sampling", items=[("DYNAMIC", "Dynamic", "Geosphere levels until enough views found a face"),
                                ("FIXED", "Fixed", "A latitude/longitude grid of views")],
        default="DYNAMIC")
    n_long: IntProperty(name="Longitudes", default=8, min=1, max=64)
    n_lat: IntProperty(name="Latitudes", default=3, min=1, max=32)
    hit_threshold: IntProperty(name="Hit Views", default=3, min=1, max=100,
                               description="Stop sampling once this many view directions found a face")
    max_level: IntProperty(name="Max Level", default=2, min=0, max=4,
                           description="Last geosphere level (0: 4 views, 1: +12, 2: +48, 3: +192)")
    resolution: IntProperty(name="Resolution", default=512, min=64, max=4096, subtype='PIXEL')
    cascade_alt2: BoolProperty(name="Haar alt2", default=True)
    cascade_default: BoolProperty(name="Haar default", default=False)
    cascade_alt: BoolProperty(name="Haar alt", default=False)
    cascade_lbp_improved: BoolProperty(name="LBP improved", default=True)
    cascade_lbp: BoolProperty(name="LBP", default=False)
    refine: BoolProperty(name="Close-ups", default=True,
                         description="Render close-up views around the found face and score again")
    up_axis: EnumProperty(name="Up Axis", items=[(a, a, f"The character's up axis is {a}")
                                                 for a in ("Z", "Y", "X", "-Z", "-Y", "-X")], default="Z")
    scope: EnumProperty(
        name="Character", items=[("ACTIVE_CHILDREN", "Active + Children",
                                  "The active object and its mesh children (an armature's meshes)"),
                                 ("SELECTED", "Selected Meshes", "Every selected mesh object")],
        default="ACTIVE_CHILDREN")
    importance: FloatProperty(name="Importance", default=1.0, min=0.0, max=100.0,
                              description="A in the exported weights 1 + A * importance")
    group_name: StringProperty(name="Vertex Group", default="FaceKeep")
    decimate_ratio: FloatProperty(name="Ratio", default=0.1, min=0.001, max=1.0,
                                  description="Decimate ratio (share of triangles kept)")

    def to_settings(self, prefs=None):
        cascades = tuple(path for key, path in CASCADE_FILES.items()
                         if getattr(self, "cascade_" + key.lower()))
        passes = tuple(p for p in ("realistic", "shading", "occlusion") if getattr(self, "pass_" + p))
        return Settings(engine=self.engine, passes=passes, sampling=self.sampling, n_long=self.n_long,
                        n_lat=self.n_lat, hit_threshold=self.hit_threshold, max_level=self.max_level,
                        resolution=self.resolution, cascades=cascades,
                        cascade_dir=(prefs.cascade_dir if prefs else ""), up_axis=self.up_axis,
                        importance=self.importance, group_name=self.group_name,
                        decimate_ratio=self.decimate_ratio, refine=self.refine)


class FaceKeepPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__.rsplit(".", 1)[0]

    cascade_dir: StringProperty(
        name="Cascade Folder", subtype='DIR_PATH', default="",
        description="Folder holding OpenCV's haarcascades/ and lbpcascades/ (empty: found automatically, "
                    "Debian's opencv-data puts them in /usr/share/opencv4)")
    temp_dir: StringProperty(name="Temporary Folder", subtype='DIR_PATH', default="",
                             description="Where renders are written while FaceKeep runs (empty: the system's)")

    def draw(self, context):
        from .. import native_status
        layout = self.layout
        layout.prop(self, "cascade_dir")
        layout.prop(self, "temp_dir")
        mod, msg = native_status()
        layout.label(text=msg, icon='CHECKMARK' if mod else 'ERROR')


def preferences(context):
    addon = context.preferences.addons.get(FaceKeepPreferences.bl_idname)
    return addon.preferences if addon else None


classes = (FaceKeepSettings, FaceKeepPreferences)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.facekeep = bpy.props.PointerProperty(type=FaceKeepSettings)


def unregister():
    del bpy.types.Scene.facekeep
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
