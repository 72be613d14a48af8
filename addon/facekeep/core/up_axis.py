"""Which way is up, for a character whose file does not say (AUTO; no bpy).

The evidence is the faces themselves: a face's up runs from its mouth to between its eyes, and
the axis most faces' ups point along, weighted by their scores, is the character's up
(vote_axis). The probe renders the character along the six axis directions and searches each
image at four quarter turns, so that a face lying on its side or upside down in the image is
still found (probe). When the probe runs, and what a search does with its answer, is the
search loop's (core/pipeline.py: level 0 under Z first; the probe when its boxes do not vote
Z; the other axis searched too when the first finds no face or a doubtful one).
"""
import dataclasses
import time

import numpy as np

from .detectors import detect_images
from .geometry import face_up, nearest_axis, pixel_rays
from .results import EYES_AND_MOUTH
from .views import probe_cameras


def vote_axis(faces):
    """The up axis that faces vote for, or None: each (score, mouth -> between the eyes) votes
    its score for the axis nearest to its direction. A vote, not the best face: a face-like
    emblem painted sideways on a back (OpenArena's sarge) gave the best box and said X, then -X
    from the next direction, while the helmet's front and most of the score said Z; seen from
    above, a lying kyonshi's painted face scored 0.80 both upright and upside down."""
    votes = {}
    for score, up in faces:
        if np.linalg.norm(up) > 0:
            axis = nearest_axis(up)
            votes[axis] = votes.get(axis, 0.0) + float(score)
    return max(votes, key=votes.get) if votes else None


def box_faces(boxes):
    """(score, face_up) of each box whose eyes and mouth landed on the surface: vote_axis's
    input."""
    faces = []
    for b in boxes:
        k = [b.marks.get(i) for i in EYES_AND_MOUTH]
        if all(p is not None for p in k):
            faces.append((b.neighbors, face_up(*k)))
    return faces


def _sources(detector):
    """Which sources a detector runs (core.detectors.Sources: their indices), to tell whether
    two detectors find the same boxes."""
    parts = getattr(detector, "parts", None)
    return [first for first, _ in parts] if parts is not None else detector


@dataclasses.dataclass
class ProbeResult:
    axis: object             # the axis the faces voted for (core.settings.UP_AXES name), or None
    renders: int             # images rendered for it
    images: list             # [(direction, camera up, RenderedView, upright boxes or None)]: its own images,
                             # for the search under the axis found to take instead of rendering them
    render_seconds: float
    detect_seconds: float


def probe(renderer, detector, sampling_detector, occluders, pass_name, seen):
    """The six-view probe: each camera of views.probe_cameras() renders (or takes what
    seen(direction, camera up) returns: (RenderedView, faces) of a view already rendered, whose
    boxes are the upright turn's), each image is searched at four quarter turns with
    `detector`'s landmarks, every face's eyes and mouth are cast onto the surface through
    `occluders`, and the faces vote. The upright turn's boxes are kept with an image only when
    `detector` is the sampling views' own (then they are what those views would find)."""
    faces, renders, shots, images = [], 0, [], []
    same_detector = _sources(detector) == _sources(sampling_detector)
    t = time.perf_counter()
    for d, cam_up in probe_cameras():
        known = seen(d, cam_up)
        if known is None:
            shots.append((d, cam_up, renderer.render(d, pass_name, None, up=cam_up), [], range(4)))
            renders += 1
        else:  # a sampling view showed this already: its image, and its boxes as the first turn
            shots.append((d, cam_up, known[0], known[1], range(1, 4)))
    render_seconds = time.perf_counter() - t
    t = time.perf_counter()
    turned = iter(detect_images(detector, (np.ascontiguousarray(np.rot90(rv.image, k))
                                           for _, _, rv, _, turns in shots for k in turns)))
    for d, cam_up, rv, known, turns in shots:
        faces += known
        h, w = rv.image.shape[:2]
        for k in turns:
            found = next(turned)
            if k == 0:  # (rendered here)
                images.append((d, cam_up, rv, found if same_detector else None))
            marks = getattr(found, "landmarks", None)
            if marks is None:
                continue
            for box, pts in zip(found.boxes, marks):
                if not np.isfinite(pts).all():
                    continue
                pts = pts[list(EYES_AND_MOUTH)].astype(np.float64)  # back to this image's pixels
                for _ in range(k):
                    pts = np.stack([w - pts[:, 1], pts[:, 0]], axis=1)
                origins, dirs = pixel_rays(rv.view, rv.projection, w, h, pts)
                hit, _ = occluders.intersect(origins.astype(np.float32), dirs.astype(np.float32))
                if not np.isfinite(hit).all():
                    continue
                p3 = origins + hit[:, None] * dirs
                faces.append((float(box[4]), face_up(p3[0], p3[1], p3[2])))
    return ProbeResult(vote_axis(faces), renders, images, render_seconds, time.perf_counter() - t)
