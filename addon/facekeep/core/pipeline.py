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
"""
import dataclasses
import time

import numpy as np

from .detectors import Sources, detect_images
from .errors import FaceKeepError
from .evidence import Evidence
from .geometry import (on_axis, pixel_rays, robust_box, same_camera, smoothstep,
                       vertex_normals)
from .results import CORE_LANDMARKS, Box, Metrics, Progress, Result, View
from . import up_axis, verdict
from . import views as view_plan


def load_native():
    from .. import native_status
    native, message = native_status()
    if native is None:
        raise FaceKeepError(f"{message}; build it with scripts/build.sh for the Python that Blender runs")
    return native


# Head close-ups run when the sampling views agree less than this multiple of min_confidence:
# of the issue-4 samples only Sydney (0.10) and Mr. Fixit (0.17) were below 0.5, every other
# one was at least 0.63.
HEAD_CLOSEUP_FACTOR = 2.0
# Views are rendered this many at a time, then their images searched side by side
# (core.detectors.detect_images); the images of a pair are all that is held.
VIEWS_AT_ONCE = 2
# Occluders (other scene objects) may be larger than the character (a floor), but none that
# lies a hundred character sizes away can hide any of it: their coordinates are clamped there.
OCCLUDER_REACH = 100.0


def shape_weights(fk, mesh, filtered, positions, settings):
    """Filtered scores -> importance in [0, 1] that covers the whole face.

    The radial scores peak at box centres, so d / d_max leaves the rim of the face
    low. Scores above `saturation` x max count as fully important; around that core
    importance falls off linearly along the surface over `grow` x the region's
    size (geodesic, so the same on coarse and dense meshes), then `smooth_iterations`
    of one-ring smoothing and a smoothstep soften the edge.
    """
    region = filtered > 0
    if not region.any():
        return np.zeros(len(filtered), np.float32)
    core = np.clip(fk.importance_weights(filtered) / np.float32(settings.saturation), 0.0, 1.0)
    pts = positions[region]
    size = float(np.linalg.norm(pts.max(0) - pts.min(0)))
    w = core
    if settings.grow > 0 and size > 0:
        w = fk.geodesic_dilate(mesh, core, radius=settings.grow * size)
    if settings.smooth_iterations:
        w = fk.smooth(mesh, w, iterations=settings.smooth_iterations)
    return smoothstep(np.asarray(w, np.float32)).astype(np.float32)


def _of_evidence(name):
    """An attribute of the current search's Evidence, read and written as the Detection's own."""
    return property(lambda self: getattr(self.evidence, name), lambda self, value: setattr(self.evidence, name, value),
                    doc=f"the current search's {name} (core.evidence.Evidence)")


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
        self._surface = None
        self.scores = np.zeros(len(positions), np.float32)
        self.source_names = getattr(self.detector, "names", None) or ["detector"]
        self.warnings += getattr(self.detector, "warnings", [])
        self.renders = 0
        self.probed = False       # AUTO: the six-view probe has run
        # AUTO up axis, until the probe has run: full views along a coordinate axis in the first
        # pass, {view index: (RenderedView, camera up)}; the probe renders the same six directions
        # and takes these instead of rendering them again
        self.auto_up = self.settings.up_axis == "AUTO"
        self.axis_views = {}
        # the probe's own images, [(direction, camera up, RenderedView, boxes of the upright turn
        # or None)]: the search under the axis it found takes those it would render (+-Z under +Y)
        self.probe_views = []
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
            taken = self._take_probe_view(record, pass_name)
            if taken is not None:
                rendered.append(taken[0])
                founds.append(taken[1])
                self.probe_renders -= 1  # (no longer an extra image: the search uses it)
                continue
            rendered.append(renderer.render(np.asarray(record.direction, np.float64), pass_name, record.frame,
                                            up=self.settings.up))
            founds.append(None)
            self.renders += 1
            if self.auto_up and not self.probed and pass_name == self.settings.passes[0] and \
                    record.frame is None and record.kind == "sampling" and on_axis(record.direction):
                self.axis_views[record.index] = (rendered[-1], tuple(self.settings.up))
            self.timings["render"] += time.perf_counter() - t
        t = time.perf_counter()
        kind = jobs[0][0].kind
        detector = getattr(self.detector, "closeup", self.detector) if kind == "refine" else self.detector
        missing = [i for i, found in enumerate(founds) if found is None]
        for i, found in zip(missing, detect_images(detector, [rendered[i].image for i in missing])):
            founds[i] = found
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
            if not gain.any():  # the box saw no vertex: a face inside large triangles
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
    def surface(self):
        """The character alone, to find which of its triangles a ray hits (built when first
        needed: most characters never need it)."""
        if self._surface is None:
            self._surface = self.fk.Occluders(self.positions, np.ascontiguousarray(self.triangles, np.uint32))
        return self._surface

    def _surface_gains(self, rv, w, h, box, marks, gain):
        """For a box whose circle holds no vertex: the triangles under its centre and its eyes,
        nose and mouth score instead. On a low-poly head (a face painted on a cube) the face
        lies inside triangles whose vertices are all outside the box's circle; each such
        triangle's vertices gain what the circle gives at that pixel. (Done for every box, it
        cost Sydney's precision 0.54 -> 0.44 and the UFO:AI female head's recall 0.84 -> 0.82.)"""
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

    def accepted_boxes(self):
        return self.evidence.accepted_boxes()

    def face_direction(self, boxes):
        return self.evidence.face_direction(boxes)

    def current_scores(self):
        return self.evidence.current_scores(len(self.positions))

    def hit_views(self, kind="sampling"):
        return self.evidence.hit_views(kind)

    def _agreement(self, region):
        return verdict.agreement(self.evidence, region)

    def _landmarks_3d(self, on_region):
        return verdict.landmarks_3d(self.evidence, on_region, self.positions)

    def _mirrored(self, weights, landmarks):
        return verdict.mirrored(self.fk, self.mesh, weights, landmarks, self.settings.mirror)

    def _no_face(self, region, confidence, agree_dirs):
        return verdict.no_face(self.evidence, region, confidence, agree_dirs, self.settings.min_confidence)

    def _looks_along_up(self, on_region):
        return verdict.looks_along_up(self.evidence, on_region, self.positions)

    # -- post-processing -------------------------------------------------------------------

    def _region(self):
        s, fk = self.settings, self.fk
        self.scores, facing = self.current_scores()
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
        on_region = [b for b in self.accepted_boxes() if b.vertices.size and region[b.vertices].any()]
        acc = self.face_direction(on_region)
        if acc is None:
            acc = np.sum([self.views[b.view].direction for b in on_region], axis=0) if on_region else np.zeros(3)
        if np.linalg.norm(acc) < 1e-6:
            return []
        return view_plan.closeup_directions(acc / np.linalg.norm(acc), up, self.settings.refine_views)

    def _finish(self, filtered, info):
        s, fk = self.settings, self.fk
        t = time.perf_counter()
        region = filtered > 0
        confidence, on_region, agree_dirs, share, seen = self._agreement(region)
        landmarks = self._landmarks_3d(on_region)
        weights = self._mirrored(shape_weights(fk, self.mesh, filtered, self.positions, s), landmarks["landmarks"])
        agree_all = len({b.view for b in on_region})
        sources_agreeing = sorted({b.cascade for b in on_region})
        passes_agreeing = sorted({b.pass_name for b in on_region})

        metrics = Metrics(
            confidence=round(float(confidence), 4),
            views=len(self.views),
            sampling_views=sum(1 for v in self.views if v.kind == "sampling"),
            refine_views=sum(1 for v in self.views if v.kind == "refine"),
            renders=self.renders,
            boxes=len(self.boxes),
            hit_views=self.hit_views(),
            agreeing_views=agree_all,
            agreeing_sampling_views=agree_dirs,
            boxes_on_face=len(on_region),
            box_share_on_face=round(float(share), 4),
            facing_views=seen[0] if seen else 0,
            facing_views_agreeing=seen[1] if seen else 0,
            sources_agreeing=[self.source_names[c] if c < len(self.source_names) else str(c)
                              for c in sources_agreeing],
            passes_agreeing=passes_agreeing,
            biased_max_score=round(float(info.biased_max_score), 4),
            group_count=int(info.group_count),
            kept_groups=[int(g) for g in info.kept_groups],
            face_vertices=int(region.sum()),
            important_vertices=int((weights >= 0.5).sum()),
            vertices=int(len(weights)),
            outlier_vertices=int(self.outliers.sum()),
            warnings=list(self.warnings),
            up_axis=self.settings.up_axis,
            up_axis_detected=self.up_found,
            probe_renders=self.probe_renders,
            **landmarks
        )
        status = "ok"
        message = (f"face found: {metrics.face_vertices} vertices, confidence {confidence:.2f}, "
                   f"{len(self.boxes)} boxes in {metrics.views} views")
        reason = self._no_face(region, confidence, agree_dirs)
        if reason is not None:
            status, message = "no_face", reason
        if status == "no_face":
            weights = np.zeros_like(weights)
            if self.up_found:
                # the axis came from landmarks of boxes that, all together, are not a face
                # (Mr. Fixit's goggles): nothing confirms it
                metrics.up_axis_detected = False
                self.warnings.append(f"no face, so the up axis {self.settings.up_axis} that the detector's "
                                     "landmarks suggested is not confirmed")
                metrics.warnings = list(self.warnings)
        if self.warnings:
            message += "; warning: " + "; ".join(self.warnings)
        self.timings["postprocess"] += time.perf_counter() - t
        return Result(status, weights, self.scores.copy(), region, metrics,
                      {k: round(v, 4) for k, v in self.timings.items()}, message)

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

    def _more_passes(self, renderer, progress):
        """The first pass agreed too little: every later pass, over the views rendered so far,
        and in every view from now on."""
        extra = tuple(p for p in self.settings.passes if p not in self.active_passes)
        self.active_passes = tuple(self.settings.passes)
        progress[1] += len(self.views) * len(extra)
        records = list(self.views)
        while records:
            # views of one kind at a time (the close-ups search with their own detector)
            chunk = [records.pop(0)]
            while records and len(chunk) < VIEWS_AT_ONCE and records[0].kind == chunk[0].kind:
                chunk.append(records.pop(0))
            self._process(renderer, [(r, p) for r in chunk for p in extra])
            progress[0] += len(extra) * len(chunk)
            yield Progress(progress[0], progress[1], f"{extra[0]} pass {len(self.boxes)} boxes")

    def _probe_up(self, renderer):
        """AUTO up axis: the six-view probe (core.up_axis.probe), taking the level-0 views that
        showed the same (axis_views) instead of rendering them again, and keeping its own images
        for the search under the axis found (probe_views). Returns (axis name or None, renders)."""
        detector = getattr(self.detector, "landmark_detector", self.detector)
        if detector is None:
            return None, 0
        pass_name = self.settings.passes[0]  # the pass every view renders

        def seen(direction, cam_up):
            hit = self._axis_view(direction, cam_up)
            if hit is None:
                return None
            index, rv = hit
            return rv, up_axis.box_faces(b for b in self.boxes if b.view == index and b.pass_name == pass_name)
        found = up_axis.probe(renderer, detector, self.detector, self.occluders, pass_name, seen)
        self.probe_views = found.images
        self.timings["render"] += found.render_seconds
        self.timings["detect"] += found.detect_seconds
        return found.axis, found.renders

    def _take_probe_view(self, record, pass_name):
        """(RenderedView, boxes or None) of the probe's image of this view, taken out of
        probe_views, or None: a full sampling view in the first pass, from the same direction
        with the same camera up (the one this search's axis gives)."""
        if record.frame is not None or record.kind != "sampling" or pass_name != self.settings.passes[0]:
            return None
        for i, (d, cam_up, rv, found) in enumerate(self.probe_views):
            if same_camera(record.direction, self.settings.up, d, cam_up):
                del self.probe_views[i]
                return rv, found
        return None

    def _axis_view(self, direction, cam_up):
        """(view index, RenderedView) of a full sampling view in the first pass from this
        direction with this camera up, or None."""
        for index, (rv, up) in self.axis_views.items():
            if same_camera(self.views[index].direction, up, direction, cam_up):
                return index, rv
        return None

    def _axis_from_boxes(self):
        """The axis the boxes so far vote for (core.up_axis.vote_axis), or None."""
        return up_axis.vote_axis(up_axis.box_faces(self.boxes))

    def _forget_views(self):
        """Drop what the views so far found (rendered with a wrong up axis): every image so far
        went into finding the axis."""
        self.evidence = self.evidence.fresh(probe_renders=self.renders)
        self.axis_views = {}

    def _choose_up(self, renderer, progress):
        """AUTO up axis. Level 0 of the sampling with Z assumed comes first: when its boxes
        vote Z (_axis_from_boxes), nothing more is rendered (most files are Z-up). Otherwise the
        six-view probe decides, and a level 0 rendered under a wrong axis is forgotten. Returns
        the number of sampling levels already done."""
        done = 0
        self.settings = dataclasses.replace(self.settings, up_axis="Z")
        if self.settings.sampling == "DYNAMIC":
            yield from self._views(renderer, self.levels()[0], "sampling", None, "view (level 0)", progress)
            done = 1
            if self._axis_from_boxes() == "Z":
                self.up_found = True
                return done
        axis = self._run_probe(renderer)
        self.up_found = axis is not None
        if axis is None:
            axis = "Z"
            self.warnings.append("the up axis could not be found (no face with landmarks in the probe "
                                 "views); Z was assumed")
        if axis != "Z" and done:
            self._forget_views()
            done = 0
        self.settings = dataclasses.replace(self.settings, up_axis=axis)
        return done

    def _run_probe(self, renderer):
        """The probe's axis (or None), its images counted."""
        axis, probe = self._probe_up(renderer)
        self.renders += probe
        self.probe_renders += probe
        self.probed = True
        self.axis_views = {}
        return axis

    def run(self, renderer):
        # WHEN_NEEDED: the first pass alone until it agrees too little (core.settings)
        first_passes = tuple(self.settings.passes if self.settings.more_passes == "ALWAYS"
                             else self.settings.passes[:1])
        self.active_passes = first_passes
        levels = self.levels()
        per_view = len(self.active_passes)
        refine_renders = (self.settings.refine_views if self.settings.refine else 0) * per_view
        total = sum(len(d) for d in levels) * per_view + refine_renders
        progress = [0, total]
        done = 0
        auto = self.settings.up_axis == "AUTO"
        if auto:
            done = yield from self._choose_up(renderer, progress)
            if done == 0:
                progress[0] = 0
        filtered, info = yield from self._search(renderer, progress, done)
        found, confidence, on_region = self._strength(filtered)
        doubt = None
        if auto:
            if not found:
                doubt = "no face"
            elif confidence < HEAD_CLOSEUP_FACTOR * self.settings.min_confidence:
                doubt = f"a face that agrees little ({confidence:.2f})"
            elif self._looks_along_up(on_region):
                doubt = f"a face ({confidence:.2f}) looking along the up axis"
        if doubt:
            # the axis is confirmed only by a face found under it. With none, or one that
            # agrees little (the measure that asks for head views and more passes), the other
            # evidence gets its turn: the probe, when level 0's vote for Z had spared it (a
            # lying sergei: two stray boxes voted Z, the probe says Y and his face is found
            # under it; lying UFO:AI heads: a false face at 0.34-0.48 under Z, theirs at
            # 0.9-1.0 under Y), or else the file's own Z (the merman: the probe said X, under Z
            # his face is found). Also when the face found looks along the up axis (a face looks
            # across its body's up: lying UFO:AI heads found under Z at 0.53-0.71, looking at the
            # sky). The search with the better face is the report's.
            searched = self.settings.up_axis
            found_up = False
            if not self.probed:
                axis = self._run_probe(renderer)
                found_up = axis is not None
            else:
                axis = "Z"
            if axis is not None and axis != searched:
                first, first_result, before = self.evidence, (filtered, info), self.renders
                self.evidence = first.fresh(settings=dataclasses.replace(first.settings, up_axis=axis),
                                            up_found=found_up, active_passes=first_passes)
                self.axis_views = {}
                progress[:] = [0, total]
                filtered, info = yield from self._search(renderer, progress, 0)
                found2, confidence2, _ = self._strength(filtered)
                source = " (the probe's)" if found_up else ""
                if found2 and (not found or confidence2 > confidence):
                    self.probe_renders = before  # the first search went into finding the axis
                    self.warnings.append(f"{doubt} under the up axis {searched}; under {axis}{source} "
                                         f"one at {confidence2:.2f}")
                else:  # the first search is the report's; the second went into the axis question
                    self.evidence = first
                    filtered, info = first_result
                    self.probe_renders += self.renders - before
                    self.warnings.append(f"{doubt} under the up axis {searched}; {axis}{source} was searched "
                                         f"too and found {'less' if found2 else 'none'}")
        self.result = self._finish(filtered, info)
        yield Progress(progress[1], progress[1], self.result.message)

    def _strength(self, filtered):
        """(whether these region weights would be reported as a face, their confidence, the
        boxes on the region)."""
        region = filtered > 0
        confidence, on_region, agree_dirs, _, _ = self._agreement(region)
        return self._no_face(region, confidence, agree_dirs) is None, float(confidence), on_region

    def _search(self, renderer, progress, done):
        """The views under the current up axis (sampling levels from `done`, head views, more
        passes, close-ups); returns the face region's (filtered, info)."""
        s = self.settings
        levels = self.levels()
        per_view = len(self.active_passes)
        refine_renders = (s.refine_views if s.refine else 0) * per_view
        for number, directions in enumerate(levels):
            if number >= done:
                yield from self._views(renderer, directions, "sampling", None, f"view (level {number})", progress)
            if s.sampling == "DYNAMIC" and self.hit_views() >= s.hit_threshold:
                break
        self.probe_views = []  # (level 0 has taken what it could)
        # the face region from the sampling views; close-ups (if any) then re-estimate the total
        filtered, info = self._timed_region()
        up = np.asarray(s.up, np.float64)
        h, top_level = view_plan.head_level(self.frame_points, up, s.head_fraction)
        region = filtered > 0
        # the face found so far lies below the top of the model (a model that is a head: its
        # top is the crown, and views of it would cut the face off and count as directions
        # that did not see it)
        below_top = bool(region.any()) and float(np.median(self.positions[region] @ up)) < top_level
        if s.head_closeups and not below_top and \
                self._agreement(region)[0] < HEAD_CLOSEUP_FACTOR * s.min_confidence:
            # little agreement: the face may be too small in full-body frames (Sydney: 20-50 px
            # at 512²); frame the top of the model, where a head is, from around it
            top = self.frame_points[h >= top_level]
            dirs = view_plan.head_directions(self.fk, s.up)
            progress[1] = progress[0] + len(dirs) * per_view + refine_renders
            yield from self._views(renderer, dirs, "sampling", top, "head view", progress)
            filtered, info = self._timed_region()
        if len(self.active_passes) < len(s.passes) and \
                self._agreement(filtered > 0)[0] < HEAD_CLOSEUP_FACTOR * s.min_confidence:
            # still little agreement: the texture may hide the face (dark or blue skin, paint)
            yield from self._more_passes(renderer, progress)
            per_view = len(self.active_passes)
            filtered, info = self._timed_region()
        if s.refine and filtered.any():
            region = filtered > 0
            dirs = self._refine_directions(region)
            progress[1] = progress[0] + len(dirs) * per_view
            yield from self._views(renderer, dirs, "refine", self.positions[region], "close-up", progress)
            filtered, info = self._timed_region()
        return filtered, info
