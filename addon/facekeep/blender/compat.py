"""What differs between the Blenders FaceKeep runs in (3.4 to 5.x), decided at run time,
and work-arounds for Debian's Blender 3.4 with Debian's Python packages."""
import warnings

import bpy


def fix_numpy_bool():
    """Blender 3.4's glTF add-on still uses np.bool, which numpy 1.24 removed."""
    import numpy as np
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        missing = not hasattr(np, "bool")
    if missing:
        np.bool = bool


# Materials and worlds always render with their nodes from Blender 5.0, where `use_nodes` is
# deprecated (to be removed in 6.0; reading or setting it warns)
NODES_ALWAYS = (5, 0, 0)


def use_nodes(idblock):
    """Give a material or world its node tree (`use_nodes = True` before 5.0; from 5.0 it has
    one, and setting the flag only warns)."""
    if bpy.app.version < NODES_ALWAYS or idblock.node_tree is None:
        idblock.use_nodes = True


def uses_nodes(idblock):
    """Whether a material or world renders with its node tree."""
    if bpy.app.version < NODES_ALWAYS:
        return bool(idblock.use_nodes)
    return idblock.node_tree is not None


def engine_id(name):
    """The render engine id of WORKBENCH / EEVEE / CYCLES in this Blender: EEVEE is
    BLENDER_EEVEE before 4.2 and from 5.0, BLENDER_EEVEE_NEXT in 4.2-4.4 (read from the enum,
    not the version, so a build that differs still works)."""
    if name != "EEVEE":
        return {"WORKBENCH": "BLENDER_WORKBENCH", "CYCLES": "CYCLES"}[name]
    items = {e.identifier for e in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items}
    for candidate in ("BLENDER_EEVEE_NEXT", "BLENDER_EEVEE"):
        if candidate in items:
            return candidate
    return "BLENDER_EEVEE"


def _operator(path):
    """bpy.ops.a.b when this Blender has it, else None."""
    mod, name = path.split(".")
    ops = getattr(bpy.ops, mod)
    return getattr(ops, name) if hasattr(ops, name) and _exists(getattr(ops, name)) else None


def _exists(op):
    try:
        op.get_rna_type()
        return True
    except (KeyError, AttributeError, RuntimeError):
        return False


def importer(kind):
    """The import operator for STL, PLY or COLLADA in this Blender (the C++ wm.* ones where
    present, the old Python add-on ones before), or None when this Blender has none (COLLADA
    is absent from some builds and removed in 5.0)."""
    choices = {"STL": ("wm.stl_import", "import_mesh.stl"), "PLY": ("wm.ply_import", "import_mesh.ply"),
               "COLLADA": ("wm.collada_import",)}[kind]
    for path in choices:
        op = _operator(path)
        if op is not None:
            return op
    return None


def corner_normals(mesh):
    """(loops, 3) float32: the normal every face corner is shaded with (custom split normals
    included): `corner_normals` from 4.1, `calc_normals_split` + `loops[].normal` before."""
    import numpy as np
    out = np.empty(len(mesh.loops) * 3, np.float32)
    if hasattr(mesh, "corner_normals"):
        mesh.corner_normals.foreach_get("vector", out)
    else:
        mesh.calc_normals_split()
        mesh.loops.foreach_get("normal", out)
    return out.reshape(-1, 3)


def set_custom_normals(mesh, normals):
    """Give every face corner its own normal (`normals`: one 3-vector per loop). Before 4.1 the
    custom normals are used only with `use_auto_smooth` on; 4.1 removed the flag."""
    if hasattr(mesh, "use_auto_smooth"):
        mesh.use_auto_smooth = True
    mesh.normals_split_custom_set(normals)


def mesh_from_triangles(mesh, positions, triangles):
    """Fill an empty mesh with vertices (V, 3) and triangles (T, 3) from NumPy arrays in bulk
    (from_pydata takes Python lists: 2 s of tolist() alone for a 1.8M-triangle character's
    LODs). Before 4.0 a face's loop_total is set too; from 4.0 it follows from loop_start."""
    import numpy as np
    t = len(triangles)
    mesh.vertices.add(len(positions))
    mesh.loops.add(3 * t)
    mesh.polygons.add(t)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(positions, np.float32).ravel())
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(triangles, np.int32).ravel())
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * t, 3, dtype=np.int32))
    if bpy.app.version < (4, 0, 0):
        mesh.polygons.foreach_set("loop_total", np.full(t, 3, np.int32))
    mesh.update(calc_edges=True)
