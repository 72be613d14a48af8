"""The detection loop: views -> renders -> boxes -> scores -> weights (no bpy).

Based on: Henriksson 2015 (§3.2 view sampling, §3.3 detection, §3.5 scoring,
§3.6 post-processing and metrics), with these changes, each measured on the
samples in blend_samples/:
- a "hit" is a view direction with at least one box, not a box: one frontal
  view gives 3-4 near-identical boxes (cascades x passes), which stopped the
  thesis' dynamic sampling after a single direction;
- exact visibility (Embree) instead of depth maps;
- close-up refinement views around the found face;
- importance = a saturating curve of the smoothed, normalised score, so the
  rim of the face (cheeks, chin, brow) is not left under 0.25;
- confidence from agreement: how many distinct directions put boxes on the
  final region, and which share of all boxes landed there.

Data flow: Detection(settings, mesh arrays).run(renderer) is a generator that
yields Progress after every render (so a modal operator can step it and a
batch run can print it); .result holds the Result when it is exhausted.

This file is the search loop: render, detect, score, in the order of the view plan. What is
decided elsewhere: which views (core/views.py), which way is up when the file does not say
(core/up_axis.py), which boxes count and the scores they give (core/evidence.py), whether the
region is a face, its weights and metrics (core/verdict.py), the types (core/results.py).
"""
import time
import types

import numpy as np

from .detectors import Sources, detect_images
from .errors import FaceKeepError
from .evidence import Evidence
from .geometry import flat_sides, pixel_rays, robust_box, vertex_normals
from .images import has_face_detail, soften
from .results import CORE_LANDMARKS, Box, Progress, Result, View
from . import up_axis, verdict
from .verdict import agrees_little
from . import views as view_plan


def load_native():
    from .. import native_status
    native, message = native_status()
    if native is None:
        raise FaceKeepError(f"{message}; build it with scripts/build.sh for the Python that Blender runs")
    return native


# Views are rendered this many at a time, then their images searched side by side
# (core.detectors.detect_images); the images of a pair are all that is held.
VIEWS_AT_ONCE = 2
# Occluders (other scene objects) may be larger than the character (a floor), but none that
# lies a hundred character sizes away can hide any of it: their coordinates are clamped there.
OCCLUDER_REACH = 100.0


def _of_evidence(name):
    """An attribute of the current search's Evidence, read and written as the Detection's own."""
    return property(lambda self: getattr(self.evidence, name), lambda self, value: setattr(self.evidence, name, value),
                    doc=f"the current search's {name} (core.evidence.Evidence)")


def _with_detail(found, image):
    """The boxes of a head view with a face's detail between their eyes and mouth in the
    sharp image (core.images.face_detail)."""
    marks = getattr(found, "landmarks", None)
    if marks is None or not len(found.boxes):
        return found
    # (boxes without landmarks, the cascades', are BlazeFace's NaN rows: kept as they are)
    keep = np.array([has_face_detail(image, m) or not np.isfinite(m).all() for m in marks], bool)
    return types.SimpleNamespace(boxes=found.boxes[keep], cascade=found.cascade[keep], landmarks=marks[keep])


class Detection:
    """One detection run over a character.

    positions (V, 3) / triangles (T, 3): the character, world space, all objects combined.
    occ_positions / occ_triangles: every rendered surface (the character included).

    What a search under one up axis finds lives in self.evidence (core.evidence.Evidence);
    its fields read as the Detection's own attributes. A second search starts a fresh
    Evidence, and the one that loses is simply dropped.
    """

    settings = _of_evidence("settings")
    scores = _of_evidence("scores")
    boxes = _of_evidence("boxes")
    views = _of_evidence("views")
    active_passes = _of_evidence("active_passes")
    up_found = _of_evidence("up_found")
    warnings = _of_evidence("warnings")
    probe_renders = _of_evidence("probe_renders")

    def __init__(self, settings, positions, triangles, occ_positions=None, occ_triangles=None, native=None,
                 detector=None):
        self.evidence = Evidence(settings=settings.validate(), scores=np.zeros(0, np.float32))
        self.fk = native or load_native()
        self.timings = {k: 0.0 for k in ("prepare", "render", "detect", "score", "postprocess")}
        t = time.perf_counter()
        positions = np.ascontiguousarray(positions, np.float32)
        triangles = np.ascontiguousarray(triangles)
        if len(positions) == 0:
            raise FaceKeepError("the character has no vertices")
        if len(triangles) == 0:
            raise FaceKeepError("the character has no faces: nothing can be rendered or detected")
        if not np.isfinite(positions).all():
            raise FaceKeepError("the character has vertices with non-finite (NaN or infinite) coordinates")
        # stray vertices far from the model: frame, weld and measure on the rest
        on_faces = np.zeros(len(positions), bool)
        on_faces[np.asarray(triangles, np.int64).ravel().clip(0, len(positions) - 1)] = True
        lo, hi, far = robust_box(positions, on_faces)
        self.outliers = far
        self.frame_points = positions[~far & on_faces]
        self.warnings = []
        if far.any():
            worst = positions[far][np.argmax(np.abs(positions[far]).max(axis=1))]
            self.warnings.append(f"{int(far.sum())} vertices lie far outside the model (one at "
                                 f"({worst[0]:.3g}, {worst[1]:.3g}, {worst[2]:.3g})); they were ignored "
                                 "for framing and weighting")
            positions = np.clip(positions, lo, hi).astype(np.float32)
        try:
            self.mesh = self.fk.Mesh(positions, triangles)
            if occ_positions is None:
                self.occluders = self.fk.Occluders(self.mesh)
            else:
                reach = OCCLUDER_REACH * float(np.max(hi - lo) + 1e-30)
                occ = np.clip(np.asarray(occ_positions, np.float64), lo - reach, hi + reach)
                self.occluders = self.fk.Occluders(np.ascontiguousarray(occ, np.float32),
                                                   np.ascontiguousarray(occ_triangles))
            self.detector = detector or Sources(self.fk, settings)
        except ValueError as exc:
            raise FaceKeepError(str(exc)) from exc
        self.positions = positions
        self.triangles = triangles
        self._normals = None
        self._sides = None
        self._surface = None
        self._points = None
        self.scores = np.zeros(len(positions), np.float32)
        self.source_names = getattr(self.detector, "names", None) or ["detector"]
        self.warnings += getattr(self.detector, "warnings", [])
        self.renders = 0
        # AUTO up axis (core.up_axis): the images the probe and level 0 share
        self.shared = up_axis.SharedImages(self.settings.passes[0]) if self.settings.up_axis == "AUTO" else None
        self.result = None
        self.timings["prepare"] += time.perf_counter() - t

    # -- planning -------------------------------------------------------------------------

    def levels(self):
        """Lists of view directions, rendered level by level (core.views.sampling_levels)."""
        return view_plan.sampling_levels(self.fk, self.settings)

    # -- one view -------------------------------------------------------------------------

    def _record(self, direction, kind, frame):
        """A new rendered direction (its boxes counted as they are scored)."""
        record = View(direction=[float(x) for x in direction], kind=kind, frame=frame, index=len(self.views))
        self.views.append(record)
        return record

    def _process(self, renderer, jobs):
        """Render every (view record, pass name) of `jobs` (one kind of view), search the images
        (core.detectors.detect_images: two at a time) and score them in order."""
        rendered, founds = [], []
        for record, pass_name in jobs:
            t = time.perf_counter()
            taken = self.shared.take(record, pass_name, self.settings.up) if self.shared else None
            if taken is not None:
                rendered.append(taken[0])
                founds.append(taken[1])
                self.probe_renders -= 1  # (no longer an extra image: the search uses it)
                continue
            rendered.append(renderer.render(np.asarray(record.direction, np.float64), pass_name, record.frame,
                                            up=self.settings.up))
            founds.append(None)
            self.renders += 1
            if self.shared:
                self.shared.keep(record, pass_name, rendered[-1], self.settings.up)
            self.timings["render"] += time.perf_counter() - t
        t = time.perf_counter()
        kind = jobs[0][0].kind
        detector = getattr(self.detector, "closeup", self.detector) if kind == "refine" else self.detector
        missing = [i for i, found in enumerate(founds) if found is None]
        for i, found in zip(missing, detect_images(detector, [rendered[i].image for i in missing])):
            founds[i] = found
        # head views, with BlazeFace (detector.softened): framed on a head, it reads a blank head
        # (skin under a fringe) as a face, so a box counts only with a face's detail between its
        # eyes and mouth (core.images.face_detail); and a view that shows no face gets a second
        # look, softened (core.images.soften): a face painted in a few texels reads as a face to
        # it only so
        second = getattr(self.detector, "softened", None)
        heads = [i for i in missing if jobs[i][0].frame is not None] if kind == "sampling" and second else []
        for i in heads:
            founds[i] = _with_detail(founds[i], rendered[i].image)
        blank = [i for i in heads if not len(founds[i].boxes)]
        for i, found in zip(blank, detect_images(second, [soften(rendered[i].image) for i in blank])):
            founds[i] = _with_detail(found, rendered[i].image)
        self.timings["detect"] += time.perf_counter() - t
        t = time.perf_counter()
        for (record, pass_name), rv, found in zip(jobs, rendered, founds):
            self._score(record, pass_name, rv, found)
        self.timings["score"] += time.perf_counter() - t

    def _score(self, record, pass_name, rv, found):
        """One image's boxes: each box's gains on the vertices its circle sees (score_view), its
        landmarks cast onto the surface."""
        h, w = rv.image.shape[:2]
        marks = getattr(found, "landmarks", None)
        for i, (box, cascade) in enumerate(zip(found.boxes, found.cascade)):
            gain = np.zeros_like(self.scores)
            # each box on its own, so that confidence can ask where every box landed
            self.fk.score_view(self.mesh, self.occluders, rv.view, rv.projection, w, h, box[None, :4], gain)
            has_marks = marks is not None and bool(np.isfinite(marks[i]).all())
            if np.count_nonzero(gain) < 3:  # the box saw no triangle's worth: a face inside large ones
                self._surface_gains(rv, w, h, box, marks[i] if has_marks else None, gain)
            hit = np.flatnonzero(gain)
            self.boxes.append(Box(view=record.index, pass_name=pass_name, kind=record.kind, cascade=int(cascade),
                                  neighbors=float(box[4]), vertices=hit, gains=gain[hit], has_landmarks=has_marks))
            record.boxes += 1
            if has_marks:
                self._project_landmarks(rv, w, h, marks[i], self.boxes[-1])

    @property
    def normals(self):
        """Vertex normals, computed when first needed (once the landmarks give a face direction)."""
        if self._normals is None:
            self._normals = vertex_normals(self.positions, self.triangles)
        return self._normals

    @property
    def flat_sides(self):
        """The character's flat sides (core.geometry.flat_sides), computed when first needed."""
        if self._sides is None:
            self._sides = flat_sides(self.positions, self.triangles, self.mesh.weld_map)
        return self._sides

    @property
    def surface(self):
        """The character alone, to find which of its triangles a ray hits (built when first
        needed: most characters never need it)."""
        if self._surface is None:
            self._surface = self.fk.Occluders(self.positions, np.ascontiguousarray(self.triangles, np.uint32))
        return self._surface

    def _surface_gains(self, rv, w, h, box, marks, gain):
        """For a box whose circle holds fewer than three vertices (not a triangle's worth): the
        triangles under its centre and its eyes, nose and mouth score too. On a low-poly head (a
        face painted on a cube) the face lies inside triangles whose vertices are all, or all but
        one, outside the box's circle; each such triangle's vertices gain what the circle gives
        at that pixel. (Done for every box, it cost Sydney's precision 0.54 -> 0.44 and the
        UFO:AI female head's recall 0.84 -> 0.82.)"""
        x, y, bw, bh = (float(v) for v in box[:4])
        centre, r = np.array([x + bw / 2, y + bh / 2]), max(min(bw, bh) / 2, 1e-6)
        pts = [centre] + ([] if marks is None else [marks[k] for k in CORE_LANDMARKS])
        pts = np.asarray(pts, np.float64)
        g = np.clip(1.0 - np.linalg.norm(pts - centre, axis=1) / r, 0.0, 1.0)
        origins, dirs = pixel_rays(rv.view, rv.projection, w, h, pts)
        origins, dirs = origins.astype(np.float32), dirs.astype(np.float32)
        t_char, prim = self.surface.intersect(origins, dirs)
        t_all, _ = self.occluders.intersect(origins, dirs)
        # visible: nothing else rendered lies in front of the character's surface
        hit = np.isfinite(t_char) & (prim >= 0) & (g > 0)
        t_char = np.where(hit, t_char, 0.0)
        seen = hit & (t_all >= t_char - 1e-4 * np.abs(t_char) - 1e-12)
        for k in np.flatnonzero(seen):
            v = self.triangles[prim[k]]
            gain[v] = np.maximum(gain[v], np.float32(g[k]))

    def _project_landmarks(self, rv, w, h, points, box):
        """Each landmark onto the surface: the first hit of the camera ray through its pixel
        (Embree, against everything rendered, as the boxes' visibility), so a face painted on
        a low-poly head lands where it is painted, between vertices. A ray that hits nothing
        is left out."""
        origins, directions = pixel_rays(rv.view, rv.projection, w, h, np.asarray(points, np.float64))
        t, _ = self.occluders.intersect(origins.astype(np.float32), directions.astype(np.float32))
        for kind in range(len(points)):
            if np.isfinite(t[kind]):
                box.marks[kind] = origins[kind] + float(t[kind]) * directions[kind]

    # -- what the boxes say (core.evidence) and what the region is (core.verdict) ------------

    def looks_along_up(self, on_region):
        return verdict.looks_along_up(self.evidence, on_region, self.positions)

    def strength(self, filtered):
        """(whether these region weights would be reported as a face, their confidence, the
        boxes on the region)."""
        region = filtered > 0
        confidence, on_region, agree_dirs, _, _ = verdict.agreement(self.evidence, region)
        reason = verdict.no_face(self.evidence, region, confidence, agree_dirs, self.settings.min_confidence)
        return reason is None, float(confidence), on_region

    # -- post-processing -------------------------------------------------------------------

    def _region(self):
        s, fk = self.settings, self.fk
        self.scores, facing = self.evidence.current_scores(len(self.positions))
        closed = fk.close(self.mesh, self.scores, iterations=s.close_iterations)
        if facing is not None:
            # closing fills holes in the face, never behind it: on a low-poly head one ring of
            # neighbours is the whole head (a cube's back corners neighbour its front ones)
            behind = (self.normals @ facing.astype(np.float32)) <= 0
            closed = np.where(behind & (closed > self.scores), self.scores, closed).astype(np.float32)
        filtered, info = fk.filter_groups(self.mesh, closed, up=s.up, keep_distance=s.keep_distance)
        return filtered, info

    def _refine_directions(self, region):
        """Close-up directions around where the face looks (from the landmarks), else around
        the mean direction of the views that boxed the region."""
        up = np.asarray(self.settings.up, float)
        on_region = [b for b in self.evidence.accepted_boxes() if b.vertices.size and region[b.vertices].any()]
        acc = self.evidence.face_direction(on_region)
        if acc is None:
            acc = np.sum([self.views[b.view].direction for b in on_region], axis=0) if on_region else np.zeros(3)
        if np.linalg.norm(acc) < 1e-6:
            return []
        return view_plan.closeup_directions(acc / np.linalg.norm(acc), up, self.settings.refine_views)

    def _finish(self, filtered, info):
        t = time.perf_counter()
        status, weights, region, metrics, message = verdict.judge(
            self.evidence, self.fk, self.mesh, self.positions, filtered, info, renders=self.renders,
            source_names=self.source_names, outliers=int(self.outliers.sum()), triangles=self.triangles,
            sides=lambda: self.flat_sides)
        self.timings["postprocess"] += time.perf_counter() - t
        return Result(status, weights, self.scores.copy(), region, metrics,
                      {k: round(v, 4) for k, v in self.timings.items()}, message)

    def _confidence(self, region):
        return verdict.agreement(self.evidence, region)[0]

    # -- the loop --------------------------------------------------------------------------

    def _timed_region(self):
        t = time.perf_counter()
        out = self._region()
        self.timings["postprocess"] += time.perf_counter() - t
        return out

    def _views(self, renderer, dirs, kind, frame, label, progress):
        """Render, detect and score `dirs`, two directions at a time (their images are searched
        side by side); progress = [done, total], advanced in place."""
        passes = self.active_passes
        dirs = list(dirs)
        for i in range(0, len(dirs), VIEWS_AT_ONCE):
            records = [self._record(d, kind, frame) for d in dirs[i:i + VIEWS_AT_ONCE]]
            self._process(renderer, [(r, p) for r in records for p in passes])
            progress[0] += len(passes) * len(records)
            yield Progress(progress[0], progress[1], f"{label} {len(self.views)}: {len(self.boxes)} boxes")

    @property
    def surface_points(self):
        """Points spread over the character's surface by area (core.views.surface_points), to
        frame on: a low-poly head's eight vertices say little of where its face is."""
        if self._points is None:
            self._points = view_plan.surface_points(self.positions, self.triangles)
        return self._points

    def _below_top(self, region):
        """Whether the face found so far lies below the top of the model (a model that is a
        head: its top is the crown, and head views of it would cut the face off and count as
        directions that did not see it)."""
        up = np.asarray(self.settings.up, np.float64)
        _, top_level = view_plan.head_level(self.frame_points, up, self.settings.head_fraction)
        return bool(region.any()) and float(np.median(self.positions[region] @ up)) < top_level

    def _head_views(self, renderer, progress, refine_renders=None):
        """The head views: the top head_fraction of the model (its surface, not only its
        vertices) framed from a ring of directions around the up axis. refine_renders: the
        renders still to come after them (None: the planned levels are, too)."""
        s = self.settings
        h, top_level = view_plan.head_level(self.surface_points, np.asarray(s.up, np.float64), s.head_fraction)
        dirs = view_plan.head_directions(self.fk, s.up)
        more = len(dirs) * len(self.active_passes)
        progress[1] = progress[1] + more if refine_renders is None else progress[0] + more + refine_renders
        yield from self._views(renderer, dirs, "sampling", self.surface_points[h >= top_level], "head view", progress)

    def _more_passes(self, renderer, progress, records=None):
        """The first pass agreed too little: every later pass, over the views rendered so far
        (or these records of them), and in every view from now on."""
        extra = tuple(p for p in self.settings.passes if p not in self.active_passes)
        self.active_passes = tuple(self.settings.passes)
        records = list(self.views if records is None else records) if extra else []
        progress[1] += len(records) * len(extra)
        while records:
            # views of one kind at a time (the close-ups search with their own detector)
            chunk = [records.pop(0)]
            while records and len(chunk) < VIEWS_AT_ONCE and records[0].kind == chunk[0].kind:
                chunk.append(records.pop(0))
            self._process(renderer, [(r, p) for r in chunk for p in extra])
            progress[0] += len(extra) * len(chunk)
            yield Progress(progress[0], progress[1], f"{extra[0]} pass {len(self.boxes)} boxes")

    def level_zero(self, renderer, progress):
        """Sampling level 0 under the current axis (AUTO's first look: core.up_axis)."""
        yield from self._views(renderer, self.levels()[0], "sampling", None, "view (level 0)", progress)

    def _probe_up(self, renderer):
        """The six-view probe (core.up_axis.probe), taking the level-0 views that showed the
        same instead of rendering them again and keeping its own images for the search under
        the axis found. Returns (axis name or None, renders)."""
        detector = getattr(self.detector, "landmark_detector", self.detector)
        if detector is None:
            return None, 0
        found = up_axis.probe(renderer, detector, self.detector, self.occluders, self.shared.first_pass,
                              lambda d, cam_up: self.shared.seen(self.views, self.boxes, d, cam_up))
        self.shared.probe = found.images
        self.timings["render"] += found.render_seconds
        self.timings["detect"] += found.detect_seconds
        return found.axis, found.renders

    def probe_axis(self, renderer):
        """The probe's axis (or None), its images counted as the axis question's."""
        axis, probe = self._probe_up(renderer)
        self.renders += probe
        self.probe_renders += probe
        self.shared.probed = True
        self.shared.level0 = {}
        return axis

    def run(self, renderer):
        # WHEN_NEEDED: the first pass alone until it agrees too little (core.settings)
        first_passes = tuple(self.settings.passes if self.settings.more_passes == "ALWAYS"
                             else self.settings.passes[:1])
        self.active_passes = first_passes
        per_view = len(self.active_passes)
        refine_renders = (self.settings.refine_views if self.settings.refine else 0) * per_view
        total = sum(len(d) for d in self.levels()) * per_view + refine_renders
        progress = [0, total]
        if self.shared is not None:
            filtered, info = yield from up_axis.search(self, renderer, progress, self.shared, first_passes)
        else:
            filtered, info = yield from self.sample(renderer, progress, 0)
        self.result = self._finish(filtered, info)
        yield Progress(progress[1], progress[1], self.result.message)

    def sample(self, renderer, progress, done):
        """The views under the current up axis (sampling levels from `done`, head views, more
        passes, close-ups); returns the face region's (filtered, info)."""
        s = self.settings
        levels = self.levels()
        per_view = len(self.active_passes)
        refine_renders = (s.refine_views if s.refine else 0) * per_view
        head_viewed = False
        for number, directions in enumerate(levels):
            if number >= done:
                yield from self._views(renderer, directions, "sampling", None, f"view (level {number})", progress)
            if s.sampling == "DYNAMIC" and self.evidence.hit_views() >= s.hit_threshold:
                break
            if number == 0 and s.head_closeups and s.sampling == "DYNAMIC" and \
                    not self._below_top(self._timed_region()[0] > 0):
                # level 0 saw too little: before the geosphere's finer levels, the head, framed
                # from around it (a face painted on a block head is 8 texels; a small one is
                # 20-50 px of a full-body frame)
                yield from self._head_views(renderer, progress)
                head_viewed = True
                if self.evidence.hit_views() >= s.hit_threshold:
                    break
                if not self.boxes:
                    # no box at all, around the model and around its head up close: the other
                    # passes of the head views (a face the texture hides), and without a box in
                    # those either, no face; the finer levels show the head smaller still.
                    # (A lying character's face looks along the up axis: the AUTO probe's
                    # views look there.)
                    heads = [v for v in self.views if v.frame is not None]
                    extra = len(s.passes) - len(self.active_passes)
                    yield from self._more_passes(renderer, progress, heads)
                    if not self.boxes:
                        break
                    # (the finer levels come in every pass now)
                    progress[1] += sum(len(d) for d in levels[number + 1:]) * extra
        if self.shared:
            self.shared.probe = []  # (level 0 has taken what it could)
        # the face region from the sampling views; close-ups (if any) then re-estimate the total
        filtered, info = self._timed_region()
        region = filtered > 0
        if s.head_closeups and not head_viewed and not self._below_top(region) and \
                agrees_little(self._confidence(region), s.min_confidence):
            # little agreement: the face may be too small in full-body frames (Sydney: 20-50 px
            # at 512²); frame the top of the model, where a head is, from around it
            yield from self._head_views(renderer, progress, refine_renders)
            filtered, info = self._timed_region()
        if len(self.active_passes) < len(s.passes) and \
                agrees_little(self._confidence(filtered > 0), s.min_confidence):
            # still little agreement: the texture may hide the face (dark or blue skin, paint)
            yield from self._more_passes(renderer, progress)
            filtered, info = self._timed_region()
        if s.refine and filtered.any():
            per_view = len(self.active_passes)
            region = filtered > 0
            dirs = self._refine_directions(region)
            progress[1] = progress[0] + len(dirs) * per_view
            yield from self._views(renderer, dirs, "refine", self.positions[region], "close-up", progress)
            filtered, info = self._timed_region()
        return filtered, info
