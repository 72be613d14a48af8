"""The batch command: ten inputs of several formats with one corrupt file, in two worker
processes: nine processed, one error, exit status 1, no partial outputs, inputs untouched;
a worker that dies does not stop the others; usage errors exit 2; --shard splits."""
import glob
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

CLI = os.path.join(fkt.ROOT, "addon", "cli.py")
FAST = ["--no-refine", "--max-level", "0", "--resolution", "384"]


def run(*argv, env=None):
    cmd = [bpy.app.binary_path, "--background", "--factory-startup", "--python", CLI, "--", *argv]
    p = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, **(env or {})), timeout=1200)
    return p.returncode, p.stderr


def digest(path):
    return hashlib.sha1(open(path, "rb").read()).hexdigest()


work = tempfile.mkdtemp()
inputs = []
for i in (1, 2):
    dst = os.path.join(work, f"victim{i}.blend")
    shutil.copy(os.path.join(fkt.SAMPLES, "victim.blend"), dst)
    inputs.append(dst)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)


def operator(*paths):
    """The first of these operators this Blender has (the STL/PLY exporters moved to wm.* in
    4.x; COLLADA is missing from Debian 13's build and gone in 5.0), or None."""
    for path in paths:
        mod, name = path.split(".")
        op = getattr(getattr(bpy.ops, mod), name)
        try:
            op.get_rna_type()
            return op
        except (AttributeError, KeyError):
            continue
    return None


collada = operator("wm.collada_export")
exports = {"sphere.obj": lambda p: bpy.ops.wm.obj_export(filepath=p, export_materials=False),
           "sphere.stl": lambda p: operator("wm.stl_export", "export_mesh.stl")(filepath=p),
           "sphere.ply": lambda p: operator("wm.ply_export", "export_mesh.ply")(filepath=p),
           "sphere.fbx": lambda p: bpy.ops.export_scene.fbx(filepath=p),
           # without a COLLADA exporter: a small valid file, which this Blender cannot import
           "sphere.dae": (lambda p: collada(filepath=p)) if collada else (lambda p: open(p, "w").write(
               '<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" '
               'version="1.4.1"><asset/><scene/></COLLADA>'))}
for name, fn in exports.items():
    fn(os.path.join(work, name))
    inputs.append(os.path.join(work, name))
bpy.ops.mesh.primitive_monkey_add(location=(3, 0, 0))
bpy.ops.wm.obj_export(filepath=os.path.join(work, "monkey.obj"), export_materials=False)
inputs.append(os.path.join(work, "monkey.obj"))
bpy.ops.wm.save_as_mainfile(filepath=os.path.join(work, "scene.blend"))
inputs.append(os.path.join(work, "scene.blend"))
with open(os.path.join(work, "corrupt.blend"), "wb") as f:
    f.write(b"BLENDER-v304" + os.urandom(4096))
inputs.append(os.path.join(work, "corrupt.blend"))
fkt.check(len(inputs) == 10, f"ten inputs ({len(inputs)})")
hashes = {p: digest(p) for p in inputs}

out = os.path.join(work, "out")
code, err = run("detect", *inputs, "--output-dir", out, "--jobs", "2", "--decimate", "0.5",
                "--export", "weights,obj", *FAST)
print(err[-3000:])
fkt.check(code == 1, f"exit status 1 when one input failed (got {code})")
summary = json.load(open(os.path.join(out, "summary.json")))
by_name = {os.path.basename(e["input"]): e for e in summary["results"]}
failing = 1 if collada else 2  # the corrupt file (and the .dae where there is no importer)
fkt.check(summary["counts"]["error"] == failing and by_name["corrupt.blend"]["status"] == "error",
          f"the corrupt file is the one error ({summary['counts']})")
fkt.check(summary["counts"]["ok"] + summary["counts"]["no_face"] == 10 - failing, "the others were processed")
if not collada:
    fkt.check(by_name["sphere.dae"]["status"] == "error" and "COLLADA" in by_name["sphere.dae"]["message"],
              f"no COLLADA importer: a clear message ({by_name['sphere.dae']['message']})")
fkt.check(by_name["victim1.blend"]["status"] == "ok" and by_name["sphere.obj"]["status"] == "no_face",
          "the victim has a face, the sphere has none")
fkt.check("could not be read" in by_name["corrupt.blend"]["message"],
          f"the error says what happened ({by_name['corrupt.blend']['message']})")
files = set(os.listdir(out))
fkt.check(not [f for f in files if ".fk-part-" in f or ".part" in f], f"no partial files ({sorted(files)})")
fkt.check(not [f for f in files if f.startswith("corrupt.") and not f.endswith(".report.json")],
          "no outputs for the failed input")
for stem in ("victim1", "sphere", "monkey"):
    for ext in (".blend", ".weights", ".obj", ".report.json"):
        fkt.check(f"{stem}{ext}" in files or any(f.startswith(stem + "_") and f.endswith(ext) for f in files),
                  f"{stem}{ext} written")
rep = json.load(open(os.path.join(out, "victim1.report.json")))
fkt.check(rep["objects"][0]["face_vertices"] > 0 and "render" in rep["seconds"] and rep["settings"]["max_level"] == 0,
          "a report holds objects, seconds per stage and the settings")
reports = [json.load(open(os.path.join(out, f))) for f in files if f.endswith(".report.json")]
startups = [r["seconds"]["blender_startup"] for r in reports if "blender_startup" in r.get("seconds", {})]
fkt.check(1 <= len(startups) < len(reports) and all(0 < s < 60 for s in startups),
          f"Blender's start-up is reported once per worker process ({startups} in {len(reports)} reports)")
fkt.check(all(digest(p) == h for p, h in hashes.items()), "no input was modified")
lines = [l for l in err.splitlines() if l.startswith("[facekeep]")]
fkt.check(len(lines) >= 11, f"a progress line per input and a closing line ({len(lines)})")

# a worker that dies (as on a segfault) costs only the file it was on
out2 = os.path.join(work, "out2")
code, err = run("detect", inputs[2], inputs[3], inputs[4], "--output-dir", out2, *FAST,
                env={"FACEKEEP_TEST_CRASH_ON": "sphere.stl"})
summary = json.load(open(os.path.join(out2, "summary.json")))
statuses = {os.path.basename(e["input"]): e["status"] for e in summary["results"]}
fkt.check(code == 1 and statuses == {"sphere.obj": "no_face", "sphere.stl": "error", "sphere.ply": "no_face"},
          f"a crashed worker: that file fails, the others are done ({statuses}, exit {code})")

# usage errors exit 2; --shard takes every N-th input from K
code, _ = run("detect", inputs[0], "--output-dir", out2, "--passes", "xray")
fkt.check(code == 2, f"an unknown pass is a usage error (exit {code})")
code, _ = run("detect", os.path.join(work, "notes.txt"), "--output-dir", out2)
fkt.check(code == 2, f"an unsupported input type is a usage error (exit {code})")
code, _ = run("frobnicate")
fkt.check(code == 2, f"an unknown command is a usage error (exit {code})")
out3 = os.path.join(work, "out3")
code, err = run("detect", *inputs[2:8], "--output-dir", out3, "--shard", "1/3", *FAST)
summary = json.load(open(os.path.join(out3, "summary.json")))
shard_has_dae = "sphere.dae" in [os.path.basename(p) for p in inputs[2:8][1::3]]
fkt.check(code == (1 if shard_has_dae and not collada else 0) and [os.path.basename(e["input"]) for e in summary["results"]] ==
          [os.path.basename(p) for p in inputs[2:8][1::3]], f"--shard 1/3 ({err[-300:]})")
shutil.rmtree(work)
fkt.done()
