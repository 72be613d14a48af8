"""FaceKeep: automatic LOD weights that keep the face of human characters.

The native core lives in ``facekeep._native`` (built by CMake into this folder).
This package imports without Blender, so the core and ``facekeep.core`` can be
tested with plain Python; Blender registration is added by the add-on layer.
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


def native_status():
    """Return (module or None, message) for the native core, never raising."""
    try:
        from . import _native
    except ImportError as exc:  # missing, or built for another Python
        return None, f"FaceKeep native core not available: {exc}"
    return _native, "native core loaded"


def register():
    pass


def unregister():
    pass
