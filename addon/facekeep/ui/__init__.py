"""Blender UI: properties, preferences, operators and panels (registered by the package)."""
