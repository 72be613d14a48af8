"""Stylised characters, generated, with their face boxes (a benchmark, not a test; issue 28):

    blender -b --factory-startup --python blend_samples/build_stylised.py -- [--set tune|report|all]
        [--out DIR] [--limit N] [--only NAME,..] [--variants yaw90,lying,cm] [--setting name=value ...]

Block characters as games draw them: six boxes (head, body, two arms, two legs; about 80
triangles with a hat), every side of every box painted from one small texture atlas, the
face 8 x 8 texels on the head's front (eyes, optional brows and nose, a mouth, hair over the
brow, optionally bangs over one eye), skin tones from very light to very dark and non-human
(green, blue, grey), hats with a brim over the face, heads large (chibi) to small, heads
of 8 vertices or subdivided. Each character comes from its seed alone (random.Random(seed)),
so a set is reproducible without files. Negatives: the same bodies with a blank head (hair all
round, or skin without eyes or mouth) and without a head: these must come out "no face".

Sets: `tune` (seeds 0-11) is what constants may be chosen on; `report` (seeds 100-131) is what
the numbers are quoted on and is never tuned on; `fresh` (seeds 200-231) was added when changes
had been found by looking at the report set's misses (the brims, issue 28): it is for reporting
such changes and is never looked into (`all` runs tune and report). Same generator, so the held-out
sets are held out only in their draws, not their kind: say so when quoting them.

Ground truth: the face box is the head's front side (the whole 8 x 8 face, from the front
plane to a quarter of the head's depth behind it), with the character +Z up and its face
toward -Y. Scored as issue 28 says: the region is the vertices of weight >= 0.5, precision
the share of it inside the box, recall the share of the front-facing vertices in the box
(the corners of the painted face and any subdivision) with weight >= 0.25; also the share of
the weight inside the box (core.report.detection_quality's precision).

Per character: status, confidence, up axis, renders, seconds; DIR/stylised.json holds the rows
and a summary per set; DIR/stylised.png a contact sheet (textured front, weights).
"""
import argparse
import dataclasses
import importlib.util
import json
import math
import os
import random
import sys
import time

import bmesh
import bpy
import numpy as np
from mathutils import Matrix

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from facekeep.blender import compat, evaluate, scene_io, write  # noqa: E402
from facekeep.blender.job import DetectJob  # noqa: E402
from facekeep.blender.render import BlenderRenderer  # noqa: E402
from facekeep.core.images import heat_colors  # noqa: E402
from facekeep.core.report import detection_quality, inside_box  # noqa: E402
from facekeep.core.settings import from_pairs  # noqa: E402

# the held-out benchmark's contact sheet (fit, sheet), shared
_spec = importlib.util.spec_from_file_location("build_heldout", os.path.join(ROOT, "blend_samples", "build_heldout.py"))
heldout = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(heldout)
fit, sheet = heldout.fit, heldout.sheet

SETS = {"tune": range(0, 12), "report": range(100, 132), "fresh": range(200, 232)}
SKINS = {"very light": (0.98, 0.86, 0.78), "light": (0.93, 0.76, 0.62), "medium": (0.76, 0.55, 0.40),
         "brown": (0.55, 0.36, 0.24), "dark": (0.36, 0.23, 0.15), "very dark": (0.20, 0.13, 0.09),
         "green": (0.42, 0.68, 0.32), "blue": (0.30, 0.42, 0.78), "grey": (0.62, 0.62, 0.64)}
HAIR = ((0.08, 0.06, 0.05), (0.30, 0.18, 0.08), (0.65, 0.45, 0.18), (0.85, 0.75, 0.45), (0.55, 0.10, 0.08),
        (0.75, 0.75, 0.75), (0.15, 0.20, 0.55))
CLOTH = ((0.1, 0.45, 0.6), (0.6, 0.1, 0.1), (0.2, 0.5, 0.2), (0.3, 0.3, 0.35), (0.8, 0.7, 0.2), (0.45, 0.25, 0.6))
TILE = 16  # texels per atlas tile (a box side uses its top-left w x h texels)
PX = 0.058  # metres per block unit: a character of 32 units is 1.86 m tall
VARIANTS = {"yaw90": lambda: Matrix.Rotation(math.radians(90), 4, 'Z'),
            "lying": lambda: Matrix.Rotation(math.radians(-90), 4, 'X'),
            "cm": lambda: Matrix.Scale(100.0, 4)}


@dataclasses.dataclass
class Spec:
    """One character's draws (everything the seed decides)."""
    seed: int
    kind: str = "face"          # face | blank | skin_only | headless
    skin: str = "light"
    hair: tuple = HAIR[0]
    shirt: tuple = CLOTH[0]
    pants: tuple = CLOTH[3]
    head: int = 8               # head size in units (8 as the classic block character; 10-12 chibi)
    fringe: int = 1             # rows of hair over the brow
    bangs: bool = False         # hair over one eye
    brows: bool = False
    nose: bool = False
    eyes: str = "white"         # white (white + pupil) | dark (one dark texel each) | big (2 x 2)
    mouth: int = 2              # mouth width in texels (0: none)
    hat: bool = False
    cuts: int = 0               # head subdivision cuts (0: 8 vertices)
    closest: bool = True        # texels drawn unfiltered (as block games draw them), else linear

    @property
    def name(self):
        return f"block{self.seed:03d}_{self.kind}"


def draw(seed):
    r = random.Random(seed)
    kind = "face"
    if seed % 8 == 7:
        kind = r.choice(("blank", "skin_only", "headless"))
    return Spec(seed=seed, kind=kind, skin=r.choice(list(SKINS)), hair=r.choice(HAIR), shirt=r.choice(CLOTH),
                pants=r.choice(CLOTH), head=r.choice((8, 8, 8, 10, 12)), fringe=r.choice((0, 1, 1, 2)),
                bangs=r.random() < 0.25, brows=r.random() < 0.4, nose=r.random() < 0.4,
                eyes=r.choice(("white", "white", "dark", "big")), mouth=r.choice((0, 2, 2, 4)),
                hat=r.random() < 0.3, cuts=r.choice((0, 0, 0, 3)), closest=r.random() < 0.7)


def face_texels(spec):
    """The head's front, 8 x 8 RGB rows from the top."""
    skin = np.array(SKINS[spec.skin])
    hair = np.array(spec.hair)
    f = np.tile(skin, (8, 8, 1))
    if spec.kind in ("blank",):
        f[:] = hair
        return f
    f[:spec.fringe] = hair
    if spec.kind == "skin_only":
        return f
    iris = np.array((0.15, 0.25, 0.55)) if spec.skin not in ("blue",) else np.array((0.9, 0.9, 0.2))
    row = 4
    for x0 in (1, 5):  # the character's right eye on the image's left
        if spec.eyes == "white":
            f[row, x0] = (0.97, 0.97, 0.97)
            f[row, x0 + 1] = iris
        elif spec.eyes == "dark":
            f[row, x0 + (1 if x0 == 1 else 0)] = (0.05, 0.05, 0.07)
        else:
            f[row - 1:row + 1, x0:x0 + 2] = (0.97, 0.97, 0.97)
            f[row, x0 + (1 if x0 == 1 else 0)] = iris
    if spec.brows:
        f[row - 1 if spec.eyes != "big" else row - 2, 1:3] = hair * 0.8
        f[row - 1 if spec.eyes != "big" else row - 2, 5:7] = hair * 0.8
    if spec.nose:
        f[5, 3:5] = skin * 0.8
    if spec.mouth:
        lo = 4 - spec.mouth // 2
        f[6, lo:lo + spec.mouth] = (0.45, 0.12, 0.12) if spec.skin not in ("dark", "very dark") else (0.75, 0.4, 0.4)
    if spec.bangs:
        f[:row + 1, 0:3] = hair
    return f


def boxes(spec):
    """(name, (x0, y0, z0), (x1, y1, z1) in units, colour of each side) with +Z up, front -Y."""
    h = spec.head
    leg, body = 12, 12
    out = []
    skin, shirt, pants = np.array(SKINS[spec.skin]), np.array(spec.shirt), np.array(spec.pants)
    shoe = np.array((0.2, 0.15, 0.1))
    for side, x in (("leg_r", -4), ("leg_l", 0)):
        out.append((side, (x, -2, 0), (x + 4, 2, leg), {"all": pants, "-z": shoe}))
    out.append(("body", (-4, -2, leg), (4, 2, leg + body), {"all": shirt}))
    for side, x in (("arm_r", -8), ("arm_l", 4)):
        out.append((side, (x, -2, leg), (x + 4, 2, leg + body), {"all": shirt, "-z": skin}))
    if spec.kind != "headless":
        top = leg + body + h
        out.append(("head", (-h / 2, -h / 2, leg + body), (h / 2, h / 2, top), {"all": np.array(spec.hair),
                                                                               "-z": skin, "-y": "face"}))
        if spec.hat:
            out.append(("hat", (-h / 2 - 1, -h / 2 - 1, top), (h / 2 + 1, h / 2 + 1, top + 2),
                        {"all": np.array(spec.shirt) * 0.6}))
            out.append(("brim", (-h / 2 - 1, -h / 2 - 4, top), (h / 2 + 1, -h / 2 - 1, top + 0.6),
                        {"all": np.array(spec.shirt) * 0.5}))
    return out


def build(spec, out_dir):
    """The character as a .blend in out_dir; returns (path, face box dict in metres)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    parts = boxes(spec)
    sides = ("-x", "+x", "-y", "+y", "-z", "+z")
    n_tiles = len(parts) * 6
    grid = int(math.ceil(math.sqrt(n_tiles)))
    atlas = np.zeros((grid * TILE, grid * TILE, 3))
    me = bpy.data.meshes.new(spec.name)
    bm = bmesh.new()
    uv = bm.loops.layers.uv.new("UVMap")
    for p, (name, lo, hi, colours) in enumerate(parts):
        lo, hi = np.array(lo, float), np.array(hi, float)
        verts = bmesh.ops.create_cube(bm, size=1.0)["verts"]
        for v in verts:
            v.co = (lo + (np.array(v.co) + 0.5) * (hi - lo)) * PX
        faces = [f for f in bm.faces if all(v in set(verts) for v in f.verts)]
        if name == "head" and spec.cuts:
            edges = list({e for f in faces for e in f.edges})
            bmesh.ops.subdivide_edges(bm, edges=edges, cuts=spec.cuts, use_grid_fill=True)
            faces = [f for f in bm.faces if all(
                np.all((np.array(v.co) >= lo * PX - 1e-6) & (np.array(v.co) <= hi * PX + 1e-6)) for v in f.verts)]
        for f in faces:
            n = f.normal
            axis = int(np.argmax(np.abs(n)))
            side = ("-" if n[axis] < 0 else "+") + "xyz"[axis]
            tile = p * 6 + sides.index(side)
            ty, tx = divmod(tile, grid)
            # the side's in-plane axes (image right, image up as seen from outside), its size in
            # units and the texels painted
            a, b = {0: (1, 2), 1: (0, 2), 2: (0, 1)}[axis]
            w_units, h_units = hi[a] - lo[a], hi[b] - lo[b]
            colour = colours.get(side, colours["all"])
            if isinstance(colour, str):  # the face: 8 x 8 texels over the whole side
                tex = face_texels(spec)
                tw = th = 8
            else:
                tw, th = max(1, min(TILE, int(round(w_units)))), max(1, min(TILE, int(round(h_units))))
                tex = np.tile(colour, (th, tw, 1))
                # a little texture so that the sides are not one flat colour
                tex = tex * (0.92 + 0.08 * np.add.outer(np.arange(th) % 2, np.arange(tw) % 2)[..., None])
            # (an image's first row is its bottom)
            atlas[ty * TILE:ty * TILE + th, tx * TILE:tx * TILE + tw] = tex[::-1]
            for loop in f.loops:
                co = np.array(loop.vert.co) / PX
                s = (co[a] - lo[a]) / w_units
                t = (co[b] - lo[b]) / h_units
                if side in ("+y", "-x"):  # seen from outside, image right is -x or -y here
                    s = 1.0 - s
                loop[uv].uv = ((tx * TILE + s * tw) / (grid * TILE), (ty * TILE + t * th) / (grid * TILE))
    bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=1e-6 * PX)
    bm.to_mesh(me)
    bm.free()
    obj = bpy.data.objects.new(spec.name, me)
    bpy.context.scene.collection.objects.link(obj)
    img = bpy.data.images.new(spec.name + "_skin", atlas.shape[1], atlas.shape[0], alpha=True)
    rgba = np.concatenate([atlas, np.ones(atlas.shape[:2] + (1,))], axis=2)
    img.pixels.foreach_set(rgba.astype(np.float32).ravel())
    img.pack()
    mat = bpy.data.materials.new("Skin")
    compat.use_nodes(mat)
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    tex.interpolation = 'Closest' if spec.closest else 'Linear'
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    mat.node_tree.nodes.active = tex
    me.materials.append(mat)
    h = spec.head * PX
    z0 = 24 * PX
    box = {"min": [-h / 2 - 1e-4, -h / 2 - 1e-4, z0 - 1e-4], "max": [h / 2 + 1e-4, -h / 4, z0 + h + 1e-4]}
    path = os.path.join(out_dir, spec.name + ".blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, compress=True)
    return path, box


def quality(positions, normals, weights, box):
    """core.report.detection_quality's recall and weight share, and the issue's precision: the
    share of the region (weight >= 0.5) inside the box."""
    q = detection_quality(positions, normals, weights, box)
    region = weights >= 0.5
    inside = inside_box(positions, box)
    return {"precision": round(float(inside[region].mean()), 4) if region.any() else 0.0,
            "recall": q.recall, "weight_share_inside": q.precision,
            "region_vertices": int(region.sum()), "face_vertices_in_box": q.front_facing_face_vertices}


def detect(path, settings, turn=None):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    if turn is not None:
        for o in objects:
            o.matrix_world = turn @ o.matrix_world
        bpy.context.view_layer.update()
    t0 = time.perf_counter()
    result = DetectJob(bpy.context, settings, objects=objects).run(report=lambda m: None)
    seconds = time.perf_counter() - t0
    return objects, result, seconds


def measure(spec, path, box, settings, variants):
    objects, result, seconds = detect(path, settings)
    pos, nor, _ = scene_io.world_arrays(objects)
    m = result.metrics
    row = {"name": spec.name, "seed": spec.seed, "kind": spec.kind, "spec": dataclasses.asdict(spec),
           "status": result.status, "confidence": m.confidence, "up_axis": m.up_axis,
           "renders": m.renders, "seconds": round(seconds, 2), "message": result.message,
           "review": getattr(m, "review", None)}
    if spec.kind == "face":
        row.update(quality(pos, nor, result.weights, box))
    # contact sheet tile: the textured front and the weights
    for o in objects:
        w = write.group_weights(o, settings.group_name)
        a = o.data.color_attributes.new("FaceKeep heat", 'FLOAT_COLOR', 'POINT')
        a.data.foreach_set("color", np.c_[heat_colors(w), np.ones(len(w), np.float32)].ravel())
        o.data.color_attributes.active_color = a
    shown = scene_io.rendered_objects(bpy.context)
    h = pos[:, 2]
    top = pos[h >= h.max() - 0.3 * (h.max() - h.min())]
    pictures = []
    for frame in (pos, top):
        with BlenderRenderer(shown, frame, dataclasses.replace(settings, resolution=256)) as renderer:
            pictures += [fit(renderer.render(evaluate.FRONT, "realistic").image),
                         fit(renderer.render(evaluate.FRONT, "weights").image)]
    row["variants"] = {}
    for label in variants:
        objs, res, secs = detect(path, settings, VARIANTS[label]())
        v = {"status": res.status, "confidence": res.metrics.confidence, "up_axis": res.metrics.up_axis,
             "renders": res.metrics.renders, "seconds": round(secs, 2), "review": getattr(res.metrics, "review", None)}
        if spec.kind == "face":
            # the copy's weights scored on the upright positions (same vertex order)
            v.update(quality(pos, nor, res.weights, box))
        row["variants"][label] = v
    return row, np.hstack(pictures)


def good(q):
    return q.get("status") == "ok" and q.get("precision", 0) >= 0.9 and q.get("recall", 0) >= 0.8


def summarise(rows, variants):
    faces = [r for r in rows if r["kind"] == "face"]
    negatives = [r for r in rows if r["kind"] != "face"]
    out = {"characters": len(rows), "faces": len(faces),
           "faces_good": sum(good(r) for r in faces), "faces_found": sum(r["status"] == "ok" for r in faces),
           "negatives": len(negatives), "negatives_no_face": sum(r["status"] == "no_face" for r in negatives),
           "median_seconds_faces": float(np.median([r["seconds"] for r in faces])) if faces else None,
           "median_renders_faces": float(np.median([r["renders"] for r in faces])) if faces else None,
           "median_seconds_negatives": float(np.median([r["seconds"] for r in negatives])) if negatives else None,
           "max_renders_negatives": max((r["renders"] for r in negatives), default=None)}
    for label in variants:
        out[f"faces_good_{label}"] = sum(good(r["variants"][label]) for r in faces)
        out[f"negatives_no_face_{label}"] = sum(r["variants"][label]["status"] == "no_face" for r in negatives)
    return out


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("--set", dest="which", choices=("tune", "report", "fresh", "all"), default="tune")
    p.add_argument("--out", default=os.path.join(ROOT, "build", "stylised"))
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--only", type=lambda t: [v for v in t.split(",") if v], default=[])
    p.add_argument("--setting", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--variants", type=lambda t: [v for v in t.split(",") if v], default=[])
    args = p.parse_args(argv)
    bad = [v for v in args.variants if v not in VARIANTS]
    if bad:
        p.error(f"--variants: unknown {', '.join(bad)} (known: {', '.join(VARIANTS)})")
    settings = from_pairs(args.setting)
    cache = os.path.join(ROOT, "blend_samples", "cache", "stylised")
    os.makedirs(cache, exist_ok=True)
    os.makedirs(args.out, exist_ok=True)
    names = ("tune", "report") if args.which == "all" else (args.which,)
    result = {"settings": settings.to_dict(), "sets": {}, "rows": []}
    tiles = []
    for which in names:
        seeds = list(SETS[which])[:args.limit]
        rows = []
        for seed in seeds:
            spec = draw(seed)
            if args.only and spec.name not in args.only:
                continue
            path, box = build(spec, cache)
            row, tile = measure(spec, path, box, settings, args.variants)
            row["set"] = which
            rows.append(row)
            tiles.append(tile)
            q = (f" P {row['precision']:.2f} R {row['recall']:.2f} share {row['weight_share_inside']:.2f}"
                 if spec.kind == "face" else "")
            print(f"STYLISED {which:6s} {spec.name:22s} {spec.skin:10s} head {spec.head:2d} cuts {spec.cuts} "
                  f"hat {int(spec.hat)} bangs {int(spec.bangs)} {row['status']:7s} conf {row['confidence']:.2f} "
                  f"up {row['up_axis']:>2s} renders {row['renders']:3d} {row['seconds']:5.2f} s{q}", flush=True)
            for label, v in row["variants"].items():
                q = f" P {v['precision']:.2f} R {v['recall']:.2f}" if spec.kind == "face" else ""
                print(f"STYLISED {which:6s} {spec.name:22s}   {label:6s} {v['status']:7s} conf "
                      f"{v['confidence']:.2f} up {v['up_axis']:>2s} renders {v['renders']:3d} {v['seconds']:5.2f} s{q}"
                      f"{' REVIEW' if v['review'] else ''}", flush=True)
        result["rows"] += rows
        if rows:
            result["sets"][which] = summarise(rows, args.variants)
            print(f"STYLISED {which}: {json.dumps(result['sets'][which])}", flush=True)
    if tiles:
        sheet(tiles, os.path.join(args.out, "stylised.png"))
    with open(os.path.join(args.out, "stylised.json"), "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
