"""The evaluation command on the MakeHuman body, the MORSE victim, Mr. Fixit (the negative)
and the rigged MORSE human at one ratio: detection precision/recall, FaceKeep's face against
plain Decimate's, FaceKeep's simplifier against both, the rigged one in motion, the negative's
check, and a self-contained HTML report."""
import json
import os
import re
import subprocess
import sys
import tempfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402
from facekeep.core.formats import Evaluation  # noqa: E402

out = tempfile.mkdtemp()
cmd = [bpy.app.binary_path, "--background", "--factory-startup", "--python",
       os.path.join(fkt.ROOT, "addon", "cli.py"), "--", "evaluate", "makehuman", "victim", "mrfixit", "morse_human",
       "--output-dir", out, "--ratios", "0.1"]
p = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
print(p.stderr[-2000:])
fkt.check(p.returncode == 0, f"evaluate exits 0 ({p.returncode})")
raw = json.load(open(os.path.join(out, "report.json")))
fkt.check(raw.get("schema_version") == 1, "report.json carries its schema_version")
# read as other tools would (plain JSON), and through its class: both say the same
report = raw
evaluation = Evaluation.from_dict(raw)
fkt.check(evaluation.to_dict() == raw, "report.json round-trips through core.formats.Evaluation")
samples = {s["name"]: s for s in report["samples"]}
for name in ("makehuman", "victim"):
    s = samples[name]
    q = s["detection"]["quality"]
    fkt.check(s["detection"]["status"] == "ok", f"{name}: face found")
    fkt.check(q["precision"] >= 0.9, f"{name}: precision {q['precision']} >= 0.9")
    fkt.check(q["recall"] >= 0.8, f"{name}: recall {q['recall']} >= 0.8")
    r = s["ratios"][0]
    plain, keep = r["plain"], r["facekeep"]
    fkt.check(abs(keep["triangles"] - plain["triangles"]) <= 0.02 * plain["triangles"],
              f"{name}: both LODs have the same budget ({plain['triangles']} / {keep['triangles']})")
    fkt.check(keep["face_error"]["mean"] < plain["face_error"]["mean"],
              f"{name}: FaceKeep's face error {keep['face_error']['mean']:.3g} < plain {plain['face_error']['mean']:.3g}")
    fkt.check(keep["face_image_error"] < plain["face_image_error"],
              f"{name}: face image error {keep['face_image_error']} < plain {plain['face_image_error']}")
    fkt.check(len(s["tradeoff"]["rows"]) >= 3, f"{name}: the trade-off table is there")
    simp = r["simplifier"]
    fkt.check(abs(simp["triangles"] - plain["triangles"]) <= 0.02 * plain["triangles"],
              f"{name}: the simplifier's LOD has plain's budget ({plain['triangles']} / {simp['triangles']})")
    fkt.check(simp["face_error"]["mean"] < plain["face_error"]["mean"]
              and simp["body_error"]["mean"] < keep["body_error"]["mean"],
              f"{name}: simplifier face {simp['face_error']['mean']:.3g} < plain's, body {simp['body_error']['mean']:.3g} "
              f"< FaceKeep Decimate's {keep['body_error']['mean']:.3g}")
    fkt.check(simp.get("features_error") and simp.get("face_image_error_textured") is not None and s.get("verdict"),
              f"{name}: eyes-nose-mouth error, textured image error and the verdict are reported")
    fkt.check("on the textured close-ups" in s.get("verdict", ""), f"{name}: the verdict reads the textured strip too")
rig = evaluation.samples[[s.name for s in evaluation.samples].index("morse_human")]
fkt.check(rig.detection.status == "ok" and rig.detection.quality.precision >= 0.9 and rig.detection.quality.recall >= 0.8,
          f"morse_human: the rigged man's face is found ({rig.detection.status}, {rig.detection.quality})")
motion = rig.ratios[0].in_motion
fkt.check(motion is not None and len(motion.simplifier.poses) == 8 and motion.plain.poses == motion.simplifier.poses
          and abs(motion.simplifier.triangles - motion.plain.triangles) <= 0.02 * motion.plain.triangles,
          "morse_human: measured in motion, 8 frames of its walk, both LODs at one count")
fkt.check(motion.simplifier.face_error.mean < motion.plain.face_error.mean and motion.face_vs_plain < 1,
          f"morse_human: in motion the simplifier's face error is below plain's ({motion.face_vs_plain}x)")
fkt.check(motion.body_vs_plain <= 1.2 and rig.ratios[0].simplifier_vs_plain.body_error <= 1.2,
          f"morse_human: the body in motion ({motion.body_vs_plain}x) and at rest "
          f"({rig.ratios[0].simplifier_vs_plain.body_error}x) within 1.2x plain's (a LOD that lost its skin would not be)")
fkt.check("In motion at ratio 0.1" in open(os.path.join(out, "report.html")).read(), "report.html says it")
for name in ("makehuman", "victim"):
    fkt.check(samples[name]["ratios"][0].get("in_motion") is None, f"{name}: not rigged, nothing in motion")
neg = samples["mrfixit"]["detection"]
fkt.check(neg["status"] == "no_face" or neg["confidence"] < 0.25,
          f"mrfixit: no face, or confidence below 0.25 ({neg['status']}, {neg['confidence']})")
page = open(os.path.join(out, "report.html")).read()
# no link out of the page: "http" outside the pictures' own bytes (base64 holds "http" by chance:
# one in ~17M four-letter runs, a 12 MB report often has one) and the SVG namespace
text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]*", "", page).replace("http://www.w3.org/2000/svg", "")
fkt.check(page.count("data:image/png;base64,") >= 8 and "<svg" in page and "http" not in text,
          "report.html is self-contained with pictures and a plot")
fkt.check(", untextured</b>" in page and ", textured</b>" in page, "report.html shows both close-up strips")
fkt.done()
