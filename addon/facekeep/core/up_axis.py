"""Which way is up, for a character whose file does not say (AUTO; no bpy): the whole
decision is in this file.

The evidence is the faces themselves: a face's up runs from its mouth to between its eyes, and
the axis most faces' ups point along, weighted by their scores, is the character's up
(vote_axis). The probe renders the character along the six axis directions and searches each
image at four quarter turns, so that a face lying on its side or upside down in the image is
still found (probe). The decision (search):

1. level 0 of the sampling is rendered with Z assumed; when its boxes vote Z, that is the axis
   and nothing more is rendered for it (most files are Z-up);
2. otherwise the probe decides (Z when it finds no face), and a level 0 rendered under a wrong
   axis is forgotten;
3. the search under that axis runs; when it finds no face, one that agrees little, or one that
   looks along the up axis (doubt), the other evidence gets its turn (the probe, when step 1
   spared it, else the file's own Z) and the search with the better face is the report's;
4. when no other evidence had an axis to give (the probe saw no face either), the shape does:
   a character lies along its longest extent, so both of its ends are searched as the top,
   head views first (body_ends), and the better face is the report's.

The images the probe and level 0 share (SharedImages) are rendered once.
"""
import dataclasses
import time
import typing

import numpy as np

from .detectors import detect_images
from .geometry import face_up, nearest_axis, on_axis, pixel_rays, same_camera
from .results import EYES_AND_MOUTH
from .verdict import agrees_little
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


class SharedImages:
    """The images AUTO renders once and uses twice.

    level0: until the probe has run, the full first-pass sampling views along a coordinate
    axis, {view index: (RenderedView, camera up)}; the probe renders the same six directions
    and takes these instead of rendering them again (seen).
    probe: the probe's own images, [(direction, camera up, RenderedView, boxes of the upright
    turn or None)]; the search under the axis it found takes those it would render (take: +-Z
    under +Y)."""

    def __init__(self, first_pass):
        self.first_pass = first_pass   # the pass every view renders
        self.level0 = {}
        self.probe = []
        self.probed = False            # the six-view probe has run

    def keep(self, record, pass_name, rv, cam_up):
        """A view just rendered: kept for the probe when it is one the probe would render."""
        if not self.probed and pass_name == self.first_pass and record.frame is None and \
                record.kind == "sampling" and on_axis(record.direction):
            self.level0[record.index] = (rv, tuple(cam_up))

    def seen(self, views, boxes, direction, cam_up):
        """(RenderedView, faces of its upright boxes) of a level-0 view from this direction with
        this camera up (the probe's `seen`), or None."""
        for index, (rv, up) in self.level0.items():
            if same_camera(views[index].direction, up, direction, cam_up):
                return rv, box_faces(b for b in boxes if b.view == index and b.pass_name == self.first_pass)
        return None

    def take(self, record, pass_name, cam_up):
        """(RenderedView, boxes or None) of the probe's image of this view, taken out of probe,
        or None: a full sampling view in the first pass, from the same direction with the same
        camera up (the one the search's axis gives)."""
        if record.frame is not None or record.kind != "sampling" or pass_name != self.first_pass:
            return None
        for i, (d, up, rv, found) in enumerate(self.probe):
            if same_camera(record.direction, cam_up, d, up):
                del self.probe[i]
                return rv, found
        return None


class Searcher(typing.Protocol):
    """What search needs of a detection run (core.pipeline.Detection)."""
    evidence: object     # core.evidence.Evidence of the current search (search replaces it)
    renders: int         # images rendered so far
    frame_points: object  # (N, 3) the points the views frame (body_ends measures them)

    def level_zero(self, renderer, progress):
        """Generator: renders and scores sampling level 0 under evidence.settings."""

    def sample(self, renderer, progress, done):
        """Generator: the search under evidence.settings' axis, from sampling level `done`;
        returns the face region's (filtered, info)."""

    def probe_axis(self, renderer):
        """Runs the probe (counting its images): the axis its faces vote for, or None."""

    def strength(self, filtered):
        """(whether the region is a face, its confidence, the boxes on it)."""

    def looks_along_up(self, on_region):
        """Whether the face of these boxes looks along the search's up axis."""


def level_zero_axis(evidence):
    """The axis level 0's boxes vote for (vote_axis), or None."""
    return vote_axis(box_faces(evidence.boxes))


def first_axis(run, renderer, progress):
    """Steps 1 and 2: level 0 under Z, the probe when its boxes do not vote Z. Sets the axis in
    run.evidence; returns the number of sampling levels already done under it (generator)."""
    ev = run.evidence
    done = 0
    ev.settings = dataclasses.replace(ev.settings, up_axis="Z")
    if ev.settings.sampling == "DYNAMIC":
        yield from run.level_zero(renderer, progress)
        done = 1
        if level_zero_axis(run.evidence) == "Z":
            run.evidence.up_found = True
            return done
    axis = run.probe_axis(renderer)
    run.evidence.up_found = axis is not None
    if axis is None:
        axis = "Z"
        run.evidence.warnings.append("the up axis could not be found (no face with landmarks in the probe "
                                     "views); Z was assumed")
    if axis != "Z" and done:
        # every image so far went into finding the axis
        run.evidence = run.evidence.fresh(probe_renders=run.renders)
        done = 0
    run.evidence.settings = dataclasses.replace(run.evidence.settings, up_axis=axis)
    return done


def body_ends(points, searched):
    """The up axes a character's head may lie along when no face has told: both ends of its
    longest extent, unless that is the searched axis' line (an upright body's longest extent
    is its height). The probe's six full-body views show a face painted in a few texels too
    small to be seen; the head views under the right end frame the head."""
    extent = points.max(axis=0) - points.min(axis=0)
    name = "XYZ"[int(np.argmax(extent))]
    return [] if name == searched.lstrip("-") else [name, "-" + name]


def _search_ends(run, renderer, progress, total, first_passes, first_result, found, confidence, reason):
    """Step 4 (generator): the searches under body_ends, each from its head views (sampling
    level 0 under a turned axis shows what level 0 showed, from the same directions); found and
    confidence: the first search's. Returns the (filtered, info) kept, its Evidence in
    run.evidence."""
    first = run.evidence
    searched = first.settings.up_axis
    best = None
    ends = body_ends(run.frame_points, searched)
    before = run.renders
    for axis in ends:
        run.evidence = first.fresh(settings=dataclasses.replace(first.settings, up_axis=axis), up_found=False,
                                   up_from_shape=True, active_passes=first_passes)
        progress[:] = [0, total]
        start = run.renders
        filtered, info = yield from run.sample(renderer, progress, 1)
        found2, confidence2, _ = run.strength(filtered)
        # (a face found at either end is flagged for review: core.verdict.judge)
        if found2 and (best is None or confidence2 > best[3]) and (not found or confidence2 > confidence):
            best = (run.evidence, filtered, info, confidence2, axis, run.renders - start)
    if best is not None:
        evidence, filtered, info, confidence2, axis, own = best
        run.evidence = evidence
        evidence.probe_renders = run.renders - own  # every other image went into finding the axis
        evidence.warnings.append(f"{reason} under the up axis {searched}, nor an axis in the probe views; "
                                 f"under {axis}, an end of the model's longest extent, one at {confidence2:.2f}")
        return filtered, info
    run.evidence = first
    if ends:
        first.probe_renders += run.renders - before
        first.warnings.append(f"{reason} under the up axis {searched}; the ends of the model's longest extent "
                              f"({' and '.join(ends)}) were searched too and found {'less' if found else 'none'}")
    return first_result


def doubt(run, found, confidence, on_region):
    """Why the face a search found under its axis does not confirm that axis (the warning's
    start), or None: no face, one that agrees little (the measure that asks for head views and
    more passes), or one that looks along the up axis (a face looks across its body's up: lying
    UFO:AI heads found under Z at 0.53-0.71, looking at the sky)."""
    if not found:
        return "no face"
    if agrees_little(confidence, run.evidence.settings.min_confidence):
        return f"a face that agrees little ({confidence:.2f})"
    if run.looks_along_up(on_region):
        return f"a face ({confidence:.2f}) looking along the up axis"
    return None


def search(run, renderer, progress, shared, first_passes):
    """The AUTO up axis and the search under it (steps 1-3 above), as a generator of the
    searches' progress; returns the kept search's (filtered, info), its Evidence left in
    run.evidence (the other one dropped)."""
    total = progress[1]
    done = yield from first_axis(run, renderer, progress)
    if done == 0:
        progress[0] = 0
    filtered, info = yield from run.sample(renderer, progress, done)
    found, confidence, on_region = run.strength(filtered)
    reason = doubt(run, found, confidence, on_region)
    if reason is None:
        return filtered, info
    # The axis is confirmed only by a face found under it. Without one, the other evidence gets
    # its turn: the probe, when level 0's vote for Z had spared it (a lying sergei: two stray
    # boxes voted Z, the probe says Y and his face is found under it; lying UFO:AI heads: a
    # false face at 0.34-0.48 under Z, theirs at 0.9-1.0 under Y), or else the file's own Z
    # (the merman: the probe said X, under Z his face is found).
    first = run.evidence
    searched = first.settings.up_axis
    found_up = False
    if not shared.probed:
        axis = run.probe_axis(renderer)
        found_up = axis is not None
    else:
        axis = "Z"
    if axis is None or axis == searched:
        return (yield from _search_ends(run, renderer, progress, total, first_passes, (filtered, info), found,
                                        confidence, reason))
    first_result, before = (filtered, info), run.renders
    run.evidence = first.fresh(settings=dataclasses.replace(first.settings, up_axis=axis),
                               up_found=found_up, active_passes=first_passes)
    shared.level0 = {}
    progress[:] = [0, total]
    filtered, info = yield from run.sample(renderer, progress, 0)
    found2, confidence2, _ = run.strength(filtered)
    source = " (the probe's)" if found_up else ""
    if found2 and (not found or confidence2 > confidence):
        run.evidence.probe_renders = before  # the first search went into finding the axis
        run.evidence.warnings.append(f"{reason} under the up axis {searched}; under {axis}{source} "
                                     f"one at {confidence2:.2f}")
        return filtered, info
    # the first search is the report's; the second went into the axis question
    run.evidence = first
    first.probe_renders += run.renders - before
    first.warnings.append(f"{reason} under the up axis {searched}; {axis}{source} was searched "
                          f"too and found {'less' if found2 else 'none'}")
    return first_result
