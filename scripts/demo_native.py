"""Runs the native core end to end without Blender and prints what it found."""
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "addon"), str(ROOT / "tests" / "python")]

import numpy as np  # noqa: E402

from facekeep import _native as fk  # noqa: E402
from conftest import ALT2, LBP, read_bmp, look_at, perspective, project  # noqa: E402
from test_pipeline import character  # noqa: E402

image = read_bmp(ROOT / "tests" / "fixtures" / "makehuman_face_512.bmp")
det = fk.FaceDetector([ALT2, LBP])
t = time.perf_counter()
found = det.detect_details(image)
print(f"detect: {len(found['boxes'])} boxes on the MakeHuman render in {1000 * (time.perf_counter() - t):.0f} ms")
for box, cascade in zip(found["boxes"], found["cascade"]):
    print(f"  {pathlib.Path(det.cascade_files[cascade]).stem}: x={box[0]:.0f} y={box[1]:.0f} "
          f"w={box[2]:.0f} h={box[3]:.0f} neighbours={box[4]:.0f}")

pos, tris, is_head, is_face = character()
mesh, occ = fk.Mesh(pos, tris), fk.Occluders(pos, tris)
centre = (pos.min(0) + pos.max(0)) / 2
proj = perspective(40, 0.1, 100)
scores = np.zeros(mesh.vertex_count, np.float32)
views = fk.latlong_directions(8, 3)
for d in views:
    view = look_at(centre + 5 * d, centre, (0, 0, 1))
    if d @ np.array([0, -1, 0]) > 0.5:  # an oracle boxes the face when it looks at the camera
        px = project(pos[is_face], view, proj, 256, 256)
        (x0, y0), (x1, y1) = px.min(0), px.max(0)
        fk.score_view(mesh, occ, view, proj, 256, 256, [[x0, y0, x1 - x0, y1 - y0]], scores)
filtered, info = fk.filter_groups(mesh, fk.close(mesh, scores), up=(0, 0, 1))
weights = fk.importance_weights(fk.smooth(mesh, filtered, iterations=2))
print(f"synthetic character: {mesh.vertex_count} vertices, {len(views)} views, {info['group_count']} group(s), "
      f"biased max score {info['biased_max_score']:.2f}")
print(f"  mean importance: face {weights[is_face].mean():.2f}, rest of head "
      f"{weights[is_head & ~is_face].mean():.2f}, body {weights[~is_head].mean():.2f}")
