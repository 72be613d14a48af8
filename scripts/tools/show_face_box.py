"""A sample's ground-truth face box and the detection's weights, drawn (a check, not a test):

    blender -b --factory-startup --python scripts/tools/show_face_box.py -- SAMPLE [--out PNG] [--no-detect]

Renders the sample's face from the front (orthographic, flat-lit texture, the manifest's box
and some of the head around it), outlines the box (yellow) and marks every vertex position in
front of the box's back: green inside the box, outside red (weight >= 0.5), orange (> 0) or
blue (0). --no-detect skips the detection (every vertex blue or green). Prints each marked
position with its weight. The samples face -Y (blend_samples/README.md).
"""
import argparse
import json
import os
import sys

import bpy
import mathutils
import numpy as np
from bpy_extras.object_utils import world_to_camera_view

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from facekeep.blender import scene_io, write  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.core import report  # noqa: E402
from facekeep.core.files import atomic_path  # noqa: E402
from facekeep.core.images import encode_png  # noqa: E402
from facekeep.core.settings import Settings  # noqa: E402

SIZE = 768
COLOURS = {"inside": (0, 255, 0), "strong": (255, 0, 0), "weak": (255, 160, 0), "none": (0, 160, 255)}


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("sample")
    p.add_argument("--out", default=None)
    p.add_argument("--no-detect", action="store_true")
    p.add_argument("--samples-dir", default=os.path.join(ROOT, "blend_samples", "cache"))
    args = p.parse_args(argv)
    with open(os.path.join(ROOT, "blend_samples", "manifest.json")) as f:
        entry = {s["name"]: s for s in json.load(f)["samples"]}[args.sample]
    box = entry.get("face_box")
    if not box:
        raise SystemExit(f"{args.sample} has no face box (a negative)")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(args.samples_dir, args.sample + ".blend"), load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    pos, normals, _ = scene_io.world_arrays(objects)
    if args.no_detect:
        weights = np.zeros(len(pos), np.float32)
    else:
        settings = Settings()
        result = DetectJob(bpy.context, settings, objects=objects).run(report=lambda m: None)
        print(f"detection: {result.status}, confidence {result.metrics.confidence:.2f}")
        weights = np.concatenate([write.group_weights(o, settings.group_name) for o in objects])

    lo, hi = np.asarray(box["min"], np.float64), np.asarray(box["max"], np.float64)
    centre, extent = 0.5 * (lo + hi), hi - lo
    scene = bpy.context.scene
    cam = bpy.data.objects.new("show_face_box", bpy.data.cameras.new("show_face_box"))
    cam.data.type = 'ORTHO'
    cam.data.ortho_scale = 2.2 * float(max(extent[0], extent[2]))
    cam.data.clip_end = 1e6
    cam.location = (centre[0], lo[1] - 10.0 * float(extent.max()), centre[2])
    cam.rotation_euler = (np.pi / 2, 0.0, 0.0)  # looking along +Y, Z up
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.display.shading.light = 'FLAT'
    scene.display.shading.color_type = 'TEXTURE'
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    bpy.ops.render.render()
    result_image = bpy.data.images["Render Result"]
    tmp = os.path.join(bpy.app.tempdir or "/tmp", "show_face_box.png")
    result_image.save_render(tmp)
    img = bpy.data.images.load(tmp)
    w, h = img.size
    rgb = (np.array(img.pixels[:], np.float32).reshape(h, w, 4)[::-1, :, :3] * 255).round().astype(np.uint8).copy()

    def pixel(p):
        v = world_to_camera_view(scene, cam, mathutils.Vector([float(x) for x in p]))
        return int(v.x * w), int((1.0 - v.y) * h)

    (x0, y1), (x1, y0) = pixel((lo[0], lo[1], lo[2])), pixel((hi[0], lo[1], hi[2]))
    yellow = (255, 255, 0)
    rgb[max(y0, 0):min(y1, h - 1) + 1, np.clip([x0, x1], 0, w - 1)] = yellow
    rgb[np.clip([y0, y1], 0, h - 1), max(x0, 0):min(x1, w - 1) + 1] = yellow
    inside = report.inside_box(pos, box)
    keys, inverse = np.unique(np.round(pos, 5), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    wmax = np.zeros(len(keys), np.float32)
    np.maximum.at(wmax, inverse, weights)
    ins = np.zeros(len(keys), bool)
    np.logical_or.at(ins, inverse, inside)
    for k, p in enumerate(keys):
        if p[1] > hi[1]:  # behind the box: the back of the head
            continue
        px, py = pixel(p)
        if not (0 <= px < w and 0 <= py < h):
            continue
        kind = "inside" if ins[k] else ("strong" if wmax[k] >= 0.5 else ("weak" if wmax[k] > 0 else "none"))
        rgb[max(py - 3, 0):py + 4, max(px - 3, 0):px + 4] = COLOURS[kind]
        print(f"{kind:6s} x {p[0]:10.4f} y {p[1]:10.4f} z {p[2]:10.4f} weight {wmax[k]:.2f}")
    q = report.detection_quality(pos, normals, weights, box)
    print(f"precision {q.precision:.3f} recall {q.recall:.3f} ({q.face_box_vertices} vertices in the box)")
    out = args.out or os.path.join(os.getcwd(), f"{args.sample}_face_box.png")
    with atomic_path(out) as tmp_out:
        with open(tmp_out, "wb") as f:
            f.write(encode_png(rgb))
    print("wrote", out)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
