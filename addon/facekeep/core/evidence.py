"""What one search for the face finds under one up axis (no bpy).

Detection.run may search twice (a first up axis, then the probe's or the file's own, when the
first found no face or a doubtful one) and keeps the search with the better face: each search
builds its own Evidence, and the one that loses is dropped as a whole, so nothing of it can
leak into the other's report.
"""
import dataclasses

import numpy as np


@dataclasses.dataclass
class Evidence:
    settings: object                # core.settings.Settings the search ran under (its up axis)
    scores: np.ndarray              # (V,) the accepted boxes' gains on the vertices
    boxes: list = dataclasses.field(default_factory=list)   # per box: dict(view, pass, kind, cascade, ...)
    views: list = dataclasses.field(default_factory=list)   # per rendered direction: dict(direction, kind, ...)
    active_passes: tuple = ()       # the render passes in use (more are added when the first agree little)
    up_found: bool = False          # AUTO found this up axis (else Z was assumed)
    warnings: list = dataclasses.field(default_factory=list)
    probe_renders: int = 0          # images that went into finding the up axis, not into this face

    def fresh(self, **changes):
        """A new search's Evidence: no views, boxes or scores; the same settings, passes, axis
        flag, probe count and (a copy of) the warnings, unless `changes` say otherwise."""
        return dataclasses.replace(self, **dict(dict(boxes=[], views=[], scores=np.zeros_like(self.scores),
                                                     warnings=list(self.warnings)), **changes))
