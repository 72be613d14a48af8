"""Compares samples built twice (by two Blenders, or before and after a builder change):

    blender -b --factory-startup --python blend_samples/compare_samples.py -- DIR_A DIR_B [NAME ...]

For each NAME.blend in both folders: the mesh objects' names, vertex and polygon counts, the
world-space vertex positions (the largest difference, in the sample's own units, and relative
to its height), the polygons' vertex lists, the corner normals, the UV coordinates, the smooth
flags and material indices, each slot's material and its
image's size, the vertex groups and the modifiers. Prints one line per sample and exits 1 when
any differs beyond float noise (1e-5 of the height; normals 1 degree). Also imported by
tests/blender/test_samples_rebuilt.py.
"""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "addon"))
from facekeep.blender import compat  # noqa: E402

TOLERANCE = 1e-5  # of the sample's height: float noise between importers and Blender versions
# custom normals are stored quantised and are set differently by the importers: Blender 3.4's
# COLLADA importer and the builder's own reader differ by up to 0.63 degrees on MakeHuman
NORMAL_DEGREES = 1.0


def angle(a, b):
    """The largest angle in degrees between corresponding normals of two flat arrays."""
    a, b = a.reshape(-1, 3), b.reshape(-1, 3)
    if not len(a):
        return 0.0
    cos = (a * b).sum(1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-12)
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max())


def material(mat):
    """A material as the renders see it: its viewport colour (Workbench), the Principled BSDF's
    inputs that are not linked, and the sizes of the images its nodes show."""
    if mat is None:
        return None
    nodes = mat.node_tree.nodes if mat.node_tree else []
    images = sorted(tuple(n.image.size) for n in nodes if n.type == 'TEX_IMAGE' and n.image)
    bsdf = {}
    for n in nodes:
        if n.type == 'BSDF_PRINCIPLED':
            # ("Specular" is "Specular IOR Level" from 4.0: one key for both)
            for name in ("Base Color", "Roughness", "Metallic", "Alpha", "Specular", "Specular IOR Level"):
                i = n.inputs.get(name)
                if i is not None:
                    value = i.default_value
                    bsdf[name.replace(" IOR Level", "")] = "linked" if i.is_linked else \
                        [round(v, 4) for v in value] if hasattr(value, "__len__") else round(value, 4)
    return (mat.name, [round(c, 4) for c in mat.diffuse_color], bsdf, images)


def describe(path):
    """What compare() looks at, from the .blend at `path` (opened; the current file is lost)."""
    bpy.ops.wm.open_mainfile(filepath=path)
    dg = bpy.context.evaluated_depsgraph_get()
    out = {}
    for o in sorted((o for o in bpy.context.scene.objects if o.type == 'MESH'), key=lambda o: o.name):
        me = o.evaluated_get(dg).to_mesh()
        co = np.empty(len(me.vertices) * 3, np.float64)
        me.vertices.foreach_get("co", co)
        m = np.array(o.matrix_world)
        co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
        loops = np.empty(len(me.loops), np.int64)
        me.loops.foreach_get("vertex_index", loops)
        normals = compat.corner_normals(me).astype(np.float64).ravel()
        uv = np.empty(len(me.loops) * 2, np.float64)
        if me.uv_layers.active:
            me.uv_layers.active.data.foreach_get("uv", uv)
        else:
            uv = np.zeros(0)
        sizes = np.empty(len(me.polygons), np.int64)
        me.polygons.foreach_get("loop_total", sizes)
        smooth = np.empty(len(me.polygons), bool)
        me.polygons.foreach_get("use_smooth", smooth)
        index = np.empty(len(me.polygons), np.int64)
        me.polygons.foreach_get("material_index", index)
        materials = [material(slot.material) for slot in o.material_slots]
        out[o.name] = {"co": co, "loops": loops, "normals": normals, "sizes": sizes, "uv": uv, "materials": materials,
                       "smooth": smooth, "material_index": index,
                       "custom_normals": bool(me.has_custom_normals),
                       "groups": sorted(g.name for g in o.vertex_groups),
                       "modifiers": [(md.type, md.name) for md in o.modifiers]}
        o.evaluated_get(dg).to_mesh_clear()
    return out


def compare(a, b):
    """The differences between two describe() results, as sentences (empty: the same)."""
    if sorted(a) != sorted(b):
        return [f"objects {sorted(a)} vs {sorted(b)}"]
    pts = np.concatenate([a[k]["co"] for k in a]) if a else np.zeros((1, 3))
    height = float(np.ptp(pts[:, 2])) or 1.0
    diffs = []
    for name in a:
        x, y = a[name], b[name]
        if len(x["co"]) != len(y["co"]) or len(x["sizes"]) != len(y["sizes"]):
            diffs.append(f"{name}: {len(x['co'])} vertices / {len(x['sizes'])} polygons vs "
                         f"{len(y['co'])} / {len(y['sizes'])}")
            continue
        moved = float(np.abs(x["co"] - y["co"]).max()) if len(x["co"]) else 0.0
        if moved > TOLERANCE * height:
            diffs.append(f"{name}: vertices moved by up to {moved:.3g} ({moved / height:.2g} of the height)")
        if not (np.array_equal(x["sizes"], y["sizes"]) and np.array_equal(x["loops"], y["loops"])):
            diffs.append(f"{name}: the polygons differ")
        turned = angle(x["normals"], y["normals"])
        if turned > NORMAL_DEGREES:
            diffs.append(f"{name}: corner normals turned by up to {turned:.2f} degrees")
        if x["uv"].shape != y["uv"].shape or (len(x["uv"]) and np.abs(x["uv"] - y["uv"]).max() > 1e-5):
            diffs.append(f"{name}: the UVs differ")
        # with custom normals the smooth flags mean different things (before 4.1 the custom
        # normals shade flat faces too, from 4.1 a flat face ignores them: 3.4's OBJ importer
        # leaves Mr. Fixit flat, 4.x's marks it smooth); the corner normals, compared above, are
        # what shading uses
        flags = ("material_index",) if x["custom_normals"] and y["custom_normals"] else ("smooth", "material_index")
        for key in flags:
            if not np.array_equal(x[key], y[key]):
                diffs.append(f"{name}: {key} differs on {int((x[key] != y[key]).sum())} polygons")
        for key in ("materials", "groups", "modifiers", "custom_normals"):
            if x[key] != y[key]:
                diffs.append(f"{name}: {key} {x[key]} vs {y[key]}")
    return diffs


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    dir_a, dir_b, names = argv[0], argv[1], argv[2:]
    names = names or sorted(f[:-6] for f in os.listdir(dir_a) if f.endswith(".blend"))
    bad = 0
    for name in names:
        pa, pb = (os.path.join(d, name + ".blend") for d in (dir_a, dir_b))
        if not (os.path.exists(pa) and os.path.exists(pb)):
            print(f"compare: {name}: missing in {'the first' if not os.path.exists(pa) else 'the second'} folder")
            bad += 1
            continue
        diffs = compare(describe(pa), describe(pb))
        print(f"compare: {name}: " + ("the same" if not diffs else "; ".join(diffs)))
        bad += bool(diffs)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
