"""The LODs as an engine takes them: `detect --lods 0.5,0.25,0.1 --export glb,fbx` writes one
LOD chain per format (FBX: `<object>_LOD0` ... `_LOD3` under one parent, as Unity's importer
groups them; GLB: MSFT_lod with MSFT_screencoverage), switching coverages that fall level by
level, the .blend with its own names; a rigged character's chain keeps its skin and skeleton.
Real consumers read the GLBs: the Khronos glTF Validator (0 errors) and Babylon.js's loader
(every level reported by its MSFT_lod extension), from build/consumers (scripts/build/
fetch_consumers.sh; required when FACEKEEP_REQUIRE_CONSUMERS=1, as in CI)."""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402
from facekeep.core import gltf  # noqa: E402
from facekeep.core.formats import LodLink, Report  # noqa: E402

CONSUMERS = os.path.join(fkt.ROOT, "build", "consumers", "node_modules")
REQUIRED = os.environ.get("FACEKEEP_REQUIRE_CONSUMERS") == "1"


def detect(path, out, *extra):
    cmd = [bpy.app.binary_path, "--background", "--factory-startup", "--disable-autoexec", "--python",
           os.path.join(fkt.ROOT, "addon", "cli.py"), "--", "detect", path, "--output-dir", out, *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    fkt.check(p.returncode == 0, f"detect exits 0 ({p.returncode}): {p.stderr[-600:] if p.returncode else ''}")
    name = os.path.splitext(os.path.basename(path))[0]
    with open(os.path.join(out, name + ".report.json")) as f:
        return Report.from_dict(json.load(f))


def consumer(script, glb):
    """The JSON line a tests/consumers script prints for glb, or None when they are not installed."""
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None or not os.path.isdir(CONSUMERS):
        fkt.check(not REQUIRED, f"the glTF consumers are installed ({CONSUMERS}, node {node})")
        print(f"SKIPPED {script}: no node or no {CONSUMERS} (scripts/build/fetch_consumers.sh)")
        return None
    p = subprocess.run([node, os.path.join(fkt.ROOT, "tests", "consumers", script), glb], capture_output=True,
                       text=True, timeout=300, env=dict(os.environ, NODE_PATH=CONSUMERS))
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    fkt.check(bool(lines), f"{script} answered ({p.stderr[-400:]})")
    return json.loads(lines[-1]) if lines else {}


def check_glb(glb, bases, levels, report):
    """The chain in the GLB: each base node's MSFT_lod ids name its levels, in order, with the
    report's coverages (then 0); the levels' nodes are out of the scene; what the consumers say."""
    with open(glb, "rb") as f:
        doc, _ = gltf.read_glb(f.read())
    nodes = doc["nodes"]
    names = [n.get("name") for n in nodes]
    in_scene = set()
    todo = list(doc["scenes"][doc.get("scene", 0)]["nodes"])
    while todo:
        i = todo.pop()
        in_scene.add(i)
        todo += nodes[i].get("children", [])
    coverages = [r.screen_coverage for r in report.lods.ratios]
    for base in bases:
        node = nodes[names.index(base)]
        ids = node.get("extensions", {}).get("MSFT_lod", {}).get("ids", [])
        want = [f"{base}_LOD{k}" for k in range(1, levels + 1)]
        fkt.check([names[i] for i in ids] == want, f"{base}: MSFT_lod names {want} ({[names[i] for i in ids]})")
        fkt.check(node.get("extras", {}).get("MSFT_screencoverage") == coverages + [0.0],
                  f"{base}: MSFT_screencoverage {node.get('extras', {}).get('MSFT_screencoverage')} is the report's "
                  f"{coverages} then 0")
        fkt.check(names.index(base) in in_scene and not in_scene & set(ids), f"{base}: only the original is in the scene")
    fkt.check("MSFT_lod" in doc.get("extensionsUsed", []), "MSFT_lod is declared")
    v = consumer("validate.mjs", glb)
    if v is not None:
        fkt.check(v.get("errors") == 0, f"the glTF Validator finds 0 errors ({v.get('errors')}: {v.get('messages')})")
    b = consumer("babylon_lods.mjs", glb)
    if b is not None:
        fkt.check(b.get("error") is None and b.get("lods") == list(range(levels + 1)),
                  f"Babylon's MSFT_lod loads levels {list(range(levels + 1))} ({b.get('lods')}, {b.get('error')})")
    return doc, b


def reimport_fbx(fbx):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=fbx)
    return {o.name: o for o in bpy.data.objects}


def test_the_victims_chain():
    tmp = tempfile.mkdtemp()
    report = detect(os.path.join(fkt.SAMPLES, "victim.blend"), tmp, "--lods", "0.5,0.25,0.1", "--export", "glb,fbx")
    fkt.check(report.seconds.get("export", 0) > 0 and "save" in report.seconds,
              f"the report times the exports apart from the save: {report.seconds}")
    lods = report.lods
    cov = [r.screen_coverage for r in lods.ratios]
    fkt.check(len(cov) == 3 and all(0 < c <= 1 for c in cov) and cov == sorted(cov, reverse=True) and cov[2] < cov[0],
              f"the switching coverages fall level by level ({cov})")
    fkt.check(lods.screen_height == 1080 and lods.size > 0, f"stated for a screen and a size ({lods.screen_height}, "
              f"{lods.size})")
    for r in lods.ratios:
        want = min(1.0, lods.size / (max(r.face_error, r.body_error_mean) * lods.screen_height))
        fkt.check(r.screen_coverage <= want + 1e-6, f"LOD{r.level}: {r.screen_coverage} <= size / (error x height) "
                  f"= {want:.4f}")
    fkt.check(any("switch to LOD1 below" in n for n in lods.notes), f"the notes say when to switch ({lods.notes})")
    check_glb(os.path.join(tmp, "victim.glb"), ["Victim"], 3, report)
    # the .blend keeps its names; every LOD carries its coverage
    bpy.ops.wm.open_mainfile(filepath=os.path.join(tmp, "victim.blend"))
    links = {o.name: LodLink.from_property(o.get(LodLink.PROPERTY)) for o in bpy.data.objects}
    fkt.check("Victim" in links and links["Victim"] is None and "Victim_LOD0" not in links,
              f"the .blend keeps the original's name ({sorted(links)})")
    fkt.check([links[f"Victim_LOD{k}"].screen_coverage for k in (1, 2, 3)] == cov,
              "each LOD object carries its screen coverage")
    objs = reimport_fbx(os.path.join(tmp, "victim.fbx"))
    chain = [f"Victim_LOD{k}" for k in range(4)]
    fkt.check(all(n in objs for n in chain), f"the FBX holds {chain} ({sorted(objs)})")
    parents = {objs[n].parent.name if objs.get(n) and objs[n].parent else None for n in chain}
    fkt.check(len(parents) == 1 and None not in parents, f"all levels under one parent ({parents})")


def test_one_file_per_level():
    """--lod-files: NAME_LOD0 (the original) .. NAME_LOD3, each one level, no chain in any."""
    tmp = tempfile.mkdtemp()
    report = detect(os.path.join(fkt.SAMPLES, "victim.blend"), tmp, "--lods", "0.5,0.25,0.1", "--export", "glb,fbx",
                    "--lod-files")
    files = sorted(os.path.basename(p) for p in report.outputs)
    want = sorted(["victim.blend"] + [f"victim_LOD{k}.{e}" for k in range(4) for e in ("glb", "fbx")])
    fkt.check(files == want and all(os.path.isfile(p) for p in report.outputs), f"the files are {want} ({files})")
    counts = []
    for k in range(4):
        with open(os.path.join(tmp, f"victim_LOD{k}.glb"), "rb") as f:
            doc, _ = gltf.read_glb(f.read())
        names = [n.get("name") for n in doc["nodes"] if "mesh" in n]
        fkt.check(names == ["Victim" if k == 0 else f"Victim_LOD{k}"] and "MSFT_lod" not in json.dumps(doc),
                  f"victim_LOD{k}.glb holds that level alone ({names})")
        counts.append(sum(doc["accessors"][p["indices"]]["count"] // 3 for m in doc["meshes"] for p in m["primitives"]))
    fkt.check(counts == sorted(counts, reverse=True) and counts[1:] == [r.triangles for r in report.lods.ratios],
              f"each file's triangles are its level's ({counts})")


def test_a_rigged_characters_chain_keeps_its_skin():
    fkt.open_sample("victim")
    meshes = [o for o in bpy.context.view_layer.objects if o.type == 'MESH']
    bpy.ops.object.select_all(action='DESELECT')
    bpy.ops.object.armature_add(location=(0, 0, 0))
    arm = bpy.context.active_object
    arm.name = "Rig"
    bpy.ops.object.mode_set(mode='EDIT')
    bone = arm.data.edit_bones[0]
    bone.name, bone.head, bone.tail = "Root", (0, 0, 0), (0, 0, 1)
    bpy.ops.object.mode_set(mode='OBJECT')
    for o in meshes:
        o.parent = arm
        m = o.modifiers.new("Armature", 'ARMATURE')
        m.object = arm
        o.vertex_groups.new(name="Root").add(list(range(len(o.data.vertices))), 1.0, 'REPLACE')
        o.shape_key_add(name="Basis")
        key = o.shape_key_add(name="Swell")
        co = np.empty(3 * len(o.data.vertices), np.float32)
        o.data.vertices.foreach_get("co", co)
        key.data.foreach_set("co", co * 1.05)
        key.value = 0.0  # (5.x adds a key at 1.0): the rest pose is the basis
    tmp = tempfile.mkdtemp()
    rigged = os.path.join(tmp, "rigged.blend")
    bpy.ops.wm.save_as_mainfile(filepath=rigged)
    out = os.path.join(tmp, "out")
    report = detect(rigged, out, "--lods", "0.5,0.1", "--export", "glb,fbx")
    mesh_names = [o.name for o in meshes]
    doc, b = check_glb(os.path.join(out, "rigged.glb"), mesh_names, 2, report)
    names = [n.get("name") for n in doc["nodes"]]
    skinned = [n.get("name") for n in doc["nodes"] if "skin" in n]
    want = [n + s for n in mesh_names for s in ("", "_LOD1", "_LOD2")]
    fkt.check(len(doc.get("skins", [])) >= 1 and sorted(skinned) == sorted(want),
              f"the GLB has the skin on every level ({skinned}; skins {len(doc.get('skins', []))})")
    fkt.check("Root" in names, "and the skeleton's joint")
    morphed = [n.get("name") for n in doc["nodes"] if "mesh" in n and
               all(p.get("targets") for p in doc["meshes"][n["mesh"]]["primitives"])]
    fkt.check(sorted(morphed) == sorted(want), f"the GLB has the shape key on every level ({morphed})")
    if b is not None:
        fkt.check(b.get("skeletons", 0) >= 1, f"Babylon builds the skeleton ({b.get('skeletons')})")
    objs = reimport_fbx(os.path.join(out, "rigged.fbx"))
    arms = [o for o in objs.values() if o.type == 'ARMATURE']
    levels = [f"{n}_LOD{k}" for n in mesh_names for k in range(3)]
    deformed = [n for n in levels if n in objs and objs[n].parent in arms and
                any(m.type == 'ARMATURE' for m in objs[n].modifiers)]
    fkt.check(len(arms) == 1 and sorted(deformed) == sorted(levels),
              f"the FBX's levels hang from the armature and deform with it ({deformed}, armatures {len(arms)})")
    keyed = [n for n in levels if n in objs and objs[n].data.shape_keys is not None
             and "Swell" in objs[n].data.shape_keys.key_blocks]
    fkt.check(sorted(keyed) == sorted(levels), f"the FBX's levels keep the shape key ({keyed})")
    if len(arms) == 1 and deformed:
        check_posed(arms[0], [objs[n] for n in deformed])


def check_posed(arm, objects):
    """Posed after the re-import, every level's vertices are where its skin puts them: with the
    one bone's weight 1 on every vertex, the bone's pose applied to the rest positions."""
    pb = arm.pose.bones[0]
    pb.rotation_mode = 'XYZ'
    pb.rotation_euler = (0.6, 0.0, 0.3)
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    mw = np.array(arm.matrix_world)
    skin = mw @ np.array(pb.matrix) @ np.linalg.inv(np.array(pb.bone.matrix_local)) @ np.linalg.inv(mw)
    for o in objects:
        n = len(o.data.vertices)
        rest = np.empty(3 * n, np.float32)
        o.data.vertices.foreach_get("co", rest)
        rest = np.c_[rest.reshape(-1, 3), np.ones(n)] @ np.array(o.matrix_world).T
        ev = o.evaluated_get(dg)
        me = ev.to_mesh()
        try:
            posed = np.empty(3 * len(me.vertices), np.float32)
            me.vertices.foreach_get("co", posed)
        finally:
            ev.to_mesh_clear()
        fkt.check(len(posed) == 3 * n, f"{o.name}: the posed mesh has its vertices ({len(posed) // 3} of {n})")
        if len(posed) != 3 * n:
            continue
        posed = np.c_[posed.reshape(-1, 3), np.ones(n)] @ np.array(ev.matrix_world).T
        want = rest @ skin.T
        size = np.ptp(rest[:, :3], axis=0).max()
        off = np.abs(posed[:, :3] - want[:, :3]).max() / size
        moved = np.abs(posed[:, :3] - rest[:, :3]).max() / size
        fkt.check(moved > 0.1 and off < 1e-3, f"{o.name}: posed, moved {moved:.3f} of its size, "
                                              f"{off:.2g} off where its skin puts it")
    pb.rotation_euler = (0.0, 0.0, 0.0)


fkt.run_tests(dict(globals()))
