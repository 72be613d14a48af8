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
from .results import landmark_positions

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
    found = landmark_positions(landmarks)
    pts = {k: found[k] for k in CORE_LANDMARKS if k in found}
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
    found = landmark_positions(landmarks)
    pts = [found[k] for k in CORE_LANDMARKS if k in found]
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


# -- when a level may replace the one before ----------------------------------------------
#
# A level's error, seen on a screen: a character of size S (world units: its bounding box's
# largest side) that fills a share c of a screen H pixels high shows an error of e world units
# as e / S x c x H pixels. Below the coverage c = S / (e H) the error is under one pixel. The
# error that decides is the face's largest (what people notice first: the group's vertices with
# weight >= 0.5) and the body's mean (its outline as a whole); the level may replace the one
# before below the smaller of the two coverages. The errors are the distances of the original's
# vertices to the level's surface (the simplifier's measure_distances).

SCREEN_HEIGHT = 1080  # pixels: the screen the coverages are stated for


def level_errors(distances, face):
    """(the face's largest distance, the body's mean, the body's largest, vertices without a
    distance) over `distances` (V,) with `face` (V,) bool; the face's is 0 without a face."""
    d = np.asarray(distances, np.float64)
    known = np.isfinite(d)
    face = np.asarray(face, bool) & known
    body = ~np.asarray(face, bool) & known
    return (float(d[face].max()) if face.any() else 0.0, float(d[body].mean()) if body.any() else 0.0,
            float(d[body].max()) if body.any() else 0.0, int((~known).sum()))


def screen_coverage(face_max, body_mean, size, screen_height=SCREEN_HEIGHT):
    """The share of the screen height below which a level with these errors shows neither a
    face error nor a mean body error of a pixel or more (1.0: anywhere)."""
    worst = max(face_max, body_mean)
    if not worst > 0 or not size > 0:
        return 1.0
    return float(min(1.0, size / (worst * screen_height)))


def chain(coverages):
    """The coverages of a chain, level by level never above the one before (a coarser level
    cannot take over before a finer one has)."""
    out, last = [], 1.0
    for c in coverages:
        last = min(last, float(c))
        out.append(last)
    return out
