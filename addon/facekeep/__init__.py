"""FaceKeep: automatic LOD weights that keep the face of human characters.

The native core lives in ``facekeep._native`` (built by CMake into this folder).
This package imports without Blender (bpy is only imported by register()), so
the native module and ``facekeep.core`` can be tested with plain Python.
"""

bl_info = {
    "name": "FaceKeep",
    "author": "FaceKeep team",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > FaceKeep",
    "description": "Find the face of a humanoid mesh and weight decimation to keep it",
    "category": "Mesh",
}


# The native module's API level this Python code is written for; CMake reads this line
# and builds it into _native.api, so a module left in the tree by an older build is refused.
NATIVE_API = 3


def native_status():
    """Return (module or None, message) for the native core, never raising."""
    try:
        from . import _native
    except ImportError as exc:  # missing, or built for another Python
        return None, f"FaceKeep native core not available: {exc}"
    api = getattr(_native, "api", 1)
    if api != NATIVE_API:
        return None, (f"FaceKeep native core is stale (API {api}, this add-on needs {NATIVE_API}): "
                      "rebuild it with scripts/build.sh")
    return _native, f"native core {getattr(_native, '__version__', '?')} loaded"


_modules = ()


def register():
    """Registered in order: properties (and preferences), operators, panels."""
    global _modules
    from .ui import operators, panels, properties
    _modules = (properties, operators, panels)
    for m in _modules:
        m.register()


def unregister():
    for m in reversed(_modules):
        m.unregister()
