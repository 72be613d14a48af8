"""The panel's settings, stored on the scene, and their conversion to core Settings."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core.lod import DEFAULT_RATIOS
from ..core.settings import PASSES, Settings, panel_fields

# The cascades the panel offers as check boxes: key -> (file, label); the property is
# cascade_property(key); the panel draws one box per entry and the settings list the chosen
# ones in this order
CASCADE_FILES = {
    "ALT2": ("haarcascades/haarcascade_frontalface_alt2.xml", "Haar alt2"),
    "DEFAULT": ("haarcascades/haarcascade_frontalface_default.xml", "Haar default"),
    "ALT": ("haarcascades/haarcascade_frontalface_alt.xml", "Haar alt"),
    "LBP_IMPROVED": ("lbpcascades/lbpcascade_frontalface_improved.xml", "LBP improved"),
    "LBP": ("lbpcascades/lbpcascade_frontalface.xml", "LBP"),
}
# The passes (core.settings.PASSES) as check boxes: "pass_" + name -> (label, description)
PASS_LABELS = {"realistic": ("Realistic", "Render with materials and textures"),
               "shading": ("Shading", "Render the untextured grey model with studio light"),
               "occlusion": ("Occlusion", "Render ambient occlusion only (Cycles, slower)")}


def cascade_property(key):
    return "cascade_" + key.lower()


# How the panel presents some choices and values (names and ranges come from core/settings.py)
CHOICE_LABELS = {
    "engine": {"WORKBENCH": ("Workbench", "Fast: texture colours with studio light"),
               "EEVEE": ("EEVEE", "Materials with real-time lighting"),
               "CYCLES": ("Cycles", "Path-traced materials (slow on the CPU)")},
    "sampling": {"DYNAMIC": ("Dynamic", "Geosphere levels until enough views found a face"),
                 "FIXED": ("Fixed", "A latitude/longitude grid of views")},
}
SUBTYPES = {"resolution": 'PIXEL'}
OPEN_LOW_STEP = 0.001  # the smallest value the panel offers above an excluded lower bound


def _property(f):
    """A Blender property for a Settings field, from its metadata."""
    m = f.metadata
    common = {"name": m["label"], "description": m["help"][0].upper() + m["help"][1:], "default": f.default}
    if f.type is bool:
        return BoolProperty(**common)
    if f.type is str and m["choices"]:
        labels = CHOICE_LABELS.get(f.name, {})
        items = [(c, *labels.get(c, (c, f"{m['label']} {c}"))) for c in m["choices"]]
        return EnumProperty(items=items, **common)
    if f.type is str:
        return StringProperty(**common)
    lo, hi = m["range"]
    if m["open_low"]:
        lo += OPEN_LOW_STEP
    if f.type is int:
        return IntProperty(min=lo, max=hi, subtype=SUBTYPES.get(f.name, 'NONE'), **common)
    return FloatProperty(min=lo, max=hi, **common)


class FaceKeepSettings(bpy.types.PropertyGroup):
    """The panel's settings: one property per Settings field marked panel=True, plus the
    passes and cascades as check boxes and the character scope."""
    __annotations__ = {
        **{f.name: _property(f) for f in panel_fields()},
        **{"pass_" + p: BoolProperty(name=PASS_LABELS[p][0], default=p in Settings().passes,
                                     description=PASS_LABELS[p][1]) for p in PASSES},
        **{cascade_property(key): BoolProperty(name=label, default=path in Settings().cascades)
           for key, (path, label) in CASCADE_FILES.items()},
        "lod_ratios": StringProperty(
            name="LOD Ratios", default=",".join(f"{r:g}" for r in DEFAULT_RATIOS),
            description="Make LODs: the share of the triangles each LOD keeps, comma-separated; "
                        "object_LOD1 gets the first"),
        "scope": EnumProperty(
            name="Character", items=[("ACTIVE_CHILDREN", "Active + Children",
                                      "The active object and its mesh children (an armature's meshes)"),
                                     ("SELECTED", "Selected Meshes", "Every selected mesh object")],
            default="ACTIVE_CHILDREN"),
    }

    def to_settings(self, prefs=None):
        cascades = tuple(path for key, (path, _) in CASCADE_FILES.items() if getattr(self, cascade_property(key)))
        passes = tuple(p for p in PASSES if getattr(self, "pass_" + p))
        return Settings(**{f.name: _value(f, getattr(self, f.name)) for f in panel_fields()}, passes=passes,
                        cascades=cascades, cascade_dir=(prefs.cascade_dir if prefs else ""))


def _value(field, v):
    """Blender keeps floats in single precision: 0.1 reads back as 0.10000000149."""
    return float(f"{v:.7g}") if field.type is float else v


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
