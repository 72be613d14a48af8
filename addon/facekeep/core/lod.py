"""What the LOD simplifier reads: per-vertex importance from what the detection knows.

The curve (docs/how-it-works.md, "The LOD simplifier"):

- eyes, nose tip and mouth: 1.0 within CORE_RADIUS x the eye distance of each landmark, a
  smoothstep down to 0 at (1 + CORE_FALLOFF) x that (the features people look at first: the
  eye openings, the nose tip, the lips);
- the rest of the face: FACE_LEVEL x the detection's weight (the face group: 1 on the face,
  its own geodesic falloff into the head, settings `grow` and `smooth_iterations`);
- the head around the face: HEAD_LEVEL at the landmarks' centre out to half of HEAD_RADIUS
  eye distances, a smoothstep to 0 at HEAD_RADIUS (its outline is what a person sees next);
- everything else 0, so a tight region costs the body little.

The simplifier multiplies a collapse's cost by 1 + IMPORTANCE_FACTOR x importance, so the face
costs FACE_COST and the head HEAD_COST times the body (FACE_LEVEL and HEAD_LEVEL are those costs
over the factor: the factor decides the core alone).

Where the numbers come from: the eye distance is the scale every face brings with it
(landmarks from BlazeFace, projected on the surface, the median over the agreeing views);
HEAD_RADIUS 2.5 eye distances reaches the crown and most of the back of the head (eyes to crown
is about 1.9 interpupillary distances, eyes to the back of the head about 2.9). The radii,
costs and the factor were swept on MakeHuman and reported on the others: the sweeps and the
held-out numbers are in docs/measurements.md ("The LOD importance curve"). Without landmarks
(cascades only) the importance is the face group alone.
"""
import numpy as np

from .geometry import smoothstep

CORE_LANDMARKS = ("right_eye", "left_eye", "nose_tip", "mouth")
CORE_RADIUS = 0.25
CORE_FALLOFF = 0.25
HEAD_RADIUS = 2.5
# the simplifier's cost factor: cost x (1 + IMPORTANCE_FACTOR x importance)
IMPORTANCE_FACTOR = 450.0
# what the face and the head cost, times the body's (1 + factor x level)
FACE_COST = 61.0
HEAD_COST = 91.0
FACE_LEVEL = (FACE_COST - 1.0) / IMPORTANCE_FACTOR
HEAD_LEVEL = (HEAD_COST - 1.0) / IMPORTANCE_FACTOR
# the evaluation's eyes-nose-mouth region: within this many eye distances of those landmarks
# (fixed, independent of CORE_RADIUS, so a change of the curve cannot move the yardstick)
FEATURE_RADIUS = 0.25


def core_weights(positions, landmarks, radius=None):
    """1 within radius x eye distance of the eyes, nose tip and mouth, smoothstep to 0 at
    (1 + CORE_FALLOFF) x that (radius: CORE_RADIUS); all 0 when the landmarks are missing.
    positions (V, 3); landmarks: name -> {position}."""
    pts = {k: np.asarray(landmarks[k]["position"], np.float64) for k in CORE_LANDMARKS
           if k in (landmarks or {}) and "position" in landmarks[k]}
    out = np.zeros(len(positions), np.float32)
    if "right_eye" not in pts or "left_eye" not in pts:
        return out
    eyes = float(np.linalg.norm(pts["right_eye"] - pts["left_eye"]))
    if not np.isfinite(eyes) or eyes <= 0:
        return out
    r = (CORE_RADIUS if radius is None else radius) * eyes
    p = np.asarray(positions, np.float64)
    for c in pts.values():
        d = np.linalg.norm(p - c, axis=1)
        out = np.maximum(out, smoothstep(1.0 - (d - r) / (CORE_FALLOFF * r)).astype(np.float32))
    return out


def head_weights(positions, landmarks):
    """1 at the landmarks' centre, smoothstep to 0 at HEAD_RADIUS eye distances: the head
    around the face, whose outline a person sees next (0 without landmarks)."""
    pts = [np.asarray(landmarks[k]["position"], np.float64) for k in CORE_LANDMARKS if k in (landmarks or {})]
    out = np.zeros(len(positions), np.float32)
    if HEAD_LEVEL <= 0 or len(pts) < 4:
        return out
    eyes = float(np.linalg.norm(pts[0] - pts[1]))
    if not np.isfinite(eyes) or eyes <= 0:
        return out
    d = np.linalg.norm(np.asarray(positions, np.float64) - np.mean(pts, axis=0), axis=1)
    return smoothstep(2.0 * (1.0 - d / (HEAD_RADIUS * eyes))).astype(np.float32)


def importance(positions, face_weights, landmarks=None):
    """The simplifier's importance in [0, 1] per vertex (the curve above)."""
    face = np.clip(np.asarray(face_weights, np.float32), 0.0, 1.0)
    if not face.any():
        return np.zeros_like(face)
    core = core_weights(positions, landmarks)
    if not core.any():
        return face
    # the core only where the detection put the face (a landmark disc never reaches the ears'
    # back or the hair behind the face)
    out = np.maximum(FACE_LEVEL * face, core * (face > 0))
    return np.maximum(out, HEAD_LEVEL * head_weights(positions, landmarks)).astype(np.float32)


def feature_region(positions, landmarks):
    """The evaluation's eyes-nose-mouth vertices: within FEATURE_RADIUS eye distances of those
    landmarks (an empty mask without them)."""
    return core_weights(positions, landmarks, FEATURE_RADIUS) >= 1.0


# Make LODs' ratios when none are given (the panel's default)
DEFAULT_RATIOS = (0.5, 0.25, 0.1)


def parse_ratios(text):
    """'0.5,0.25,0.1' -> (0.5, 0.25, 0.1): each in (0, 1), in the order given."""
    try:
        ratios = tuple(float(x) for x in str(text).split(",") if x.strip())
    except ValueError:
        raise ValueError(f"LOD ratios must be numbers separated by commas, got {text!r}") from None
    if not ratios:
        raise ValueError("give at least one LOD ratio")
    bad = [r for r in ratios if not (0.0 < r < 1.0)]
    if bad:
        raise ValueError(f"LOD ratios must lie between 0 and 1 (exclusive), got {bad[0]}")
    return ratios
