"""The add-on zip that the build produces installs and enables in Blender, registers its
operators and panel, and disables cleanly: on 4.2+ as an extension (validate, install-file,
enabled in a fresh Blender, into a temporary user folder), before 4.2 as a legacy add-on
(into a temporary scripts folder), with and without the native module."""
import glob
import os
import subprocess
import sys
import tempfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402  (puts addon/ (ADDON_PARENT) on sys.path; removed again below)

sys.path.remove(fkt.ADDON_PARENT)
sys.modules.pop("facekeep", None)
build = os.environ.get("FACEKEEP_BUILD_DIR", "build")
zips = sorted(glob.glob(os.path.join(fkt.ROOT, build, "facekeep-addon-*.zip")))
fkt.check(bool(zips), f"the build made an add-on zip in {build}/")


def as_extension(zip_path):
    """Blender 4.2+: validate the zip, install it into a temporary user folder and enable it,
    then check in a new Blender that it is enabled, its native core loads, its operators run."""
    env = dict(os.environ, BLENDER_USER_RESOURCES=tempfile.mkdtemp())
    blender = bpy.app.binary_path
    v = subprocess.run([blender, "--command", "extension", "validate", zip_path], capture_output=True, text=True,
                       env=env, timeout=300)
    fkt.check(v.returncode == 0, f"extension validate: {v.returncode} {v.stdout[-400:]} {v.stderr[-400:]}")
    i = subprocess.run([blender, "--command", "extension", "install-file", "--repo", "user_default", "--enable",
                        zip_path], capture_output=True, text=True, env=env, timeout=300)
    fkt.check(i.returncode == 0, f"extension install-file: {i.returncode} {i.stdout[-400:]} {i.stderr[-400:]}")
    probe = ("import sys, bpy, addon_utils\n"
             "name = 'bl_ext.user_default.facekeep'\n"
             "mod = sys.modules.get(name)\n"
             "ok = mod is not None and addon_utils.check(name)[1]\n"
             "native, msg = mod.native_status() if mod else (None, 'not loaded')\n"
             "print('PROBE', ok, native is not None, hasattr(bpy.ops.object, 'facekeep_detect'), "
             "'VIEW3D_PT_facekeep' in dir(bpy.types), msg)\n")
    p = subprocess.run([blender, "--background", "--python-expr", probe], capture_output=True, text=True, env=env,
                       timeout=300)
    line = next((ln for ln in p.stdout.splitlines() if ln.startswith("PROBE")), "PROBE missing " + p.stderr[-300:])
    fkt.check(line.startswith("PROBE True True True True"), f"installed extension enabled with its core: {line}")


def as_legacy_addon(zip_path):
    """Before 4.2: Preferences > Add-ons > Install into a temporary scripts folder."""
    scripts = tempfile.mkdtemp()
    os.makedirs(os.path.join(scripts, "addons"))
    bpy.context.preferences.filepaths.script_directory = scripts
    bpy.utils.refresh_script_paths()
    bpy.ops.preferences.addon_install(filepath=zip_path, target='PREFS')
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


if bpy.app.version >= (4, 2, 0):
    as_extension(zips[-1])
else:
    as_legacy_addon(zips[-1])
fkt.done()
