"""The add-on zip that the build produces installs and enables in Blender, registers its
operators and panel, and disables cleanly (into a temporary scripts folder)."""
import glob
import os
import sys
import tempfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402  (puts addon/ on sys.path; removed again below)

sys.path.remove(os.path.join(fkt.ROOT, "addon"))
sys.modules.pop("facekeep", None)
zips = sorted(glob.glob(os.path.join(fkt.ROOT, "build", "facekeep-addon-*.zip")))
fkt.check(bool(zips), "the build made an add-on zip")
scripts = tempfile.mkdtemp()
os.makedirs(os.path.join(scripts, "addons"))
bpy.context.preferences.filepaths.script_directory = scripts
bpy.utils.refresh_script_paths()
bpy.ops.preferences.addon_install(filepath=zips[-1], target='PREFS')
fkt.check(os.path.isfile(os.path.join(scripts, "addons", "facekeep", "__init__.py")), "installed into the scripts folder")
bpy.ops.preferences.addon_enable(module="facekeep")
import facekeep  # noqa: E402
fkt.check(facekeep.__file__.startswith(scripts), f"the installed copy is the one loaded ({facekeep.__file__})")
mod, msg = facekeep.native_status()
fkt.check(mod is not None, f"the zip carries a native core that loads ({msg})")
fkt.check(hasattr(bpy.ops.object, "facekeep_detect") and "VIEW3D_PT_facekeep" in dir(bpy.types),
          "operators and panel are registered")
fkt.check(hasattr(bpy.context.scene, "facekeep"), "settings are on the scene")
bpy.ops.preferences.addon_disable(module="facekeep")
fkt.check(not hasattr(bpy.types, "VIEW3D_PT_facekeep"), "disable unregisters the panel")

# without the native module (missing, or built for another Python) it still enables
installed = os.path.join(scripts, "addons", "facekeep")
for f in os.listdir(installed):
    if f.startswith("_native"):
        os.remove(os.path.join(installed, f))
for name in [m for m in sys.modules if m == "facekeep" or m.startswith("facekeep.")]:
    del sys.modules[name]
bpy.ops.preferences.addon_enable(module="facekeep")
import facekeep  # noqa: E402,F811
mod, msg = facekeep.native_status()
fkt.check(mod is None and "not available" in msg, f"no native core: enabled, and it says so ({msg})")
fkt.check(hasattr(bpy.types, "VIEW3D_PT_facekeep"), "no native core: the panel is still there")
bpy.ops.preferences.addon_disable(module="facekeep")
fkt.done()
