"""Detect Face on the MakeHuman body and the MORSE victim: the face gets the importance,
the body none, nothing else in the file changes, and Decimate keeps the face denser."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fkt  # noqa: E402

for name in ("makehuman", "victim"):
    fkt.open_sample(name)
    objects = [o for o in bpy.context.scene.objects if o.type == 'MESH']
    fkt.select(objects)
    bpy.context.scene.facekeep.scope = 'SELECTED'
    scene = bpy.context.scene
    camera_before, engine_before, frame_before = scene.camera, scene.render.engine, scene.frame_current
    before = fkt.datablocks()

    result = bpy.ops.object.facekeep_detect()
    fkt.check(result == {'FINISHED'}, f"{name}: detect finished ({result})")
    for o in objects:
        fkt.check("FaceKeep" in o.vertex_groups, f"{name}: {o.name} has the FaceKeep group")
        fkt.check(o.get("facekeep", {}).get("status") == "ok", f"{name}: {o.name} status ok")
    info = objects[0]["facekeep"]
    fkt.check(info["confidence"] >= 0.5, f"{name}: confidence {info['confidence']:.2f} >= 0.5")
    changes = fkt.diff_datablocks(before, fkt.datablocks())
    fkt.check(not changes, f"{name}: no data-block added or removed ({changes})")
    fkt.check(scene.camera == camera_before and scene.render.engine == engine_before
              and scene.frame_current == frame_before, f"{name}: camera, engine and frame untouched")

    box = fkt.manifest(name)["face_box"]
    precision, recall, w, pos, inside = fkt.face_metrics(objects, "FaceKeep", box)
    fkt.check(precision >= 0.9, f"{name}: precision {precision:.3f} >= 0.9")
    fkt.check(recall >= 0.8, f"{name}: recall {recall:.3f} >= 0.8")
    height = pos[:, 2].max() - pos[:, 2].min()
    body = pos[:, 2] < pos[:, 2].max() - 0.3 * height
    fkt.check(w[body].max() == 0, f"{name}: the body below the head has no importance (max {w[body].max():.2f})")

    # Decimate at 0.1 keeps the face denser than the body
    fkt.check(bpy.ops.object.facekeep_add_decimate() == {'FINISHED'}, f"{name}: add decimate")
    dg = bpy.context.evaluated_depsgraph_get()
    kept_face = kept_all = total_face = total_all = 0
    for o in objects:
        me = o.evaluated_get(dg).to_mesh()
        co = np.empty(len(me.vertices) * 3, np.float32)
        me.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3) @ np.array(o.matrix_world)[:3, :3].T + np.array(o.matrix_world)[:3, 3]
        lo, hi = np.array(box["min"]), np.array(box["max"])
        kept_face += int(((co >= lo) & (co <= hi)).all(1).sum())
        kept_all += len(co)
        o.evaluated_get(dg).to_mesh_clear()
    total_face, total_all = int(inside.sum()), len(pos)
    face_share, all_share = kept_face / total_face, kept_all / total_all
    # measured at strength 1: MakeHuman keeps 0.30 of its face-box vertices, the victim 0.195,
    # against 0.10 overall (plain Decimate: 0.075 and 0.033)
    fkt.check(face_share > 1.5 * all_share,
              f"{name}: decimated face keeps {face_share:.2f} of its vertices vs {all_share:.2f} overall")
fkt.done()
