"""Detection on characters no constant was chosen on (a benchmark, not a test):

    blender -b --factory-startup --python scripts/bench_heldout.py -- [--out DIR] [--limit N] [--set name=value ...]

The held-out set: the other human heads of UFO:AI (ufoai-data's 0models.pk3, the same
package as the two sample heads, head01, fetched by `blend_samples/fetch.sh all`): the
soldiers' male head02-16 and female head02-17, the civilians' male head01-04 and female
head01a-04a, each with its own texture, built as the samples are (+Z up, face toward -Y)
into blend_samples/cache/heldout/. There is no hand-set face box for them: per head the
status, confidence, up axis, renders and seconds, and a contact sheet (DIR/heldout.png: per
head the textured front view and the weights as a heat map, blue 0 to red 1) to judge by eye
whether the weights lie on the face. DIR/heldout.json holds the rows.
"""
import argparse
import dataclasses
import importlib.util
import json
import os
import sys
import tempfile
import time
import zipfile

import bpy
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from facekeep.blender import evaluate, scene_io, write  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.blender.render import BlenderRenderer  # noqa: E402
from facekeep.core.images import encode_png, heat_colors  # noqa: E402
from facekeep.core.settings import from_pairs  # noqa: E402

PK3 = "/usr/share/games/ufoai/base/0models.pk3"
HEADS = ([("soldiers/male", f"head{i:02d}", "a.png") for i in range(2, 17)] +
         [("soldiers/female", f"head{i:02d}", "a.png") for i in range(2, 18)] +
         [("civilians/male", f"head{i:02d}", ".jpg") for i in range(1, 5)] +
         [("civilians/female", f"head{i:02d}a", ".jpg") for i in range(1, 5)])
SIDE = 160  # px per picture on the contact sheet


def builders():
    spec = importlib.util.spec_from_file_location("build_samples", os.path.join(ROOT, "blend_samples",
                                                                                "build_samples.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def read_md2(path):
    """Frame 0 of a Quake II model: (positions (V, 3), triangles (T, 3), UVs per corner (T, 3, 2)).
    Read here, not through assimp: assimp 5.2 refuses most UFO:AI heads ("Some offsets are
    outside the file": their headers count GL commands the files do not hold, which a mesh
    does not need)."""
    data = open(path, "rb").read()
    head = np.frombuffer(data[:68], "<i4")
    if data[:4] != b"IDP2" or head[1] != 8:
        raise ValueError(f"{path}: not an MD2 file")
    skin_w, skin_h, _, _, n_vert, n_st, n_tri = (int(x) for x in head[2:9])
    ofs_st, ofs_tri, ofs_frames = int(head[12]), int(head[13]), int(head[14])
    st = np.frombuffer(data, "<i2", 2 * n_st, ofs_st).reshape(-1, 2).astype(np.float64)
    tri = np.frombuffer(data, "<i2", 6 * n_tri, ofs_tri).reshape(-1, 6).astype(np.int64)
    scale = np.frombuffer(data, "<f4", 3, ofs_frames).astype(np.float64)
    shift = np.frombuffer(data, "<f4", 3, ofs_frames + 12).astype(np.float64)
    packed = np.frombuffer(data, np.uint8, 4 * n_vert, ofs_frames + 40).reshape(-1, 4)
    positions = packed[:, :3] * scale + shift
    if tri[:, :3].max() >= n_vert or tri[:, 3:].max() >= n_st or tri.min() < 0:
        raise ValueError(f"{path}: triangle indices out of range")
    uv = np.stack([st[tri[:, 3:], 0] / skin_w, 1.0 - st[tri[:, 3:], 1] / skin_h], axis=-1)
    # Quake's triangles wind clockwise seen from outside
    return positions, tri[:, [0, 2, 1]], uv[:, [0, 2, 1]]


def md2_object(samples, md2, texture):
    positions, triangles, uv = read_md2(md2)
    me = bpy.data.meshes.new(os.path.splitext(os.path.basename(md2))[0])
    me.from_pydata(positions.tolist(), [], triangles.tolist())
    layer = me.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", uv.reshape(-1).astype(np.float32))
    me.materials.append(samples.textured_material("Skin", texture))
    me.validate()
    # shaded smooth, as the game shows it (MD2 keeps a normal per vertex)
    me.polygons.foreach_set("use_smooth", np.ones(len(me.polygons), bool))
    obj = bpy.data.objects.new(me.name, me)
    bpy.context.scene.collection.objects.link(obj)
    # Quake models look along +X: a quarter turn puts the face toward -Y, as the samples
    return samples.normalise(rotate_z_deg=-90.0)


def build(samples, folder, stem, texture_suffix, out_dir):
    """The head as a .blend (kept when built before); None when the package lacks it."""
    name = f"{folder.replace('/', '_')}_{stem}"
    target = os.path.join(out_dir, name + ".blend")
    if os.path.exists(target):
        return name, target
    pk3 = samples.deb_path(PK3)
    with zipfile.ZipFile(pk3) as z, tempfile.TemporaryDirectory() as tmp:
        members = [f"models/{folder}/{stem}.md2", f"models/{folder}/{stem}{texture_suffix}"]
        if not all(m in z.namelist() for m in members):
            return name, None
        for m in members:
            z.extract(m, tmp)
        samples.reset()
        base = os.path.join(tmp, "models", folder)
        md2_object(samples, os.path.join(base, stem + ".md2"), os.path.join(base, stem + texture_suffix))
        for img in bpy.data.images:
            if img.source == 'FILE' and not img.packed_file:
                img.pack()
        bpy.ops.wm.save_as_mainfile(filepath=target, compress=True)
    return name, target


def fit(image, side=SIDE):
    """Nearest-neighbour resize of a square picture to side x side."""
    h, w = image.shape[:2]
    ys = (np.arange(side) * h // side).clip(0, h - 1)
    xs = (np.arange(side) * w // side).clip(0, w - 1)
    return image[ys][:, xs]


def measure(name, path, settings):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    t0 = time.perf_counter()
    result = DetectJob(bpy.context, settings, objects=objects).run(report=lambda m: None)
    row = {"head": name, "status": result.status, "confidence": result.metrics.confidence,
           "up_axis": result.metrics.up_axis, "up_axis_detected": result.metrics.up_axis_detected,
           "renders": result.metrics.renders, "seconds": round(time.perf_counter() - t0, 2),
           "detect_seconds": round(result.timings["detect"], 3), "render_seconds": round(result.timings["render"], 3),
           "face_vertices": result.metrics.face_vertices, "vertices": result.metrics.vertices,
           "message": result.message}
    pos, _, _ = scene_io.world_arrays(objects)
    shown = scene_io.rendered_objects(bpy.context)
    # the weights as a colour attribute before the renderer copies the meshes (as a run's
    # renderer does, so an inside-out head is shown turned outward here too)
    layers = []
    for o in objects:
        w = write.group_weights(o, settings.group_name)
        a = o.data.color_attributes.new("FaceKeep heat", 'FLOAT_COLOR', 'POINT')
        a.data.foreach_set("color", np.c_[heat_colors(w), np.ones(len(w), np.float32)].ravel())
        o.data.color_attributes.active_color = a
        layers.append((o, a))
    with BlenderRenderer(shown, pos, dataclasses.replace(settings, resolution=256)) as renderer:
        textured = renderer.render(evaluate.FRONT, "realistic").image
        heat = renderer.render(evaluate.FRONT, "weights").image
    for o, a in layers:
        o.data.color_attributes.remove(a)
    return row, np.hstack([fit(textured), fit(heat)])


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("--out", default=os.path.join(ROOT, "build", "heldout"))
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = p.parse_args(argv)
    settings = from_pairs(args.set)
    samples = builders()
    cache = os.path.join(ROOT, "blend_samples", "cache", "heldout")
    os.makedirs(cache, exist_ok=True)
    os.makedirs(args.out, exist_ok=True)
    if not os.path.exists(samples.deb_path(PK3)):
        raise SystemExit(f"{samples.deb_path(PK3)} is missing: run `bash blend_samples/fetch.sh all` first")
    rows, tiles = [], []
    for folder, stem, suffix in HEADS[:args.limit]:
        try:
            name, path = build(samples, folder, stem, suffix, cache)
        except Exception as exc:  # a file assimp cannot convert: the others go on
            print(f"HELDOUT models/{folder}/{stem}: not built ({type(exc).__name__}: {exc})", flush=True)
            continue
        if path is None:
            print(f"HELDOUT {name}: not in the package, skipped", flush=True)
            continue
        row, tile = measure(name, path, settings)
        rows.append(row)
        tiles.append(tile)
        print(f"HELDOUT {name:32s} {row['status']:7s} conf {row['confidence']:.2f} up {row['up_axis']:>2s}"
              f"{'' if row['up_axis_detected'] else '?'} renders {row['renders']:3d} {row['seconds']:5.2f} s "
              f"(detect {row['detect_seconds']:.2f}) face {row['face_vertices']}/{row['vertices']}", flush=True)
    if tiles:
        per_row = 4  # heads per line of the sheet, two pictures each
        blank = np.zeros_like(tiles[0])
        lines = [np.hstack(tiles[i:i + per_row] + [blank] * (per_row - len(tiles[i:i + per_row])))
                 for i in range(0, len(tiles), per_row)]
        with open(os.path.join(args.out, "heldout.png"), "wb") as f:
            f.write(encode_png(np.vstack(lines)))
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "no_face", "error")}
    seconds = sorted(r["seconds"] for r in rows)
    summary = {"settings": settings.to_dict(), "counts": counts, "heads": len(rows),
               "median_seconds": seconds[len(seconds) // 2] if seconds else None, "rows": rows}
    with open(os.path.join(args.out, "heldout.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(f"HELDOUT {counts} of {len(rows)} heads; median {summary['median_seconds']} s in-process; "
          f"sheet {os.path.join(args.out, 'heldout.png')}", flush=True)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
