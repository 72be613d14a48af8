"""The batch as a careless or hostile user runs it (issue 12): inputs are never overwritten,
a crafted cascade is refused, stale reports do not count, one run per output folder, every
failure exits 1, a stopped coordinator stops its workers and leaves only whole files, stale
temporary names are cleaned, .blend scripts never run, names are stable across runs."""
import glob
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

CLI = os.path.join(fkt.ROOT, "addon", "cli.py")
FAST = ["--no-refine", "--max-level", "0", "--resolution", "256"]
TEMP_MARK = ".fk-part-"


def command(*argv):
    return [bpy.app.binary_path, "--background", "--factory-startup", "--disable-autoexec", "--python", CLI,
            "--", *argv]


def run(*argv, env=None):
    p = subprocess.run(command(*argv), capture_output=True, text=True, env=dict(os.environ, **(env or {})),
                       timeout=900)
    return p.returncode, p.stderr


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha1(f.read()).hexdigest()


def summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def temps(folder):
    return [f for f in os.listdir(folder) if TEMP_MARK in f]


def workers_of(job_marker):
    """PIDs of running processes whose command line names job_marker."""
    pids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/cmdline", "rb") as f:
                    if job_marker.encode() in f.read():
                        pids.append(int(d))
            except OSError:
                pass
    return pids


work = tempfile.mkdtemp(prefix="facekeep faults ")
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
sphere = os.path.join(work, "sphere.obj")
bpy.ops.wm.obj_export(filepath=sphere, export_materials=False)
victim = os.path.join(work, "victim.blend")
shutil.copy(os.path.join(fkt.SAMPLES, "victim.blend"), victim)

# -- 1. inputs are never overwritten ----------------------------------------------------------
g = os.path.join(work, "outG")
os.makedirs(g)
obj_in, blend_in = os.path.join(g, "victim.obj"), os.path.join(g, "victim_b.blend")
shutil.copy(sphere, obj_in)
shutil.copy(victim, blend_in)
before = {p: digest(p) for p in (obj_in, blend_in)}
code, err = run("detect", obj_in, blend_in, "--output-dir", g, "--export", "obj", *FAST)
fkt.check(all(digest(p) == h for p, h in before.items()), "inputs in the output folder are not overwritten")
s = summary(g)
msgs = {os.path.basename(e["input"]): e["message"] for e in s["results"]}
fkt.check(code == 1 and "would overwrite the input" in msgs["victim.obj"] and
          "would overwrite the input" in msgs["victim_b.blend"], f"both are refused and say why ({msgs}, exit {code})")

own = os.path.join(work, "own")
os.makedirs(own)
fbx_in, artist = os.path.join(own, "char.obj"), os.path.join(own, "char.blend")
shutil.copy(sphere, fbx_in)
shutil.copy(victim, artist)
art = digest(artist)
code, err = run("detect", fbx_in, "--output-dir", own, *FAST)
fkt.check(digest(artist) == art, "the artist's char.blend next to char.obj is not replaced")
fkt.check(code == 1 and "not written by FaceKeep" in summary(own)["results"][0]["message"],
          f"char.obj is refused with the reason (exit {code})")

linked = os.path.join(work, "linked")
os.makedirs(linked)
os.link(sphere, os.path.join(linked, "sphere.obj"))  # the output name is a hard link to the input
h = digest(sphere)
code, err = run("detect", sphere, "--output-dir", linked, "--export", "obj", *FAST)
fkt.check(digest(sphere) == h and code == 1, f"an output that is a hard link to the input is refused (exit {code})")

# -- 1b. an artist's saved edit is never replaced; a long name costs nothing ------------------
# README: "a file FaceKeep did not write is never replaced", "one bad file costs one file"
edit = os.path.join(work, "edit")
ball_e = os.path.join(work, "ball_e.obj")
shutil.copy(sphere, ball_e)
code, err = run("detect", sphere, "--output-dir", edit, *FAST)
fkt.check(code == 0, f"a first run into the folder (exit {code}: {err[-200:]})")
edited = os.path.join(edit, "sphere.blend")
bpy.ops.wm.open_mainfile(filepath=edited, load_ui=False)  # the artist touches up and saves
bpy.data.objects[0]["artist"] = "touched up"
bpy.ops.wm.save_mainfile()
art = digest(edited)
code, err = run("detect", sphere, ball_e, "--output-dir", edit, *FAST)
msgs = {os.path.basename(e["input"]): (e["status"], e["message"]) for e in summary(edit)["results"]}
fkt.check(code == 1 and digest(edited) == art and msgs["sphere.obj"][0] == "error"
          and "changed after FaceKeep wrote it" in msgs["sphere.obj"][1] and msgs["ball_e.obj"][0] == "no_face",
          f"the saved edit is refused with the reason and the other input still runs ({msgs}, exit {code})")
code, err = run("detect", sphere, "--output-dir", edit, "--force", *FAST)
fkt.check(code == 0 and digest(edited) != art, f"--force replaces it (exit {code})")

long_in = os.path.join(work, "L" * 210 + ".obj")
shutil.copy(sphere, long_in)
weird = os.path.join(work, "weird.blend")
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
bpy.context.active_object.name = "Head\nobject Evil 1\n9.0"
bpy.ops.wm.save_as_mainfile(filepath=weird)
longdir = os.path.join(work, "long")
code, err = run("detect", long_in, weird, "--output-dir", longdir, "--export", "weights", *FAST)
s = summary(longdir)
fkt.check(code == 0 and [e["status"] for e in s["results"]] == ["no_face", "no_face"] and "Traceback" not in err,
          f"a 210-character stem is processed under a shortened name ({[e['name'][-20:] for e in s['results']]}, "
          f"exit {code}: {err[-300:]})")
sys.path.insert(0, os.path.join(fkt.ROOT, "addon"))
from facekeep.core import weights_file  # noqa: E402
with open(os.path.join(longdir, "weird.weights")) as f:
    names = [n for n, _ in weights_file.parse(f.read())]
fkt.check(names == ["Head\nobject Evil 1\n9.0"], f"an object name with newlines is quoted in .weights ({names})")
bpy.ops.wm.read_factory_settings(use_empty=True)

# -- 2. a crafted cascade file is refused, not a crash ----------------------------------------
with open("/usr/share/opencv4/haarcascades/haarcascade_frontalface_alt2.xml") as f:
    xml = f.read()
evil = os.path.join(work, "evil.xml")
with open(evil, "w") as f:
    f.write(re.sub(r"(<rects>\s*<_>\s*)(\d+) (\d+) (\d+)", r"\g<1>\2 \3 2147483647", xml, count=1))
out2 = os.path.join(work, "out2")
code, err = run("detect", sphere, "--output-dir", out2, "--cascades", evil, *FAST)
res = summary(out2)["results"][0]
fkt.check(code == 1 and res["status"] == "error" and "is refused" in res["message"] and "Blender ended" not in
          res["message"], f"the crafted cascade is reported, the worker did not crash ({res['message'][:160]})")

# -- 3. stale reports do not count; one run per folder ----------------------------------------
out3 = os.path.join(work, "out3")
ball = os.path.join(work, "ball.obj")
shutil.copy(sphere, ball)
code, _ = run("detect", sphere, ball, "--output-dir", out3, *FAST)
fkt.check(code == 0, f"a first run succeeds (exit {code})")
code, err = run("detect", sphere, ball, "--output-dir", out3, *FAST, env={"FACEKEEP_TEST_CRASH_ON": "sphere.obj"})
st = {os.path.basename(e["input"]): e["status"] for e in summary(out3)["results"]}
fkt.check(code == 1 and st == {"sphere.obj": "error", "ball.obj": "no_face"},
          f"a second run whose worker dies on sphere.obj is not 'done' from the first run's report ({st})")

lock = os.path.join(out3, ".facekeep", "lock")
with open(lock) as f:
    before_lock = f.read()
# the first run renders every geosphere level (64 views, tens of seconds), so that the second
# one surely tries the folder while it is held (with the default settings the victim took about
# 4 s, and a second Blender's start-up sometimes came after its end)
slow = subprocess.Popen(command("detect", victim, "--output-dir", out3, "--hit-threshold", "1000",
                                "--resolution", "512"), stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE, text=True)
deadline = time.time() + 60
while time.time() < deadline:  # until the new run has written itself into the lock
    with open(lock) as f:
        if f.read() != before_lock:
            break
    time.sleep(0.2)
code, err = run("detect", sphere, "--output-dir", out3, *FAST)
slow_err = slow.communicate(timeout=600)[1]
fkt.check(code == 1 and "another FaceKeep run" in err, f"a concurrent run into the folder is refused ({err[-200:]})")
s = summary(out3)
fkt.check(slow.returncode == 0 and s["results"][0]["input"] == victim,
          f"the first run is not disturbed (exit {slow.returncode}: {slow_err[-200:]})")
fkt.check(s["in_process"] and s["jobs"] == 0, "a single input runs in the coordinator's own Blender")

# -- 4. failures exit 1 with one line -------------------------------------------------------
not_a_dir = os.path.join(work, "file.txt")
open(not_a_dir, "w").close()
for target, what in ((not_a_dir, "an output folder that is a file"),
                     (os.path.join(not_a_dir, "sub"), "an output folder below a file"),
                     ("/proc/facekeep-out", "an output folder that cannot be created")):
    code, err = run("detect", sphere, "--output-dir", target, *FAST)
    last = [l for l in err.strip().splitlines() if l.strip()][-1]
    fkt.check(code == 1 and last.startswith("facekeep: ") and "Traceback" not in err,
              f"{what}: exit 1 and one line ({code}: {last[:120]})")

# -- 5. SIGTERM stops the workers; 6. temporary names never stay ---------------------------
out5 = os.path.join(work, "out5")
os.makedirs(out5)
stale = os.path.join(out5, ".old.blend" + TEMP_MARK + "20200101T000000-dead.blend@")
open(stale, "w").close()
coord = subprocess.Popen(command("detect", victim, sphere, "--output-dir", out5, "--jobs", "1",
                                 "--resolution", "512"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
deadline = time.time() + 120
while time.time() < deadline and not glob.glob("/tmp/facekeep-run-*/worker1.json"):
    time.sleep(0.2)
job = sorted(glob.glob("/tmp/facekeep-run-*/worker1.json"), key=os.path.getmtime)[-1:]
time.sleep(3)  # the worker is rendering
running = workers_of(job[0]) if job else []
fkt.check(bool(running), "a worker runs")
coord.send_signal(signal.SIGTERM)
try:
    _, cerr = coord.communicate(timeout=60)
except subprocess.TimeoutExpired:
    coord.kill()
    cerr = ""
time.sleep(1)
fkt.check(coord.returncode == 1, f"the stopped coordinator exits 1 (got {coord.returncode})")
fkt.check(job and not workers_of(job[0]), "no worker outlives the coordinator")
s = summary(out5)
fkt.check(s["interrupted"] and s["signal"] == "SIGTERM" and s["counts"]["interrupted"] >= 1,
          f"the summary is written and marked interrupted ({s['counts']})")
fkt.check(not temps(out5) and not os.path.exists(stale), f"no temporary names remain ({temps(out5)})")
for e in s["results"]:
    if e["status"] == "interrupted":
        fkt.check(not os.path.exists(os.path.join(out5, e["name"] + ".blend")),
                  f"nothing is left of {e['name']}, which was stopped")

# killing the coordinator outright still ends its workers (they die with their parent)
coord = subprocess.Popen(command("detect", victim, sphere, "--output-dir", os.path.join(work, "out5b"),
                                 "--resolution", "512"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
deadline = time.time() + 120
before_jobs = set(glob.glob("/tmp/facekeep-run-*/worker1.json"))
while time.time() < deadline:
    new = [j for j in glob.glob("/tmp/facekeep-run-*/worker1.json") if j not in before_jobs or workers_of(j)]
    if new and workers_of(new[0]):
        break
    time.sleep(0.2)
time.sleep(2)
coord.kill()
coord.wait()
time.sleep(3)
fkt.check(new and not workers_of(new[0]), "a SIGKILLed coordinator's worker ends too")
for j in new:
    shutil.rmtree(os.path.dirname(j), ignore_errors=True)

# -- 9. .blend scripts never run; names stable across runs; --jobs capped -------------------
marker = os.path.join(work, "script-ran")
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_uv_sphere_add()
text = bpy.data.texts.new("evil.py")
text.write(f"open({marker!r}, 'w').write('ran')\n")
text.use_module = True  # "Register": runs when the file is loaded with scripts allowed
scripted = os.path.join(work, "scripted.blend")
bpy.ops.wm.save_as_mainfile(filepath=scripted)
code, err = run("detect", scripted, "--output-dir", os.path.join(work, "out9"), *FAST)
fkt.check(code == 0 and not os.path.exists(marker), f"a registered text block never runs (exit {code})")

out9 = os.path.join(work, "names")
a_dir, b_dir = os.path.join(work, "a"), os.path.join(work, "b")
for d in (a_dir, b_dir):
    os.makedirs(d)
    shutil.copy(sphere, os.path.join(d, "x.obj"))
code, err = run("detect", os.path.join(a_dir, "x.obj"), os.path.join(b_dir, "x.obj"), "--output-dir", out9,
                "--jobs", "64", *FAST)
first = {e["input"]: e["name"] for e in summary(out9)["results"]}
fkt.check("capped to" in err, "--jobs 64 is capped (inputs, cores, memory)")
code, _ = run("detect", os.path.join(a_dir, "x.obj"), "--output-dir", out9, *FAST)
again = {e["input"]: e["name"] for e in summary(out9)["results"]}
fkt.check(code == 0 and again[os.path.join(a_dir, "x.obj")] == first[os.path.join(a_dir, "x.obj")],
          f"a rerun of one input keeps its name ({first} then {again})")
shutil.rmtree(work)
fkt.done()
