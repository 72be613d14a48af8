"""Detection on characters no constant was chosen on (a benchmark, not a test):

    blender -b --factory-startup --python blend_samples/build_heldout.py -- [--family ufoai|openarena|all]
        [--out DIR] [--limit N] [--set name=value ...] [--variants yaw90,lying,cm]

Two held-out families, built as the samples are (+Z up, face toward -Y) into
blend_samples/cache/heldout/:
- ufoai: the other human heads of UFO:AI (ufoai-data's 0models.pk3, the same package as the
  two sample heads, head01, fetched by `blend_samples/fetch.sh all`): the soldiers' male
  head02-16 and female head02-17, the civilians' male head01-04 and female head01a-04a, each
  with its own texture;
- openarena: the 14 player characters of OpenArena (openarena-data's pak0.pk3 and
  openarena-081-players' pak2-players.pk3, GPL-2+, fetched by `blend_samples/fetch.sh
  heldout`): whole low-poly bodies whose faces are mostly paint on a few triangles, humans
  and creatures (a gargoyle, a lizard, a merman, two robots), each assembled from its
  three MD3 parts (legs in their idle frame, torso standing, head on the torso's tag) with its
  default skin, whose shader names are looked up in the game's shader scripts (texture, and
  alpha-tested or alpha-blended first stages as cut-out materials; every other alpha unused,
  as the game draws it). Which of them has a human face is said in OPENARENA below, judged from the
  textured front pictures before any detection result was looked at.
There is no hand-set face box for them: per character the status, confidence, up axis,
renders and seconds, and a contact sheet per family (DIR/<family>.png: the textured front
view and the weights as a heat map, blue 0 to red 1, for OpenArena's bodies also of their top
fifth) to judge by eye whether the weights lie on the face. DIR/heldout.json holds the rows.
--variants also detects each character turned 90 degrees about Z, lying on its back (-90 about
X) and in centimetres, and counts the copies that come out as the upright run (same status;
for a face, weights correlating above 0.95 with the upright run's).
"""
import argparse
import dataclasses
import importlib.util
import json
import math
import os
import re
import sys
import tempfile
import time
import zipfile

import bpy
import numpy as np
from mathutils import Matrix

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
OA_PAKS = ("/usr/share/games/openarena/baseoa/pak0.pk3", "/usr/share/games/openarena/baseoa/pak2-players.pk3")
# the OpenArena players and whether each shows a human face, judged from their textured front
# pictures before any detection result was looked at (None: the picture leaves it open). A
# creature's face found is no error for a LOD (it is where people look too); a human face
# missed is.
OPENARENA = {
    "assassin": None,     # a hood over a black void with two glowing eyes
    "beret": True,        # a soldier in a beret
    "gargoyle": False,    # a winged monster
    "kyonshi": True,      # painted face under a wide hat brim
    "liz": False,         # a lizard woman
    "major": True,        # a woman, black hair
    "merman": False,      # a fish man
    "penguin": True,      # a man in a hood and sunglasses
    "sarge": False,       # a closed helmet with a visor
    "sergei": True,       # a man, spiky hair
    "skelebot": False,    # a robot with a skull
    "smarine": False,     # a robot
    "sorceress": True,    # a face under a pointed hood (judged untextured, before the skins' shader
                          # names were looked up; her red team's skin: she has no default)
    "tony": True,         # a man in a fedora
}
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


def read_md3(data):
    """A Quake III model: (tags {name: [(origin (3,), axes (3, 3)) per frame]}, surfaces
    [(name, triangles (T, 3), UVs per vertex (V, 2), positions per frame (F, V, 3))])."""
    if data[:4] != b"IDP3" or len(data) < 108:
        raise ValueError("not an MD3 file")
    n_frames, n_tags, n_surfaces = (int(x) for x in np.frombuffer(data, "<i4", 3, 76))
    ofs_tags, ofs_surfaces = (int(x) for x in np.frombuffer(data, "<i4", 2, 96))
    tags = {}
    for i in range(n_frames * n_tags):
        o = ofs_tags + 112 * i
        v = np.frombuffer(data, "<f4", 12, o + 64).astype(np.float64)
        axes = v[3:].reshape(3, 3)
        # some exporters scale the axes (liz's by 4.7); Quake III's R_LerpTag normalises them
        norms = np.linalg.norm(axes, axis=1, keepdims=True)
        axes = np.where(norms > 0, axes / np.where(norms > 0, norms, 1.0), np.eye(3))
        tags.setdefault(data[o:o + 64].split(b"\0")[0].decode("latin1"), []).append((v[:3], axes))
    surfaces, o = [], ofs_surfaces
    for _ in range(n_surfaces):
        if data[o:o + 4] != b"IDP3":
            raise ValueError("a surface without its IDP3 mark")
        name = data[o + 4:o + 68].split(b"\0")[0].decode("latin1")
        _, frames, _, n_vert, n_tri, ofs_tri, _, ofs_st, ofs_xyz, ofs_end = (
            int(x) for x in np.frombuffer(data, "<i4", 10, o + 68))
        tri = np.frombuffer(data, "<i4", 3 * n_tri, o + ofs_tri).reshape(-1, 3).astype(np.int64)
        st = np.frombuffer(data, "<f4", 2 * n_vert, o + ofs_st).reshape(-1, 2).astype(np.float64)
        xyz = np.frombuffer(data, "<i2", 4 * n_vert * frames, o + ofs_xyz).reshape(frames, n_vert, 4)[..., :3] / 64.0
        if tri.size and (tri.min() < 0 or tri.max() >= n_vert):
            raise ValueError(f"surface {name}: triangle indices out of range")
        surfaces.append((name, tri, st, xyz))
        o += ofs_end
    return tags, surfaces


def stand_frames(cfg):
    """(upper.md3's frame, lower.md3's frame): TORSO_STAND's first and LEGS_IDLE's first, the
    legs' numbers shifted back by the torso's frames as Quake III's player code does."""
    rows = [[int(x) for x in m.groups()] for m in
            (re.match(r"\s*(\d+)\s+(\d+)\s+(-?\d+)\s+(\d+)", line) for line in cfg.splitlines()) if m]
    if len(rows) < 23:
        raise ValueError("animation.cfg lists fewer than the 23 animations up to LEGS_IDLE")
    return rows[11][0], rows[22][0] - (rows[13][0] - rows[6][0])


def q3_shaders(paks):
    """Quake III shader scripts (scripts/*.shader): name -> (texture of the first stage, whether
    that stage is alpha-tested). Skins name shaders, not files; a name without a script is its
    own texture, drawn opaque (the engine's default shader)."""
    out = {}
    for z in paks:
        for member in z.namelist():
            if not (member.startswith("scripts/") and member.endswith(".shader")):
                continue
            text = re.sub(r"//[^\n]*", "", z.read(member).decode("latin1"))
            depth, name, stage, first = 0, None, [], None
            for token in re.findall(r"\{|\}|[^\s{}]+(?:[ \t]+[^\s{}]+)*", text):
                if token == "{":
                    depth += 1
                    stage = []
                elif token == "}":
                    if depth == 2 and first is None:
                        first = stage
                    depth -= 1
                    if depth == 0 and name is not None:
                        maps = [t.split(None, 1)[1].replace("\\", "/").lstrip("/") for t in first or []
                                if t.lower().startswith("map ")]
                        # the first stage's alpha shows: alpha-tested, or blended by it (the merman's fins)
                        alpha = any(t.lower().startswith("alphafunc") or (
                            t.lower().startswith("blendfunc") and ("blend" in t.lower()[9:] or "src_alpha" in t.lower()))
                            for t in first or [])
                        if maps and not maps[0].startswith("$"):
                            out[name.lower()] = (maps[0], alpha)
                        name, first = None, None
                elif depth == 0:
                    name = token.strip()
                elif depth == 2:
                    stage.append(token.strip())
    return out


def openarena_parts(paks, player):
    """The player's surfaces, posed and put together: [(name, positions, triangles, UVs, texture
    member, alpha-tested)] in the legs' model space."""
    def member(name):
        for z in paks:
            if name in z.namelist():
                return z
        return None
    base = f"models/players/{player}/"
    shaders = q3_shaders(paks)
    cfg = member(base + "animation.cfg")
    upper_frame, lower_frame = stand_frames(cfg.read(base + "animation.cfg").decode("latin1"))
    out = []
    place = {"lower": (np.zeros(3), np.eye(3), lower_frame)}
    for part in ("lower", "upper", "head"):
        z = member(base + part + ".md3")
        tags, surfaces = read_md3(z.read(base + part + ".md3"))
        origin, axes, frame = place[part]
        skin = {}
        # the default skin; a character without one (the sorceress) in its red team's
        skin_file = next((base + f"{part}_{k}.skin" for k in ("default", "red", "blue")
                          if member(base + f"{part}_{k}.skin")), None)
        zs = member(skin_file) if skin_file else None
        for line in (zs.read(skin_file).decode("latin1").splitlines() if zs else []):
            key, _, value = line.strip().partition(",")
            if value:
                skin[key.strip()] = value.strip()
        for name, tri, st, xyz in surfaces:
            local = xyz[min(frame, len(xyz) - 1)] if part != "head" else xyz[0]
            texture, alpha = None, False
            stem = os.path.splitext(skin.get(name, "").replace("\\", "/").lstrip("/"))[0]
            if stem.lower() in shaders:  # the skin names a shader (the sorceress' reddrowhair: reddrowhead.tga)
                path, alpha = shaders[stem.lower()]
                stem = os.path.splitext(path)[0]
            for ext in (".tga", ".jpg", ".png"):
                if stem and member(stem + ext):
                    texture = stem + ext
                    break
            out.append((f"{part}_{name}", origin + local @ axes, tri, st, texture, alpha))
        if part == "lower":
            o, a = tags["tag_torso"][min(lower_frame, len(tags["tag_torso"]) - 1)]
            place["upper"] = (o, a, upper_frame)
        elif part == "upper":
            o, a = tags["tag_head"][min(upper_frame, len(tags["tag_head"]) - 1)]
            place["head"] = (origin + o @ axes, a @ axes, 0)
    return out, member


def build_openarena(samples, player, out_dir):
    """The player as a .blend (kept when built before); None when the packages lack it."""
    name = f"openarena_{player}"
    target = os.path.join(out_dir, name + ".blend")
    if os.path.exists(target):
        return name, target
    paks = [zipfile.ZipFile(samples.deb_path(p)) for p in OA_PAKS]
    try:
        if not any(f"models/players/{player}/head.md3" in z.namelist() for z in paks):
            return name, None
        parts, member = openarena_parts(paks, player)
        samples.reset()
        with tempfile.TemporaryDirectory() as tmp:
            materials = {}
            for part, positions, tri, st, texture, alpha in parts:
                me = bpy.data.meshes.new(part)
                # Quake's triangles wind clockwise seen from outside
                me.from_pydata(positions.tolist(), [], tri[:, [0, 2, 1]].tolist())
                layer = me.uv_layers.new(name="UVMap")
                uv = np.c_[st[:, 0], 1.0 - st[:, 1]][tri[:, [0, 2, 1]]]
                layer.data.foreach_set("uv", uv.reshape(-1).astype(np.float32))
                if texture is not None:
                    if (texture, alpha) not in materials:
                        path = os.path.join(tmp, texture)
                        os.makedirs(os.path.dirname(path), exist_ok=True)
                        with open(path, "wb") as f:
                            f.write(member(texture).read(texture))
                        mat = samples.textured_material(os.path.basename(texture), path)
                        if alpha:  # alphaFunc in its shader: cut out where the alpha is low (hair)
                            nodes = mat.node_tree.nodes
                            tex = next(n for n in nodes if n.type == 'TEX_IMAGE')
                            mat.node_tree.links.new(tex.outputs["Alpha"], nodes["Principled BSDF"].inputs["Alpha"])
                            mat.blend_method = 'CLIP'
                        materials[texture, alpha] = mat
                    me.materials.append(materials[texture, alpha])
                me.validate()
                me.polygons.foreach_set("use_smooth", np.ones(len(me.polygons), bool))
                obj = bpy.data.objects.new(part, me)
                bpy.context.scene.collection.objects.link(obj)
            # Quake models look along +X: a quarter turn puts the face toward -Y, as the samples
            samples.normalise(rotate_z_deg=-90.0)
            for img in bpy.data.images:
                if img.source == 'FILE' and not img.packed_file:
                    img.pack()
            bpy.ops.wm.save_as_mainfile(filepath=target, compress=True)
    finally:
        for z in paks:
            z.close()
    return name, target


def fit(image, side=SIDE):
    """Nearest-neighbour resize of a square picture to side x side."""
    h, w = image.shape[:2]
    ys = (np.arange(side) * h // side).clip(0, h - 1)
    xs = (np.arange(side) * w // side).clip(0, w - 1)
    return image[ys][:, xs]


def measure(name, path, settings, body=False):
    """Detect on the file; (row, tile). body: the tile adds the top fifth of the model (where a
    body's head is) to the whole front view, textured and as weights."""
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    t0 = time.perf_counter()
    result = DetectJob(bpy.context, settings, objects=objects).run(report=lambda m: None)
    weights = result.weights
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
    pictures = []
    frames = [pos]
    if body:
        h = pos[:, 2]
        frames.append(pos[h >= h.max() - 0.2 * (h.max() - h.min())])
    for frame in frames:
        with BlenderRenderer(shown, frame, dataclasses.replace(settings, resolution=256)) as renderer:
            pictures += [fit(renderer.render(evaluate.FRONT, "realistic").image),
                         fit(renderer.render(evaluate.FRONT, "weights").image)]
    for o, a in layers:
        o.data.color_attributes.remove(a)
    return row, np.hstack(pictures), weights


# the copies of a character: turned about the up axis, lying on its back (a Y-up file
# read as Z-up), in centimetres
VARIANTS = {"yaw90": lambda: Matrix.Rotation(math.radians(90), 4, 'Z'),
            "lying": lambda: Matrix.Rotation(math.radians(-90), 4, 'X'),
            "cm": lambda: Matrix.Scale(100.0, 4)}


def variants(path, settings, upright, names):
    """The character's copies (VARIANTS) detected: per copy its status, confidence, up axis,
    renders and how its weights correlate with the upright run's (upright: its weights)."""
    out = {}
    for label in names:
        bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
        objects = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
        turn = VARIANTS[label]()
        for o in objects:
            o.matrix_world = turn @ o.matrix_world
        bpy.context.view_layer.update()
        result = DetectJob(bpy.context, settings, objects=objects).run(report=lambda m: None)
        w = result.weights
        corr = float(np.corrcoef(upright, w)[0, 1]) if upright.std() > 0 and w.std() > 0 else None
        out[label] = {"status": result.status, "confidence": result.metrics.confidence,
                      "up_axis": result.metrics.up_axis, "renders": result.metrics.renders,
                      "weights_correlation": None if corr is None else round(corr, 4)}
    return out


def jobs(samples, family, cache):
    """(family, name for messages, builder returning (name, path or None)) per character."""
    out = []
    if family in ("ufoai", "all"):
        if os.path.exists(samples.deb_path(PK3)):
            out += [("ufoai", f"models/{folder}/{stem}",
                     lambda f=folder, st=stem, su=suffix: build(samples, f, st, su, cache))
                    for folder, stem, suffix in HEADS]
        elif family == "ufoai":
            raise SystemExit(f"{samples.deb_path(PK3)} is missing: run `bash blend_samples/fetch.sh all` first")
    if family in ("openarena", "all"):
        if all(os.path.exists(samples.deb_path(p)) for p in OA_PAKS):
            out += [("openarena", f"models/players/{player}",
                     lambda pl=player: build_openarena(samples, pl, cache)) for player in OPENARENA]
        elif family == "openarena":
            raise SystemExit("the OpenArena packages are missing: run `bash blend_samples/fetch.sh heldout` first")
    if not out:
        raise SystemExit("no held-out family is fetched: run `bash blend_samples/fetch.sh heldout` first")
    return out


def sheet(tiles, path):
    """The tiles, eight pictures to a line, as one PNG."""
    per_row = max(1, 8 * SIDE // tiles[0].shape[1])
    blank = np.zeros_like(tiles[0])
    lines = [np.hstack(tiles[i:i + per_row] + [blank] * (per_row - len(tiles[i:i + per_row])))
             for i in range(0, len(tiles), per_row)]
    with open(path, "wb") as f:
        f.write(encode_png(np.vstack(lines)))


def main(argv):
    p = argparse.ArgumentParser()
    p.add_argument("--family", choices=("ufoai", "openarena", "all"), default="all")
    p.add_argument("--out", default=os.path.join(ROOT, "build", "heldout"))
    p.add_argument("--limit", type=int, default=None, help="at most this many characters per family")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--variants", type=lambda t: [v for v in t.split(",") if v], default=[],
                   help="also detect copies: comma list of " + ",".join(VARIANTS))
    args = p.parse_args(argv)
    bad = [v for v in args.variants if v not in VARIANTS]
    if bad:
        p.error(f"--variants: unknown {', '.join(bad)} (known: {', '.join(VARIANTS)})")
    settings = from_pairs(args.set)
    samples = builders()
    cache = os.path.join(ROOT, "blend_samples", "cache", "heldout")
    os.makedirs(cache, exist_ok=True)
    os.makedirs(args.out, exist_ok=True)
    rows, tiles, taken = [], {}, {}
    for family, label, make in jobs(samples, args.family, cache):
        taken[family] = taken.get(family, 0) + 1
        if args.limit is not None and taken[family] > args.limit:
            continue
        try:
            name, path = make()
        except Exception as exc:  # a file that does not convert: the others go on
            print(f"HELDOUT {label}: not built ({type(exc).__name__}: {exc})", flush=True)
            continue
        if path is None:
            print(f"HELDOUT {name}: not in the package, skipped", flush=True)
            continue
        row, tile, weights = measure(name, path, settings, body=family == "openarena")
        row["family"] = family
        rows.append(row)
        tiles.setdefault(family, []).append(tile)
        print(f"HELDOUT {name:32s} {row['status']:7s} conf {row['confidence']:.2f} up {row['up_axis']:>2s}"
              f"{'' if row['up_axis_detected'] else '?'} renders {row['renders']:3d} {row['seconds']:5.2f} s "
              f"(detect {row['detect_seconds']:.2f}) face {row['face_vertices']}/{row['vertices']}", flush=True)
        if args.variants:
            row["variants"] = variants(path, settings, weights, args.variants)
            for label, v in row["variants"].items():
                corr = "-" if v["weights_correlation"] is None else f"{v['weights_correlation']:.3f}"
                print(f"HELDOUT {name:32s} {label:7s} {v['status']:7s} conf {v['confidence']:.2f} "
                      f"up {v['up_axis']:>2s} renders {v['renders']:3d} weights correlation {corr}", flush=True)
        if family == "openarena":
            row["human_face"] = OPENARENA[name.split("_", 1)[1]]
    for family, family_tiles in tiles.items():
        sheet(family_tiles, os.path.join(args.out, family + ".png"))
    summary = {"settings": settings.to_dict(), "families": {}, "rows": rows}
    for family in tiles:
        mine = [r for r in rows if r["family"] == family]
        seconds = sorted(r["seconds"] for r in mine)
        summary["families"][family] = {
            "characters": len(mine), "median_seconds": seconds[len(seconds) // 2],
            "counts": {s: sum(r["status"] == s for r in mine) for s in ("ok", "no_face", "error")}}
        if args.variants:  # how many copies came out as their upright run (status, weights)
            summary["families"][family]["variants_as_upright"] = {
                label: sum(r["variants"][label]["status"] == r["status"] and (
                    r["status"] != "ok" or (r["variants"][label]["weights_correlation"] or 0) > 0.95) for r in mine)
                for label in args.variants}
        print(f"HELDOUT {family}: {summary['families'][family]['counts']} of {len(mine)}; median "
              f"{summary['families'][family]['median_seconds']} s in-process; sheet "
              f"{os.path.join(args.out, family + '.png')}", flush=True)
    with open(os.path.join(args.out, "heldout.json"), "w") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
