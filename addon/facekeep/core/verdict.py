"""Whether the region is a face, and how sure (no bpy): agreement and confidence, the 3D
landmarks and the direction the face looks, the weights mirrored about the face's plane,
and the reason a region is not a face. Everything here reads one search's Evidence
(core/evidence.py); the search loop (core/pipeline.py) asks."""
import numpy as np

from .detectors import LANDMARKS
from .geometry import nearest_axis

# Confidence is full once boxes from this many distinct sampling directions land on the face
# region. One frontal view gives 3-4 boxes (cascades x passes) from one direction, so the count
# is of directions; 3 was chosen with the 0.25 threshold on the issue-4 samples (weakest real
# face 0.50, Mr. Fixit 0.17). It equals the default hit_threshold only by coincidence.
FULL_AGREEMENT_DIRECTIONS = 3
# A sampling direction within 60 degrees of where the face looks should see it: BlazeFace found
# the samples' faces in 61 of 72 renders at +-60 degrees of yaw (issue 8's measurement); a
# goggled monster's "face" was found from 2 of its 7 such directions, every real sample's from
# all or all but one.
FACING_COSINE = 0.5
# A face needs boxes from at least this many distinct directions: one box, or boxes from one
# direction only (a frontal view gives 3-4 from cascades x passes), never make a face.
MIN_AGREEING_DIRECTIONS = 2


def agreement(ev, region):
    """Confidence from agreement: which boxes and directions put score on the region, and,
    once the landmarks say where the face looks, which share of the sampling directions
    that face it (within the detector's field, FACING_COSINE) found it there.

    Returns (confidence, boxes on the region, agreeing sampling directions, box share,
    (facing sampling directions, of them agreeing) or None)."""
    on_region = [b for b in ev.accepted_boxes() if b.vertices.size and region[b.vertices].any()]
    agreeing = {b.view for b in on_region if b.kind == "sampling"}
    share = len(on_region) / len(ev.boxes) if ev.boxes else 0.0
    confidence = min(1.0, len(agreeing) / FULL_AGREEMENT_DIRECTIONS) * share if region.any() else 0.0
    facing = ev.face_direction(on_region)
    seen = None
    if facing is not None:
        expected = [i for i, v in enumerate(ev.views)
                    if v.kind == "sampling" and float(np.dot(v.direction, facing)) >= FACING_COSINE]
        seen = (len(expected), len(agreeing.intersection(expected)))
        # Laplace's rule of succession: one or two facing directions say little either way
        confidence *= (seen[1] + 1) / (seen[0] + 1)
    return confidence, on_region, len(agreeing), share, seen


def landmarks_3d(ev, on_region, positions):
    """Landmarks of the boxes on the face: per kind the median of its surface points over
    all views, the character vertex nearest to it, how many views voted, and the
    direction the face looks."""
    votes = [{"view": b.view, "kind": kind, "point": point}
             for b in on_region for kind, point in b.marks.items()]
    out = {}
    for kind, name in enumerate(LANDMARKS):
        pts = [m["point"] for m in votes if m["kind"] == kind]
        if not pts:
            continue
        med = np.median(np.asarray(pts), axis=0)
        nearest = int(np.argmin(np.linalg.norm(positions - med, axis=1)))
        out[name] = {"position": [round(float(x), 6) for x in med], "vertex": nearest,
                     "views": len({m["view"] for m in votes if m["kind"] == kind})}
    direction = []
    if all(k in out for k in ("right_eye", "left_eye", "mouth")):
        re, le, mo = (np.asarray(out[k]["position"], np.float64) for k in ("right_eye", "left_eye", "mouth"))
        n = np.cross(le - re, mo - re)  # the normal of the eyes-mouth triangle, turned toward the cameras
        seen = np.sum([ev.views[m["view"]].direction for m in votes], axis=0)
        if np.linalg.norm(n) > 0:
            n /= np.linalg.norm(n)
            if np.dot(n, seen) < 0:
                n = -n
            direction = [round(float(x), 4) for x in n]
    return {"landmarks": out, "landmark_views": len({m["view"] for m in votes}), "face_direction": direction}


def mirrored(fk, mesh, weights, landmarks, mirror):
    """The weights made symmetric about the face's mirror plane, the plane between its eyes
    (landmarks, _landmarks_3d): a face is, and the scores of one side can fall short of the
    other's (Sydney: her right chin 0.02, her left 0.72, her mesh mirrored to within a tenth
    of the eye distance), so a LOD would keep one half of a face better than the other.
    fk.mirror_max pairs each weighted vertex with the vertex nearest to its mirror image
    within the mean length of its edges, so a part without a counterpart (a fringe over one
    eye, a hat brim's side) lends nothing. Unchanged without both eyes (the cascades) and
    with the mirror setting off."""
    eyes = [landmarks.get(k) for k in ("right_eye", "left_eye")]
    if not mirror or not all(eyes) or not weights.any():
        return weights
    right, left = (np.asarray(e["position"], np.float64) for e in eyes)
    axis = left - right
    if not np.linalg.norm(axis) > 0:
        return weights
    return fk.mirror_max(mesh, weights, ((right + left) / 2).astype(np.float32),
                              (axis / np.linalg.norm(axis)).astype(np.float32))


def no_face(ev, region, confidence, agree_dirs, min_confidence):
    """Why the region is not a face (the message), or None when it is."""
    if not ev.boxes:
        return "no face was detected in any view"
    if agree_dirs < MIN_AGREEING_DIRECTIONS:
        return (f"no reliable face: boxes from only {agree_dirs} direction(s) agree, "
                f"{MIN_AGREEING_DIRECTIONS} are needed ({len(ev.boxes)} boxes)")
    if not region.any() or confidence < min_confidence:
        return (f"no reliable face: confidence {confidence:.2f} is below {min_confidence:.2f} "
                f"({len(ev.boxes)} boxes, {agree_dirs} agreeing directions)")
    return None


def looks_along_up(ev, on_region, positions):
    """Whether the face of these boxes (on the region, from _strength) looks nearer along
    the up axis (up or down) than along any horizontal axis, by its landmarks (False
    without them: an empty face_direction)."""
    direction = landmarks_3d(ev, on_region, positions).get("face_direction")
    return bool(direction) and nearest_axis(direction).lstrip("-") == ev.settings.up_axis.lstrip("-")
