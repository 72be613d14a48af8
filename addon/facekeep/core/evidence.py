"""What one search for the face finds under one up axis, and what its boxes say (no bpy):
which boxes count (landmark agreement), where the face looks, the scores they put on the
vertices.

Detection.run may search twice (a first up axis, then the probe's or the file's own, when the
first found no face or a doubtful one) and keeps the search with the better face: each search
builds its own Evidence, and the one that loses is dropped as a whole, so nothing of it can
leak into the other's report.
"""
import dataclasses

import numpy as np

from .results import CORE_LANDMARKS, EYES_AND_MOUTH


@dataclasses.dataclass
class Evidence:
    settings: object                # core.settings.Settings the search ran under (its up axis)
    scores: np.ndarray              # (V,) the accepted boxes' gains on the vertices
    boxes: list = dataclasses.field(default_factory=list)   # core.results.Box per detector box
    views: list = dataclasses.field(default_factory=list)   # core.results.View per rendered direction
    active_passes: tuple = ()       # the render passes in use (more are added when the first agree little)
    up_found: bool = False          # AUTO found this up axis (else Z was assumed)
    up_from_shape: bool = False     # AUTO took this axis from the model's shape alone (core.up_axis.body_ends)
    warnings: list = dataclasses.field(default_factory=list)
    probe_renders: int = 0          # images that went into finding the up axis, not into this face

    def fresh(self, **changes):
        """A new search's Evidence: no views, boxes or scores; the same settings, passes, axis
        flag, probe count and (a copy of) the warnings, unless `changes` say otherwise."""
        return dataclasses.replace(self, **dict(dict(boxes=[], views=[], scores=np.zeros_like(self.scores),
                                                     warnings=list(self.warnings)), **changes))

    @staticmethod
    def landmark_centre(box):
        """Mean 3D position of a box's projected eyes, nose tip and mouth (those that hit the
        surface), and its eye distance (0 when an eye is missing); None without any."""
        found = [box.marks[k] for k in CORE_LANDMARKS if k in box.marks]
        if not found:
            return None
        eyes = [box.marks.get(k) for k in CORE_LANDMARKS[:2]]
        d = float(np.linalg.norm(eyes[0] - eyes[1])) if all(e is not None for e in eyes) else 0.0
        return np.mean(found, axis=0), d

    def accepted_boxes(self):
        """The boxes that score. A box with landmarks counts only when its eyes, nose and mouth
        land where those of the best-supported box do, within the face's eye distance (the
        median over the boxes that see both eyes): BlazeFace fires on the back of a head, whose
        'eyes' then land on the back of the head. Boxes without landmarks (the cascades) all
        count, as in the thesis."""
        centres = {i: self.landmark_centre(b) for i, b in enumerate(self.boxes) if b.has_landmarks}
        reject = {i for i, c in centres.items() if c is None}
        centres = {i: c for i, c in centres.items() if c is not None}
        eye_distances = [d for _, d in centres.values() if d > 0]
        if centres and eye_distances:
            scale = float(np.median(eye_distances))
            keys = list(centres)
            points = np.array([centres[i][0] for i in keys])
            # a box's support: the scores of the boxes whose centres lie within the scale of its own
            near = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2) < scale
            support = np.where(near, np.array([self.boxes[i].neighbors for i in keys]), 0.0).sum(axis=1)
            best = points[int(np.argmax(support))]
            reject |= {i for i, far in zip(keys, np.linalg.norm(points - best, axis=1) >= scale) if far}
        elif centres:  # no box saw both eyes: no scale to agree on, no face from the CNN
            reject |= set(centres)
        return [b for i, b in enumerate(self.boxes) if i not in reject]

    def face_direction(self, boxes):
        """Where the face looks: the score-weighted mean normal of the eyes-mouth triangles of
        the boxes that see both eyes and the mouth, each turned toward its camera; None
        without such a box (the cascades give no landmarks)."""
        acc = np.zeros(3)
        for b in boxes:
            k = [b.marks.get(i) for i in EYES_AND_MOUTH]
            if any(p is None for p in k):
                continue
            re, le, mo = k
            n = np.cross(le - re, mo - re)
            if np.linalg.norm(n) == 0:
                continue
            n /= np.linalg.norm(n)
            view = np.asarray(self.views[b.view].direction, np.float64)
            acc += b.neighbors * (n if n @ view >= 0 else -n)
        norm = np.linalg.norm(acc)
        return acc / norm if norm > 0 else None

    def current_scores(self, vertex_count):
        """(scores, face direction or None): the accepted boxes' gains; once the landmarks say
        where the face looks, each box counts with the cosine between its view and that
        direction (none from behind): a profile view's box spans ear and cheek, not the face."""
        boxes = self.accepted_boxes()
        facing = self.face_direction(boxes)
        scores = np.zeros(vertex_count, np.float32)
        for b in boxes:
            weight = 1.0
            if facing is not None:
                weight = max(0.0, float(np.asarray(self.views[b.view].direction) @ facing))
            scores[b.vertices] += np.float32(weight) * b.gains
        return scores, facing

    def hit_views(self, kind="sampling"):
        return sum(1 for v in self.views if v.kind == kind and v.boxes > 0)
