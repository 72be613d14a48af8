"""Builds the normalised .blend samples from the fetched sources.

    bash blend_samples/fetch.sh            # sources from Debian/npm packages
    blender --background --factory-startup --python blend_samples/build_samples.py -- [--out DIR] [NAME ...]

Every sample comes out with +Z up, the face toward -Y, feet (or the lowest
point) at z = 0, centred on x = y = 0, transforms applied, no cameras or lights,
working node materials with packed textures. Already built files are kept
unless --force is given. The manifest (manifest.json) holds each sample's
source, licence, attribution and hand-set ground-truth face box.
"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile

import bpy
from mathutils import Matrix, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "addon"))
from facekeep.blender import compat  # noqa: E402  (what differs between 3.4 and 5.x)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out = os.path.join(HERE, "cache")
    names, force = [], False
    i = 0
    while i < len(argv):
        if argv[i] == "--out":
            out = argv[i + 1]
            i += 2
            continue
        if argv[i] == "--force":
            force = True
        else:
            names.append(argv[i])
        i += 1
    return out, names, force


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def src_path(*parts):
    root = os.environ.get("FACEKEEP_SAMPLES_SRC", os.path.join(HERE, "cache", "src"))
    return os.path.join(root, *parts)


def deb_path(path):
    return src_path("root", path.lstrip("/"))


def mesh_objects():
    return [o for o in bpy.context.scene.objects if o.type == 'MESH']


def drop_non_meshes():
    for o in list(bpy.data.objects):
        if o.type != 'MESH':
            bpy.data.objects.remove(o)


def textured_material(name, image_path, roughness=0.6, specular=0.2):
    """A Principled material whose base colour is the image (packed into the file); roughness
    and specular None: Blender's defaults."""
    mat = bpy.data.materials.new(name)
    compat.use_nodes(mat)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes.get("Principled BSDF")
    tex = nodes.new("ShaderNodeTexImage")
    img = bpy.data.images.load(image_path, check_existing=True) if isinstance(image_path, str) else image_path
    if not img.packed_file:
        img.pack()
    tex.image = img
    links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    if roughness is not None:
        bsdf.inputs["Roughness"].default_value = roughness
    # "Specular" became "Specular IOR Level" in Blender 4.0 (0.5 is neutral in both)
    socket = bsdf.inputs.get("Specular") or bsdf.inputs.get("Specular IOR Level")
    if socket is not None and specular is not None:
        socket.default_value = specular
    return mat


def normalise(rotate_z_deg=0.0, scale=1.0):
    """Bake rotation about Z and scale into the meshes, then put the lowest point at z = 0
    and the footprint centre at x = y = 0."""
    objs = mesh_objects()
    rot = Matrix.Rotation(math.radians(rotate_z_deg), 4, 'Z') @ Matrix.Scale(scale, 4)
    for o in objs:
        o.parent = None
    for o in objs:
        o.data.transform(rot @ o.matrix_world)
        o.matrix_world = Matrix.Identity(4)
    pts = [v.co for o in objs for v in o.data.vertices]
    lo = Vector((min(p.x for p in pts), min(p.y for p in pts), min(p.z for p in pts)))
    hi = Vector((max(p.x for p in pts), max(p.y for p in pts), max(p.z for p in pts)))
    shift = Vector((-(lo.x + hi.x) / 2, -(lo.y + hi.y) / 2, -lo.z))
    for o in objs:
        o.data.transform(Matrix.Translation(shift))
        o.data.update()
    return [(lo + shift)[:], (hi + shift)[:]]


def import_obj(path, forward='NEGATIVE_Z', up='Y'):
    bpy.ops.wm.obj_import(filepath=path, forward_axis=forward, up_axis=up)


def assimp_to_obj(src, tmp):
    out = os.path.join(tmp, os.path.splitext(os.path.basename(src))[0] + ".obj")
    subprocess.run(["assimp", "export", src, out], check=True, stdout=subprocess.DEVNULL)
    return out


def converted(name):
    """A source fetch.sh converted with assimp (src/converted/NAME), so that a Blender without
    assimp or COLLADA builds the sample."""
    path = src_path("converted", name)
    if not os.path.exists(path):
        raise RuntimeError(f"{path} is missing: run blend_samples/fetch.sh (it converts with assimp)")
    return path


# -- the samples --------------------------------------------------------------------------

COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


def collada_meshes(path):
    """The meshes of a COLLADA 1.4 file as Blender's COLLADA importer (gone in 5.0) makes them
    from MakeHuman's export: per node one object with the node's matrix, the file's vertices
    and polygons in its order, per-corner UVs and custom normals, smooth shading, and per
    material a Principled BSDF with the effect's diffuse colour or texture. Only what that file
    uses (polylist or triangles, one UV set, Y or Z up, metres); anything else raises."""
    import xml.etree.ElementTree as ET
    root = ET.parse(path).getroot()
    ids = {el.get("id"): el for el in root.iter() if el.get("id")}

    def floats(source_id):
        source = ids[source_id.lstrip("#")]
        arr = source.find(COLLADA + "float_array")
        acc = source.find(f"{COLLADA}technique_common/{COLLADA}accessor")
        values = [float(v) for v in arr.text.split()]
        stride = int(acc.get("stride", "1"))
        return [values[i:i + stride] for i in range(0, len(values), stride)]

    folder = os.path.dirname(path)
    materials = {}

    def material(mat_id):
        if mat_id in materials:
            return materials[mat_id]
        el = ids[mat_id]
        effect = ids[el.find(COLLADA + "instance_effect").get("url").lstrip("#")]
        diffuse = next(effect.iter(COLLADA + "diffuse"))
        texture = diffuse.find(COLLADA + "texture")
        if texture is not None:  # sampler -> surface -> image -> file
            params = {p.get("sid"): p for p in effect.iter(COLLADA + "newparam")}
            sampler = params[texture.get("texture")].find(f"{COLLADA}sampler2D/{COLLADA}source").text
            image_id = params[sampler].find(f"{COLLADA}surface/{COLLADA}init_from").text
            image_file = os.path.join(folder, ids[image_id].find(COLLADA + "init_from").text)
            mat = textured_material(el.get("name"), image_file, specular=None, roughness=None)
        else:
            mat = bpy.data.materials.new(el.get("name"))
            compat.use_nodes(mat)
            colour = [float(v) for v in diffuse.find(COLLADA + "color").text.split()]
            mat.node_tree.nodes.get("Principled BSDF").inputs["Base Color"].default_value = colour
        materials[mat_id] = mat
        return mat

    unit = root.find(f"{COLLADA}asset/{COLLADA}unit")
    if unit is not None and float(unit.get("meter", "1")) != 1.0:
        raise RuntimeError(f"{path}: units of {unit.get('meter')} m (only metres are read)")
    up = root.find(f"{COLLADA}asset/{COLLADA}up_axis")
    up_rotation = Matrix.Rotation(math.radians(90), 4, 'X') if up is not None and up.text == "Y_UP" else Matrix()
    objects = []
    for node in root.iter(COLLADA + "node"):
        inst = node.find(COLLADA + "instance_geometry")
        if inst is None:
            continue
        geometry = ids[inst.get("url").lstrip("#")]
        mesh_el = geometry.find(COLLADA + "mesh")
        positions = floats(mesh_el.find(COLLADA + "vertices").find(COLLADA + "input").get("source"))
        prims = [el for el in mesh_el if el.tag in (COLLADA + "polylist", COLLADA + "triangles")]
        if len(prims) != 1:
            raise RuntimeError(f"{path}: {len(prims)} primitive lists in one mesh (one is read)")
        prim = prims[0]
        inputs = {i.get("semantic"): (int(i.get("offset")), i.get("source")) for i in prim.findall(COLLADA + "input")}
        stride = max(o for o, _ in inputs.values()) + 1
        p = [int(v) for v in prim.find(COLLADA + "p").text.split()]
        vcount = ([int(v) for v in prim.find(COLLADA + "vcount").text.split()] if prim.tag.endswith("polylist")
                  else [3] * (len(p) // (3 * stride)))
        corners = [p[i:i + stride] for i in range(0, len(p), stride)]
        polys, start = [], 0
        for n in vcount:
            polys.append([c[inputs["VERTEX"][0]] for c in corners[start:start + n]])
            start += n
        me = bpy.data.meshes.new(geometry.get("name") or node.get("name"))
        me.from_pydata(positions, [], polys)
        if "TEXCOORD" in inputs:
            uvs = floats(inputs["TEXCOORD"][1])
            layer = me.uv_layers.new(name="UVTex")
            for loop, c in zip(layer.data, corners):
                loop.uv = uvs[c[inputs["TEXCOORD"][0]]][:2]
        for poly in me.polygons:
            poly.use_smooth = True
        if "NORMAL" in inputs:
            normals = floats(inputs["NORMAL"][1])
            compat.set_custom_normals(me, [normals[c[inputs["NORMAL"][0]]] for c in corners])
        bound = inst.find(f"{COLLADA}bind_material/{COLLADA}technique_common/{COLLADA}instance_material")
        if bound is not None:
            me.materials.append(material(bound.get("target").lstrip("#")))
        me.validate()
        obj = bpy.data.objects.new(node.get("name"), me)
        m = [float(v) for v in node.find(COLLADA + "matrix").text.split()]
        obj.matrix_world = up_rotation @ Matrix([m[0:4], m[4:8], m[8:12], m[12:16]])
        bpy.context.scene.collection.objects.link(obj)
        objects.append(obj)
    return objects


def build_makehuman(tmp):
    with zipfile.ZipFile(deb_path("/usr/share/assimp/models/Collada/human.zae")) as z:
        z.extractall(tmp)
    collada_meshes(os.path.join(tmp, "human.dae"))
    for o in mesh_objects():  # skin: one flat colour (MakeHuman ships no skin texture here)
        for slot in o.material_slots:
            if slot.material and "eye" not in o.name.lower():
                slot.material.diffuse_color = (0.8, 0.62, 0.52, 1)
    return normalise()


def build_victim(tmp):
    path = deb_path("/usr/share/morse/data/robots/victim.blend")
    with bpy.data.libraries.load(path) as (src, dst):
        dst.objects = [n for n in src.objects if n == "Victim"]
        dst.images = [n for n in src.images if n.startswith("human_colour")]
    for o in dst.objects:
        bpy.context.scene.collection.objects.link(o)
        o.make_local()
        o.data.make_local()
    img = next((i for i in bpy.data.images if i.name.startswith("human_colour")), None)
    if img is None:
        raise RuntimeError("victim.blend holds no human_colour image")
    img.make_local()
    mat = textured_material("VictimSkin", img)
    for o in mesh_objects():
        o.data.materials.clear()
        o.data.materials.append(mat)
    bounds = normalise(rotate_z_deg=-90)  # MORSE models face +X
    bpy.data.libraries.remove(bpy.data.libraries[0])
    return bounds


# the MORSE human's legacy materials and the packed images they showed
HUMAN_RIG_IMAGES = {"male1591": "young_lightskinned_male_diffuse", "eyes": "brown_eye", "jeans01": "jeans_basic_diffuse",
                    "classic_shoes": "classicshoes_texture_diffuse", "tshirt02": "tshirt02_texture",
                    "mhair02": "male02_diffuse_black"}


def build_morse_human(tmp):
    """The MORSE human as its package rigs it: the armature (76 bones, MakeHuman's), its six
    skinned meshes and its walk; the collision boxes, the ground and the lights stay behind.
    The sample keeps the rig (the only one that does): its root turned to face -Y, posed at the
    walk's first frame, not normalised (that would bake the rig away)."""
    path = deb_path("/usr/share/morse/data/robots/human_rig.blend")
    with bpy.data.libraries.load(path) as (src, dst):
        dst.objects = [n for n in src.objects if n in ("Human", "HumanSkeleton") or n.startswith("MakeHuman")]
        dst.images = list(src.images)
    for o in dst.objects:
        bpy.context.scene.collection.objects.link(o)
    bpy.ops.object.make_local(type='ALL')
    for o in mesh_objects():
        key = next((k for k in HUMAN_RIG_IMAGES if k in o.name), None)
        img = next((i for i in bpy.data.images if key and i.name.startswith(HUMAN_RIG_IMAGES[key])), None)
        if img is None:
            raise RuntimeError(f"human_rig.blend: no image for {o.name}")
        o.data.materials.clear()
        o.data.materials.append(textured_material(o.name.split("-")[-1], img))
    root = bpy.data.objects["Human"]
    root.rotation_euler = (0.0, 0.0, math.radians(-90))  # MORSE models face +X
    arm = bpy.data.objects["HumanSkeleton"]
    start, end = (int(f) for f in arm.animation_data.action.frame_range)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = start, end
    bpy.context.view_layer.update()
    scene.frame_set(start)
    for img in bpy.data.images:
        if img.users == 0:
            bpy.data.images.remove(img)
    bpy.data.libraries.remove(bpy.data.libraries[0])
    dg = bpy.context.evaluated_depsgraph_get()
    pts = [o.matrix_world @ v.co for o in mesh_objects() for v in o.evaluated_get(dg).to_mesh().vertices]
    return [[min(p[k] for p in pts) for k in range(3)], [max(p[k] for p in pts) for k in range(3)]]


def drop_imported_materials():
    """The converters' materials point at missing textures ($texture_dummy.bmp): remove them."""
    for o in mesh_objects():
        o.data.materials.clear()
    for m in list(bpy.data.materials):
        bpy.data.materials.remove(m)
    for i in list(bpy.data.images):
        bpy.data.images.remove(i)


def md2_sample(tmp, md2, texture, rotate=-90.0):
    obj = assimp_to_obj(md2, tmp)
    import_obj(obj)  # assimp writes Y up with the character facing +X
    drop_imported_materials()
    mat = textured_material("Skin", texture)
    for o in mesh_objects():
        o.data.materials.clear()
        o.data.materials.append(mat)
    return normalise(rotate_z_deg=rotate)


def build_sydney(tmp):
    return md2_sample(tmp, deb_path("/usr/share/assimp/models/MD2/sydney.md2"),
                      deb_path("/usr/share/assimp/models/MD2/sydney.bmp"))


def ufo_head(tmp, who):
    with zipfile.ZipFile(deb_path("/usr/share/games/ufoai/base/0models.pk3")) as z:
        for n in (f"models/soldiers/{who}/head01.md2", f"models/soldiers/{who}/head01a.png"):
            z.extract(n, tmp)
    base = os.path.join(tmp, "models", "soldiers", who)
    return md2_sample(tmp, os.path.join(base, "head01.md2"), os.path.join(base, "head01a.png"))


def build_ufoai_male(tmp):
    return ufo_head(tmp, "male")


def build_ufoai_female(tmp):
    return ufo_head(tmp, "female")


def build_canonical_face(tmp):
    import_obj(src_path("npm", "package", "src", "face-target", "face-geometry", "canonical-face-model.obj"))
    for o in mesh_objects():
        mat = bpy.data.materials.new("FaceShell")
        mat.diffuse_color = (0.8, 0.65, 0.55, 1)
        o.data.materials.clear()
        o.data.materials.append(mat)
    return normalise(scale=0.01)  # centimetres; Y-up with the face toward +Z -> -Y after import


def build_mrfixit(tmp):
    folder = deb_path("/usr/share/assimp/models/IQM")
    for f in ("Head.jpg", "Body.jpg"):
        shutil.copy(os.path.join(folder, f), tmp)
    for f in ("mrfixit.obj", "mrfixit.mtl"):  # next to the textures its .mtl names
        shutil.copy(converted(f), tmp)
    import_obj(os.path.join(tmp, "mrfixit.obj"))  # Y up, facing +X, as for the MD2 conversions
    for o in mesh_objects():
        for slot in o.material_slots:
            name = slot.material.name if slot.material else ""
            image = os.path.join(tmp, "Head.jpg" if "Head" in name else "Body.jpg")
            slot.material = textured_material(name or "Body", image)
    return normalise(rotate_z_deg=-90)


BUILDERS = {
    "makehuman": build_makehuman,
    "victim": build_victim,
    "sydney": build_sydney,
    "ufoai_male_head": build_ufoai_male,
    "ufoai_female_head": build_ufoai_female,
    "canonical_face": build_canonical_face,
    "mrfixit": build_mrfixit,
    "morse_human": build_morse_human,
}


def main():
    out, names, force = parse_args()
    manifest = json.load(open(os.path.join(HERE, "manifest.json")))
    names = names or [s["name"] for s in manifest["samples"]]
    os.makedirs(out, exist_ok=True)
    failed = []
    for name in names:
        target = os.path.join(out, name + ".blend")
        if os.path.exists(target) and not force:
            print(f"samples: {name}: kept {target}")
            continue
        reset()
        with tempfile.TemporaryDirectory() as tmp:
            try:
                bounds = BUILDERS[name](tmp)
            except Exception as exc:  # one broken source must not stop the others
                print(f"samples: {name}: FAILED: {exc}", file=sys.stderr)
                failed.append(name)
                continue
            for img in bpy.data.images:
                if img.source == 'FILE' and not img.packed_file:
                    img.pack()
            partial = target + ".part.blend"
            bpy.ops.wm.save_as_mainfile(filepath=partial, compress=True)
            os.replace(partial, target)
        tris = sum(sum(len(p.vertices) - 2 for p in o.data.polygons) for o in mesh_objects())
        print(f"samples: {name}: {target} ({tris} triangles, bounds {[[round(c, 3) for c in b] for b in bounds]})")
    if failed:
        sys.exit(1)


if __name__ == "__main__":  # blend_samples/build_heldout.py imports the builders
    main()
