"""FaceKeep core: settings, the view loop and the result, without bpy.

Everything here works on numpy arrays and a renderer object, so it runs under
plain Python (tests/python) as well as inside Blender.
"""
from .errors import FaceKeepError  # noqa: F401
from .settings import Settings  # noqa: F401
