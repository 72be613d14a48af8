"""facekeep.core without Blender: settings, the detection loop with a fake renderer and
an oracle detector, the weight shaping, batch arguments and the report's measures."""
import dataclasses
import json
import math
import types

import numpy as np
import pytest

from conftest import look_at, ortho, project
from test_pipeline import character

from facekeep.core import batch, report, up_axis
from facekeep.core.verdict import mirrored, shape_weights
from facekeep.core.errors import FaceKeepError
from facekeep.core.images import encode_png, read_bmp, ssim
from facekeep.core.pipeline import Detection
from facekeep.core.results import Box, RenderedView, View
from facekeep.core.settings import Settings


class FakeRenderer:
    """Orthographic views of the synthetic character; remembers what it was asked for."""

    def __init__(self, positions, size=128):
        self.positions, self.size, self.calls, self.rendered = positions, size, [], []
        self.centre = (positions.min(0) + positions.max(0)) / 2
        self.radius = float(np.linalg.norm(positions.max(0) - positions.min(0))) / 2

    def render(self, direction, pass_name, frame=None, up=None):
        self.calls.append((tuple(np.round(direction, 3)), pass_name, frame is not None))
        pts = self.positions if frame is None else frame
        c = (pts.min(0) + pts.max(0)) / 2
        half = float(np.abs(pts - c).max()) * 1.2 + 1e-6
        if up is None or abs(np.dot(direction, up)) > 0.99:  # as the Blender renderer: the run's up
            up = (0, 0, 1) if abs(direction[2]) < 0.99 else (0, 1, 0)
        view = look_at(c + direction * 3 * self.radius, c, up)
        # the image says which render it is (in every pixel, so a turned copy says it too): the
        # run may render several views before it searches their images
        index = len(self.calls) - 1
        image = np.zeros((self.size, self.size, 3), np.uint8)
        image[..., 0], image[..., 1] = index % 256, index // 256
        rv = RenderedView(image, view, ortho(half, 0.01, 10 * self.radius))
        self.rendered.append(rv)
        return rv

    def index_of(self, image):
        """Which render this image (or a turned copy of it) is."""
        return int(image[0, 0, 0]) + 256 * int(image[0, 0, 1])

    def view_of(self, image):
        return self.rendered[self.index_of(image)]


def found(boxes):
    """What the native FaceDetector.detect returns, for these boxes (all from cascade 0)."""
    b = np.array(boxes, np.float32).reshape(-1, 5)
    return types.SimpleNamespace(boxes=b, cascade=np.zeros(len(b), np.int32), angle=np.zeros(len(b), np.float32))


class OracleDetector:
    """Boxes the projected face when it looks at the camera; optionally one false box."""

    def __init__(self, positions, is_face, false_box=False):
        self.positions, self.is_face, self.false_box, self.renderer = positions, is_face, false_box, None

    def detect(self, image):
        rv = self.renderer.view_of(image)
        h, w = image.shape[:2]
        boxes = []
        cam_dir = np.linalg.inv(rv.view)[:3, 2]
        if cam_dir @ np.array([0, -1.0, 0]) > 0.6:
            px = project(self.positions[self.is_face], rv.view, rv.projection, w, h)
            (x0, y0), (x1, y1) = px.min(0), px.max(0)
            boxes.append((x0, y0, x1 - x0, y1 - y0, 5))
        if self.false_box:
            boxes.append((w * 0.45, h * 0.8, 10, 10, 3))
        return found(boxes)


def run(settings, detector_kwargs=None, transform=None, stray=None):
    """transform(positions) -> positions: the same character moved or scaled; stray: one more
    unconnected vertex at that point."""
    pos, tris, is_head, is_face = character()
    if transform:
        pos = transform(pos.astype(np.float64)).astype(np.float32)
    if stray is not None:
        pos = np.vstack([pos, np.asarray(stray, np.float32)[None]])
        is_head, is_face = np.append(is_head, False), np.append(is_face, False)
    oracle = OracleDetector(pos, is_face, **(detector_kwargs or {}))
    det = Detection(settings, pos, tris, detector=oracle)
    renderer = FakeRenderer(det.frame_points)  # as the Blender job frames
    oracle.renderer = renderer
    progress = list(det.run(renderer))
    return det, renderer, progress, is_head, is_face


def test_dynamic_sampling_stops_after_enough_hit_directions(fk):
    det, renderer, progress, is_head, is_face = run(Settings(passes=("shading",), refine=False, max_level=3))
    r = det.result
    assert r.status == "ok"
    # level 0 (4 views) has one frontal hit; the head views (8 around the up axis, before level
    # 1) add the frontal ones; level 1 is never reached
    assert r.metrics.sampling_views == 4 + 8
    assert r.metrics.hit_views >= 3
    assert progress[-1].done == progress[-1].total
    # the face weighted, nothing off the head, and the back of the head below the region: its
    # vertices lie exactly behind the face's in the views along an axis, and were seen through
    # the face's vertices before visibility aimed inside their triangles (0.88 then)
    assert r.weights[is_face].mean() > 0.45 and r.weights[~is_head].max() == 0
    assert r.weights[is_head & ~is_face].max() < 0.5
    assert r.metrics.confidence == 1.0


def test_a_borderline_face_is_marked_for_review():
    """A face found below LITTLE_AGREEMENT_FACTOR x min_confidence (where the false faces of the
    held-out characters lay) carries a reason to review it; above, none."""
    from facekeep.core import verdict
    assert verdict.review_reason(0.3, 0.25).startswith("review: confidence 0.30 is below 0.50")
    assert verdict.review_reason(0.5, 0.25) == "" and verdict.review_reason(0.9, 0.25) == ""
    assert verdict.review_reason(0.1, 0.05) == ""  # (the bar follows the setting)


def test_refinement_renders_close_ups_of_the_face(fk):
    for more, passes in (("ALWAYS", 2), ("WHEN_NEEDED", 1)):  # the first pass found the face
        det, renderer, _, _, is_face = run(Settings(passes=("shading", "realistic"), refine=True, refine_views=3,
                                                    more_passes=more))
        close_ups = renderer.calls[-3 * passes:]
        assert all(c[2] for c in close_ups), more  # (framed on the face)
        assert [v.kind for v in det.views].count("refine") == 3, more  # three directions
        assert len({c[1] for c in renderer.calls}) == passes, more
        assert det.result.metrics.refine_views == 3


def test_head_views_only_where_the_face_found_lies_at_the_top(fk):
    """Little agreement after the sampling (one direction sees the face): a full-body character
    gets the head views (its face lies in the top fifth); a character that is a head does not
    (its face lies below its top, the crown: views of that cut the face off and count as
    directions that did not see it; measured on held-out UFO:AI heads, 34 renders -> 18)."""
    pos, tris, is_head, is_face = character()
    settings = Settings(passes=("shading",), refine=False, max_level=0, up_axis="Z")
    out = {}
    for name, keep in (("body", np.ones(len(pos), bool)), ("head", is_head)):
        index = np.cumsum(keep) - 1
        t = tris[keep[tris].all(axis=1)]
        p, face = pos[keep], is_face[keep]
        oracle = OracleDetector(p, face)
        det = Detection(settings, p, index[t].astype(np.int32), detector=oracle)
        renderer = FakeRenderer(det.frame_points)
        oracle.renderer = renderer
        list(det.run(renderer))
        out[name] = (det, [c for c in renderer.calls if c[2]])  # views with a frame: the head views
    (body, body_framed), (head, head_framed) = out["body"], out["head"]
    assert body.result.status == "ok" and len(body_framed) == 8
    assert head_framed == [] and head.renders == 4  # (one direction alone: no face either way)


def test_a_face_seen_only_softened_is_found_in_the_head_views(fk, monkeypatch):
    """A face BlazeFace scores as one only in a softened image (a face painted in a few texels):
    a head view without a box takes a second look at its softened image, through the
    detector's `softened` part; full-body views do not, nor does a detector without one."""
    import facekeep.core.pipeline as pipeline_module

    def tag(image):  # the softened copy: the render's number kept, marked in blue
        out = image.copy()
        out[..., 2] = 1
        return out
    monkeypatch.setattr(pipeline_module, "soften", tag)

    class SoftOracle(OracleDetector):
        def __init__(self, positions, is_face):
            super().__init__(positions, is_face)
            self.looks = []

        def detect(self, image):
            softened = bool(image[0, 0, 2] == 1)
            self.looks.append((self.renderer.index_of(image), softened))
            return super().detect(image) if softened else found([])

    out = {}
    for with_second in (True, False):
        pos, tris, is_head, is_face = character()
        oracle = SoftOracle(pos, is_face)
        if with_second:
            oracle.softened = oracle
        det = Detection(Settings(passes=("shading",), refine=False, up_axis="Z", max_level=1), pos, tris,
                        detector=oracle)
        renderer = FakeRenderer(det.frame_points)
        oracle.renderer = renderer
        list(det.run(renderer))
        out[with_second] = (det, renderer, oracle)
    det, renderer, oracle = out[True]
    framed = {i for i, c in enumerate(renderer.calls) if c[2]}
    second = [i for i, soft in oracle.looks if soft]
    assert framed and set(second) == framed  # every head view looked at twice, nothing else
    assert det.result.status == "ok" and det.result.metrics.hit_views >= 3
    det, renderer, oracle = out[False]
    assert det.result.status == "no_face" and not any(soft for _, soft in oracle.looks)


class PassOracle(OracleDetector):
    """Finds the face only in one pass (as BlazeFace misses a blue-skinned face in the
    textured pass but finds it in the grey one)."""

    def __init__(self, positions, is_face, pass_name):
        super().__init__(positions, is_face)
        self.pass_name = pass_name

    def detect(self, image):
        if self.renderer.calls[self.renderer.index_of(image)][1] != self.pass_name:
            return found([])
        return super().detect(image)


def test_the_second_pass_is_rendered_only_when_the_first_finds_too_little(fk):
    pos, tris, is_head, is_face = character()
    out = {}
    for finder in ("realistic", "shading"):
        oracle = PassOracle(pos, is_face, finder)
        det = Detection(Settings(passes=("realistic", "shading"), refine=True, refine_views=3, up_axis="Z"),
                        pos, tris, detector=oracle)
        renderer = FakeRenderer(det.frame_points)
        oracle.renderer = renderer
        progress = list(det.run(renderer))
        out[finder] = (det, renderer, progress)
    det, renderer, progress = out["realistic"]
    assert det.result.status == "ok" and {c[1] for c in renderer.calls} == {"realistic"}
    det, renderer, progress = out["shading"]
    assert det.result.status == "ok", det.result.message
    # the first pass saw no box at all around the model (level 0) and its head (the head views):
    # the head views were rendered in the second pass first, then every later view in both,
    # the close-ups too; level 0's four full views stay in the first pass only
    first = [(c[0], c[2]) for c in renderer.calls if c[1] == "realistic"]
    second = [(c[0], c[2]) for c in renderer.calls if c[1] == "shading"]
    level0 = first[:4]
    assert not any(framed for _, framed in level0) and second[0][1]  # (a head view)
    assert sorted(first[4:]) == sorted(second) and det.result.metrics.refine_views == 3
    assert det.result.metrics.passes_agreeing == ["shading"]
    assert progress[-1].done == progress[-1].total == det.renders
    assert det.result.weights[is_face].mean() > 0.5


def test_false_boxes_lower_the_confidence(fk):
    det, *_ = run(Settings(passes=("shading",), refine=False), dict(false_box=True))
    m = det.result.metrics
    assert m.boxes_on_face < m.boxes
    assert 0 < m.confidence < 1


def test_no_boxes_is_no_face(fk):
    pos, tris, *_ = character()
    class Blind:
        def detect(self, image):
            return found([])
    for passes in (("shading",), ("realistic", "shading")):
        det = Detection(Settings(passes=passes, refine=False, max_level=2, up_axis="Z"), pos, tris, detector=Blind())
        renderer = FakeRenderer(pos)
        list(det.run(renderer))
        assert det.result.status == "no_face" and not det.result.weights.any()
        # level 0 (4 views), then 8 views framing the top of the model, in every pass: nothing
        # anywhere, so no finer level (they show the head smaller still)
        assert det.result.metrics.sampling_views == 12
        assert sum(1 for c in renderer.calls if c[2]) == 8 * len(passes)
        assert det.renders == 4 + 8 * len(passes)


def test_bad_meshes_and_settings_are_facekeep_errors(fk):
    pos, tris, *_ = character()
    with pytest.raises(FaceKeepError, match="no faces"):
        Detection(Settings(), pos, np.zeros((0, 3), np.int32))
    bad = pos.copy()
    bad[3, 1] = np.nan
    with pytest.raises(FaceKeepError, match="non-finite"):
        Detection(Settings(), bad, tris)
    with pytest.raises(FaceKeepError, match="not found"):
        Detection(Settings(cascades=("nope.xml",)), pos, tris)
    for kwargs in (dict(engine="POVRAY"), dict(passes=()), dict(passes=("xray",)), dict(resolution=8),
                   dict(up_axis="W"), dict(saturation=0), dict(group_name=" ")):
        with pytest.raises(FaceKeepError):
            Settings(**kwargs).validate()


def test_shape_weights_lift_the_rim(fk):
    pos, tris, is_head, is_face = character()
    mesh = fk.Mesh(pos, tris)
    filtered = np.where(is_face, 1.0 - np.abs(pos[:, 0]) / 0.15, 0).astype(np.float32)  # a radial-ish score
    plain = fk.importance_weights(filtered)
    shaped = shape_weights(fk, mesh, filtered, pos, Settings())
    assert (shaped[is_face] >= 0.25).mean() > (plain[is_face] >= 0.25).mean()
    assert shaped[~is_head].max() == 0
    assert not shape_weights(fk, mesh, np.zeros(len(pos), np.float32), pos, Settings()).any()


def test_settings_round_trip():
    s = Settings(passes=("realistic",), max_level=1)
    assert Settings.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    with pytest.raises(FaceKeepError, match="unknown settings"):
        Settings.from_dict({"colour": "red"})


@pytest.mark.parametrize("argv, message", [
    ([], "give a command"),
    (["detect", "--output-dir", "x"], "required"),
    (["detect", "a.blend"], "--output-dir"),
    (["detect", "a.txt", "--output-dir", "x"], "unsupported input"),
    (["detect", "a.blend", "--output-dir", "x", "--passes", "xray"], "passes"),
    (["detect", "a.blend", "--output-dir", "x", "--shard", "3/3"], "shard"),
    (["detect", "a.blend", "--output-dir", "x", "--jobs", "0"], "jobs"),
    (["detect", "a.blend", "--output-dir", "x", "--decimate", "2"], "decimate"),
    (["detect", "a.blend", "--output-dir", "x", "--export", "pdf"], "exports"),
    (["detect", "a.blend", "--output-dir", "x", "--resolution", "8"], "resolution"),
    (["evaluate", "makehuman", "--output-dir", "x", "--ratios", "0.5,2"], "ratios"),
    (["detect", "a.blend", "--output-dir", "x", "--export", "glb", "--lod-files"], "--lod-files needs --lods"),
])
def test_usage_errors(argv, message):
    with pytest.raises(batch.UsageError, match=message):
        batch.parse(argv)


def test_one_file_per_level_is_planned_as_such():
    args = batch.parse(["detect", "a/x.blend", "--output-dir", "out", "--export", "weights,glb,fbx,obj",
                        "--lods", "0.5,0.1", "--lod-files"])
    paths = [p.rsplit("/", 1)[1] for p in batch.output_paths("out", "x", args.export, batch.level_files(args))]
    assert paths == ["x.blend", "x.weights", "x_LOD0.glb", "x_LOD1.glb", "x_LOD2.glb", "x_LOD0.fbx", "x_LOD1.fbx",
                     "x_LOD2.fbx", "x.obj", "x.report.json"]
    assert batch.job_of(args, batch.settings_from(args)).output_options()["lod_files"] is True
    chained = batch.parse(["detect", "a/x.blend", "--output-dir", "out", "--export", "glb", "--lods", "0.5"])
    assert batch.level_files(chained) == 0


def test_detect_arguments_and_names():
    args = batch.parse(["detect", "a/x.blend", "b/x.blend", "c/y.obj", "--output-dir", "out", "--passes",
                        "shading", "--shard", "1/2", "--export", "weights,glb", "--no-refine"])
    assert args.shard == (1, 2) and args.export == ("weights", "glb")
    s = batch.settings_from(args)
    assert s.passes == ("shading",) and not s.refine
    names = batch.output_names(args.inputs)
    assert names[2] == "y" and names[0] != names[1] and all(n.startswith("x_") for n in names[:2])
    # workers get the settings as JSON: the round trip is exact
    assert type(s).from_dict(json.loads(json.dumps(s.to_dict()))) == s


def test_report_measures(tmp_path, face_image):
    assert ssim(face_image, face_image) == pytest.approx(1.0)
    noisy = np.clip(face_image.astype(int) + np.random.default_rng(1).integers(-40, 40, face_image.shape), 0, 255)
    assert ssim(face_image, noisy.astype(np.uint8)) < 0.9
    png = tmp_path / "x.png"
    png.write_bytes(encode_png(face_image[:20, :30]))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pos = np.array([[0, 0, 0], [0, -0.1, 0], [5, 5, 5]], np.float32)
    nor = np.array([[0, -1, 0], [0, -1, 0], [0, 1, 0]], np.float32)
    q = report.detection_quality(pos, nor, np.array([1.0, 0.0, 1.0]), {"min": [-1, -1, -1], "max": [1, 1, 1]})
    assert q.precision == 0.5 and q.recall == 0.5
    svg = report.svg_plot([("a", "#000", "", [(0.1, 1e-3), (0.5, 1e-4)])], "t")
    assert svg.startswith("<svg") and "<path" in svg


def test_read_bmp_rejects_other_files(tmp_path):
    p = tmp_path / "x.bmp"
    p.write_bytes(b"not a bitmap at all, not even close......................")
    with pytest.raises(FaceKeepError, match="not a BMP"):
        read_bmp(p)


FAST = dict(passes=("shading",), refine=False)


@pytest.mark.parametrize("transform", [lambda p: p + np.array([1000.0, -1000.0, 1000.0]),  # 1 km away
                                       lambda p: p * 1000.0,                              # millimetres
                                       lambda p: p * 1e6 + 5e6],                          # micrometres, off centre
                         ids=["1km", "mm", "um"])
def test_units_and_distance_from_the_origin_change_nothing(fk, transform):
    # the old singularity test of the view inverse grew with the camera's translation: 1 km
    # from the origin was "view is singular". Equality is not expected here: rings of this
    # symmetric synthetic head lie on box circles and grazing rays, and float rounding moves
    # them in or out (tests/blender/test_units.py compares the real sample).
    base_det = run(Settings(**FAST))
    base, is_face = base_det[0].result, base_det[4]
    moved = run(Settings(**FAST), transform=transform)[0].result
    assert moved.status == base.status == "ok"
    assert moved.metrics.boxes == base.metrics.boxes

    def on_face(w):
        return float(w[is_face].sum() / w.sum())
    assert on_face(moved.weights) > 0.5 and on_face(base.weights) > 0.5
    assert (moved.weights[is_face] >= 0.5).mean() > 0.5 * (base.weights[is_face] >= 0.5).mean()


def test_a_stray_vertex_far_away_gives_a_warning_not_a_failure(fk):
    base = run(Settings(**FAST))[0].result
    det = run(Settings(**FAST), stray=(1e20, 0.0, 0.0))[0]
    r = det.result
    assert r.status == "ok" and r.metrics.outlier_vertices == 1
    assert "far outside the model" in r.message and r.metrics.warnings
    assert np.array_equal(r.region[:-1], base.region) and r.weights[-1] == 0


def test_every_setting_has_one_option_and_defaults_agree():
    from facekeep.core import settings as st
    args = batch.parse(["detect", "a.blend", "--output-dir", "o"])
    assert batch.settings_from(args) == Settings()
    for f in st.fields():
        assert hasattr(args, f.name) == (f.metadata["cli"] is not False), f.name
    # a non-default value of every kind reaches Settings through its option
    args = batch.parse(["detect", "a.blend", "--output-dir", "o", "--up", "y", "--saturation", "0.5",
                        "--no-head-closeups", "--passes", "shading,occlusion", "--close-iterations", "2"])
    s = batch.settings_from(args)
    assert (s.up_axis, s.saturation, s.head_closeups, s.passes, s.close_iterations) == \
        ("Y", 0.5, False, ("shading", "occlusion"), 2)
    with pytest.raises(batch.UsageError, match=r"saturation must be in \(0.0, 1.0\]"):
        batch.parse(["detect", "a.blend", "--output-dir", "o", "--saturation", "0"])


class LandmarkOracle:
    """BlazeFace as a test would have it: the face box with its six landmarks from the front and
    at +-45 degrees, and a false 'face' on the back of the head seen from behind (as BlazeFace
    fires on real renders of the victim), whose landmarks land on the back of the head."""

    HEAD = np.array([0, 0, 1.8])

    def __init__(self, rotation=np.eye(3), field=0.6):
        r = 0.15
        self.field = field  # cosine to the face direction within which the face is found
        c = self.HEAD
        self.rotation = rotation  # the character was turned by it (its points are turned here)
        # eyes, nose tip, mouth, ears on the front (-Y) of the head sphere; their mirror at the back
        self.front = np.array([c + r * np.array(v) / np.linalg.norm(v) for v in
                               [(-0.35, -1, 0.25), (0.35, -1, 0.25), (0, -1, 0), (0, -1, -0.35), (-1, -0.1, 0.1),
                                (1, -0.1, 0.1)]])
        self.back = self.front * np.array([1, -1, 1]) + np.array([0, 0, 0])
        self.front, self.back = self.front @ rotation.T, self.back @ rotation.T
        self.renderer = None

    def detect(self, image):
        rv = self.renderer.view_of(image)
        h, w = image.shape[:2]
        cam_dir = np.linalg.inv(rv.view)[:3, 2]
        boxes, marks = [], []
        for pts, facing in ((self.front, np.array([0, -1.0, 0])), (self.back, np.array([0, 1.0, 0]))):
            if cam_dir @ (self.rotation @ facing) > self.field:
                px = project(pts, rv.view, rv.projection, w, h)
                (x0, y0), (x1, y1) = px.min(0), px.max(0)
                boxes.append((x0, y0, x1 - x0, y1 - y0, 0.9))
                marks.append(px)
        b = np.array(boxes, np.float32).reshape(-1, 5)
        return types.SimpleNamespace(boxes=b, cascade=np.zeros(len(b), np.int32),
                                     landmarks=np.array(marks, np.float32).reshape(-1, 6, 2))


def landmark_run(oracle, **settings):
    """The test character detected with a landmark oracle (shading pass only, no close-ups,
    two sampling levels in full, other settings as given); returns the Detection."""
    pos, tris, _, _ = character()
    det = Detection(Settings(passes=("shading",), refine=False, max_level=2, hit_threshold=50, **settings), pos,
                    tris, detector=oracle)
    renderer = FakeRenderer(det.frame_points)
    oracle.renderer = renderer
    list(det.run(renderer))
    return det


def test_landmarks_reject_the_back_of_the_head_and_find_the_face(fk):
    _, _, is_head, is_face = character()
    oracle = LandmarkOracle()
    det = landmark_run(oracle)
    r = det.result
    views = [det.views[b.view].direction for b in det.boxes]
    behind = [i for i, d in enumerate(views) if np.asarray(d) @ np.array([0, 1.0, 0]) > 0.6]
    assert behind, "the oracle gave boxes from behind"
    accepted = {id(b) for b in det.evidence.accepted_boxes()}
    assert not any(id(det.boxes[i]) in accepted for i in behind)
    assert r.status == "ok" and r.weights[~is_head].max() == 0
    assert r.weights[is_face].mean() > 5 * r.weights[is_head & ~is_face].mean()
    # the 3D landmarks land on the front points, the face looks along -Y
    eye = np.asarray(r.metrics.landmarks["right_eye"]["position"])
    assert np.linalg.norm(eye - oracle.front[0]) < 0.03
    assert np.asarray(r.metrics.face_direction) @ np.array([0, -1.0, 0]) > 0.9


class HalfBoxOracle(LandmarkOracle):
    """LandmarkOracle whose boxes cover only the image's left half of the face (its landmarks
    stay where they are): the scores fall on one side of the face."""

    def detect(self, image):
        found = super().detect(image)
        found.boxes[:, 2] *= 0.5
        return found


def test_weights_are_mirrored_about_the_plane_between_the_eyes(fk):
    pos, _, is_head, _ = character()  # (symmetric about x = 0, as the oracle's eyes)
    det = landmark_run(HalfBoxOracle())
    r = det.result
    assert r.status == "ok"
    head = np.flatnonzero(is_head)
    mirror = head[np.argmin(np.linalg.norm((pos[head] * [-1, 1, 1])[:, None] - pos[head][None], axis=2), axis=1)]
    # the scores are one-sided, the weights are not
    assert np.abs(r.scores[head] - r.scores[mirror]).max() > 0.5 * r.scores.max()
    assert r.weights[head].max() > 0.9
    np.testing.assert_allclose(r.weights[head], r.weights[mirror], atol=1e-6)
    # with the setting off the weights stay as one-sided as the scores
    off = landmark_run(HalfBoxOracle(), mirror=False).result
    assert off.status == "ok" and np.abs(off.weights[head] - off.weights[mirror]).max() > 0.5
    # without both eyes nothing is mirrored
    one_sided = np.where(pos[:, 0] > 0, 1.0, 0.0).astype(np.float32)
    eyes = r.metrics.landmarks
    np.testing.assert_array_equal(mirrored(fk, det.mesh, one_sided, {"right_eye": eyes["right_eye"]}, True), one_sided)
    assert mirrored(fk, det.mesh, one_sided, eyes, True)[pos[:, 0] < -0.05].min() == 1.0


LIE = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # -90 degrees about X: +Z -> +Y


def oracle_run(rotation=np.eye(3), oracle=None, patch=None):
    """The test character turned by rotation, detected with an oracle (LandmarkOracle unless
    given; it sees the turned face), shading pass only, no close-ups; patch(det) before the
    run. Returns the Detection."""
    pos, tris, _, _ = character()
    pos = (pos.astype(np.float64) @ rotation.T).astype(np.float32)
    oracle = oracle or LandmarkOracle(rotation)
    det = Detection(Settings(passes=("shading",), refine=False), pos, tris, detector=oracle)
    if patch:
        patch(det)
    renderer = FakeRenderer(det.frame_points)
    oracle.renderer = renderer
    list(det.run(renderer))
    return det


def test_auto_up_axis_probes_only_when_level_0_does_not_say_z(fk):
    """Upright: level 0 (Z assumed) sees the face upright, so no probe image is rendered.
    Lying on its back (-90 degrees about X, face to the sky): level 0 sees no face, the probe
    finds +Y, the level-0 views are forgotten and the run is the upright one's, turned."""
    out = {"upright": oracle_run(), "lying": oracle_run(LIE)}
    up, lying = out["upright"].result.metrics, out["lying"].result.metrics
    assert (up.up_axis, up.up_axis_detected, up.probe_renders) == ("Z", True, 0)
    assert (lying.up_axis, lying.up_axis_detected) == ("Y", True)
    # the probe's cost: the forgotten level 0 (4 directions, +-X and +-Y under Z); of its six
    # directions +-X and +-Y are level 0's images, and +-Z (camera up +Y) are level 0's under +Y
    assert lying.probe_renders == 4 and lying.renders == up.renders + 4
    assert all(abs(np.dot(v.direction, (0, 1, 0))) < 0.99 for v in out["lying"].views)
    w_up, w_lying = out["upright"].result.weights, out["lying"].result.weights
    assert out["lying"].result.status == out["upright"].result.status == "ok"
    assert np.abs(w_up - w_lying).max() < 0.05


@pytest.mark.parametrize("rotation, saved", [("LIE", 6), ("UPSIDE_DOWN", 4)])
def test_the_probe_and_level_0_share_their_images_with_the_same_result(fk, rotation, saved):
    """The probe's views along +-X and +-Y under Z are level 0's: their images and first-turn
    boxes are taken, not rendered and searched again; and level 0 under the axis the probe
    found takes the probe's images of the same views (+-Z, camera up +Y, under +Y). The run
    comes out as with every image rendered (lying: level 0 sees no face and the probe finds +Y;
    upside down: -Z, whose level 0 shares no camera with the probe)."""
    turn = {"LIE": LIE, "UPSIDE_DOWN": np.diag([1.0, -1.0, -1.0])}[rotation]

    def render_all(det):
        det.shared.seen = lambda views, boxes, direction, cam_up: None
        det.shared.take = lambda record, pass_name, cam_up: None
    taken, rendered = oracle_run(turn), oracle_run(turn, patch=render_all)
    a, b = taken.result.metrics, rendered.result.metrics
    assert taken.shared.probed and rendered.shared.probed
    assert b.renders - a.renders == saved and b.probe_renders - a.probe_renders == saved
    assert (taken.result.status, a.up_axis, a.up_axis_detected, a.confidence) == \
        (rendered.result.status, b.up_axis, b.up_axis_detected, b.confidence)
    assert np.array_equal(taken.result.weights, rendered.result.weights)
    assert taken.shared.level0 == {} and taken.shared.probe == []  # (dropped once used)


def test_level_0_searches_a_probe_image_again_when_its_detector_is_not_the_probes(fk):
    """With another detector in the sampling views than in the probe (BOTH: the cascades too),
    the probe's image is taken but searched again by the sampling views' detector."""
    class SamplingDetector:  # what the sampling views run; the probe runs the oracle itself
        def __init__(self, oracle):
            self.oracle, self.landmark_detector, self.images = oracle, oracle, 0

        def detect(self, image):
            self.images += 1
            return self.oracle.detect(image)

    def render_all(det):
        det.shared.seen = lambda views, boxes, direction, cam_up: None
        det.shared.take = lambda record, pass_name, cam_up: None
    runs = {}
    for label, patch in (("taken", None), ("rendered", render_all)):
        oracle = LandmarkOracle(LIE)
        sampling = SamplingDetector(oracle)
        pos, tris, _, _ = character()
        pos = (pos.astype(np.float64) @ LIE.T).astype(np.float32)
        det = Detection(Settings(passes=("shading",), refine=False), pos, tris, detector=sampling)
        if patch:
            patch(det)
        oracle.renderer = FakeRenderer(det.frame_points)
        list(det.run(oracle.renderer))
        runs[label] = (det, sampling.images)
    (taken, n_taken), (rendered, n_rendered) = runs["taken"], runs["rendered"]
    assert rendered.result.metrics.renders - taken.result.metrics.renders == 6
    # every image the sampling views used was searched by their detector, taken or rendered
    assert n_taken == n_rendered == rendered.result.metrics.sampling_views + 4  # (+ level 0 under Z)
    assert taken.result.metrics.up_axis == "Y" and np.array_equal(taken.result.weights, rendered.result.weights)


def test_an_up_axis_from_boxes_that_are_not_a_face_is_not_reported_as_found(fk):
    """A character lying on its back whose 'face' only one direction sees (the probe's, head-on):
    the probe's landmarks choose +Y, but one direction never makes a face, so nothing confirms
    the axis: the report says it was not found, and why."""
    det = oracle_run(LIE, LandmarkOracle(LIE, field=0.999))
    r = det.result
    # the probe's Y found no face, so Z was searched too, found none either, and the report is
    # the first search's (the probe's Y, not confirmed)
    assert det.up_found and r.metrics.up_axis == "Y"
    assert r.status == "no_face" and not r.metrics.up_axis_detected
    assert any("up axis Y" in w and "not confirmed" in w for w in r.metrics.warnings), r.metrics.warnings
    assert any("up axis Y; Z was searched too and found none" in w for w in r.metrics.warnings), r.metrics.warnings
    assert "not confirmed" in r.message


class UprightOracle(LandmarkOracle):
    """The LandmarkOracle that, like BlazeFace, sees a face only upright in the image: the
    camera's up within 45 degrees of the face's."""

    def detect(self, image):
        cam_up = np.linalg.inv(self.renderer.view_of(image).view)[:3, 1]
        if cam_up @ (self.rotation @ np.array([0, 0, 1.0])) < math.cos(math.radians(45)):
            return types.SimpleNamespace(boxes=np.zeros((0, 5), np.float32), cascade=np.zeros(0, np.int32),
                                         landmarks=np.zeros((0, 6, 2), np.float32))
        return super().detect(image)


def test_a_probed_axis_under_which_nothing_is_found_gives_way_to_z(fk, monkeypatch):
    """Level 0 does not vote Z and the probe says X (OpenArena's merman: its best probe box lay
    on its hands); nothing is found under X, so Z is searched again, and the face found there
    is the run's, as an upright run's."""
    def probe_says_x(det):
        det._probe_up = lambda renderer: ("X", 6)

    upright = oracle_run(oracle=UprightOracle()).result
    monkeypatch.setattr(up_axis, "level_zero_axis", lambda evidence: None)
    probed = oracle_run(oracle=UprightOracle(), patch=probe_says_x).result
    assert upright.status == probed.status == "ok"
    assert probed.metrics.up_axis == "Z" and not probed.metrics.up_axis_detected
    assert any("up axis X" in w for w in probed.metrics.warnings), probed.metrics.warnings
    assert np.abs(upright.weights - probed.weights).max() < 0.05
    assert probed.metrics.renders > upright.metrics.renders


def test_level_0_keeps_z_when_most_of_the_boxes_score_says_so(fk):
    """The up axis after level 0 is the boxes' vote, weighted by their scores: one strong box
    whose landmarks say X (OpenArena's sarge: a face-like emblem painted sideways on his back)
    does not outvote two weaker ones that say Z (his helmet's front); without any landmarks
    there is no vote."""
    pos, tris, _, _ = character()
    det = Detection(Settings(passes=("shading",), refine=False), pos, tris, detector=LandmarkOracle(np.eye(3)))
    eyes_mouth = {"Z": ([-1, 0, 1], [1, 0, 1], [0, 0, 0]), "X": ([1, 0, 1], [1, 0, -1], [0, 0, 0])}

    def box(axis, score):
        r, l, m = (np.array(p, float) for p in eyes_mouth[axis])
        return Box(view=0, pass_name="shading", kind="sampling", cascade=0, neighbors=score, vertices=np.zeros(0),
                   gains=np.zeros(0), has_landmarks=True, marks={0: r, 1: l, 3: m})

    det.boxes = [box("X", 0.75), box("Z", 0.66), box("Z", 0.51)]
    assert up_axis.level_zero_axis(det.evidence) == "Z"
    det.boxes = [box("X", 0.75), box("Z", 0.66)]
    assert up_axis.level_zero_axis(det.evidence) == "X"
    det.boxes = [dataclasses.replace(box("Z", 0.9), marks={0: np.zeros(3)})]
    assert up_axis.level_zero_axis(det.evidence) is None


def test_a_level_0_vote_for_z_that_finds_nothing_lets_the_probe_decide(fk, monkeypatch):
    """Lying on its back, but level 0's stray boxes vote Z (OpenArena's sergei): nothing is
    found under Z, so the probe runs after all, says Y, and the face is found under Y as in
    the upright run."""
    upright = oracle_run(oracle=UprightOracle()).result
    monkeypatch.setattr(up_axis, "level_zero_axis", lambda evidence: "Z")
    lying = oracle_run(LIE, UprightOracle(LIE)).result
    assert upright.status == lying.status == "ok"
    assert (lying.metrics.up_axis, lying.metrics.up_axis_detected) == ("Y", True)
    assert any("no face under the up axis Z; under Y (the probe's) one at" in w for w in lying.metrics.warnings), \
        lying.metrics.warnings
    assert np.abs(upright.weights - lying.weights).max() < 0.05


def test_with_no_axis_from_any_face_both_ends_of_the_body_are_searched_as_its_top(fk, monkeypatch):
    """Lying on its back with a face that full-body views do not show (a face painted in a few
    texels): neither level 0 nor the probe gives an axis. The body's longest extent does: both
    of its ends are searched as the top, head views first; the face is found under Y, where the
    upright run finds it, and flagged for review (no face told the axis). An upright body's
    longest extent is its height: nothing more is searched."""
    def no_probe(det):
        det._probe_up = lambda renderer: (None, 6)

    monkeypatch.setattr(up_axis, "level_zero_axis", lambda evidence: None)
    upright = oracle_run(oracle=UprightOracle()).result
    lying = oracle_run(LIE, UprightOracle(LIE), patch=no_probe).result
    assert upright.status == lying.status == "ok"
    assert (lying.metrics.up_axis, lying.metrics.up_axis_detected) == ("Y", False)
    assert "taken from the model's shape" in lying.metrics.review, lying.metrics.review
    assert any("under Y, an end of the model's longest extent" in w for w in lying.metrics.warnings), \
        lying.metrics.warnings
    # (from other views than the upright run's: every one of its face vertices, a few more)
    upright_face, lying_face = upright.weights >= 0.5, lying.weights >= 0.5
    assert lying_face[upright_face].all() and lying_face.sum() <= 1.5 * upright_face.sum()
    pos, _, _, _ = character()
    assert up_axis.body_ends(pos, "Z") == [] and up_axis.body_ends(pos @ LIE.T, "Z") == ["Y", "-Y"]


@pytest.mark.parametrize("second, kept", [(0.9, "Y"), (0.3, "Z"), (None, "Z")])
def test_a_face_that_agrees_little_lets_the_other_axis_try_and_the_better_one_stays(fk, second, kept, monkeypatch):
    """Under Z a face at 0.38 (below 2 x min_confidence: a lying UFO:AI head's false face):
    the probe runs and Y is searched; the search with the better face is the report's, the
    other's images count as the axis question's (the searches stubbed, the decision real)."""
    pos, tris, _, _ = character()
    det = Detection(Settings(passes=("shading",), refine=False), pos, tris, detector=UprightOracle())
    strength = {"Z": (True, 0.38, []), "Y": (second is not None, second or 0.0, [])}

    def choose(run, renderer, progress):
        det.settings = dataclasses.replace(det.settings, up_axis="Z")
        det.up_found = True
        return 1
        yield

    def search(renderer, progress, done):
        det.renders += 10
        det.boxes = [{"axis": det.settings.up_axis}]
        return np.full(len(pos), 1.0 if det.settings.up_axis == "Z" else 2.0, np.float32), None
        yield

    def probe(renderer):
        det.renders += 6
        det.probe_renders += 6
        det.shared.probed = True
        return "Y"

    monkeypatch.setattr(up_axis, "first_axis", choose)
    det.sample, det.probe_axis = search, probe
    det.strength = lambda filtered: strength["Z" if filtered[0] == 1.0 else "Y"]
    kept_boxes = {}
    def finish(filtered, info):
        kept_boxes.update(axis=det.settings.up_axis, boxes=det.boxes, probe=det.probe_renders,
                          warnings=list(det.warnings))
        return types.SimpleNamespace(message="")

    det._finish = finish
    list(det.run(FakeRenderer(det.frame_points)))
    assert kept_boxes["axis"] == kept and kept_boxes["boxes"] == [{"axis": kept}]
    assert kept_boxes["probe"] == 6 + 10  # the probe and the search not kept
    assert any("a face that agrees little (0.38) under the up axis Z" in w for w in kept_boxes["warnings"])


def test_a_face_that_looks_along_the_up_axis_is_doubted(fk):
    """A face looks across its body's up axis: one whose landmarks say it looks at the sky (a
    lying head found under Z) is a reason to try the other axis; one looking sideways is not,
    nor a face without landmarks."""
    pos, tris, _, _ = character()
    det = Detection(Settings(passes=("shading",), refine=False, up_axis="Z"), pos, tris, detector=LandmarkOracle())

    def box(marks):
        return Box(view=0, pass_name="shading", kind="sampling", cascade=0, neighbors=1.0, vertices=np.zeros(0),
                   gains=np.zeros(0), has_landmarks=True, marks=marks)

    def face(eyes_mouth, seen_from):
        det.views = [View(direction=list(seen_from), kind="sampling")]
        return det.looks_along_up([box({k: np.array(p, float) for k, p in zip((0, 1, 3), eyes_mouth)})])

    # eyes and mouth on a plane z = 1 seen from above: the face looks up
    assert face(([-1, 1, 1], [1, 1, 1], [0, -1, 1]), (0, 0, 1))
    # the same face on the plane y = -1, seen from the front: it looks along -Y
    assert not face(([-1, -1, 1], [1, -1, 1], [0, -1, -1]), (0, -1, 0))
    det.views = [View(direction=[0, 0, 1], kind="sampling")]
    assert not det.looks_along_up([box({})])


def test_a_face_seen_from_few_of_the_directions_that_face_it_is_doubted(fk):
    """Confidence counts the sampling directions within 60 degrees of the face direction that
    found it: a 'face' found only almost head-on (as the goggled Mr. Fixit's) scores lower."""
    conf = {}
    for field in (0.6, 0.97):
        pos, tris, is_head, is_face = character()
        oracle = LandmarkOracle(field=field)
        det = Detection(Settings(passes=("shading",), refine=False, hit_threshold=50, up_axis="Z"), pos, tris,
                        detector=oracle)
        renderer = FakeRenderer(det.frame_points)
        oracle.renderer = renderer
        list(det.run(renderer))
        m = det.result.metrics
        conf[field] = (m.confidence, m.facing_views, m.facing_views_agreeing)
    wide, narrow = conf[0.6], conf[0.97]
    assert min(wide[1], narrow[1]) > 3 and wide[2] >= wide[1] - 1
    assert narrow[2] < wide[2]
    assert narrow[0] < 0.6 * wide[0]


def test_settings_from_name_value_pairs():
    from facekeep.core.settings import from_pairs
    s = from_pairs(["refine=false", "passes=shading,realistic", "max_level=1", "saturation=0.5"])
    assert (s.refine, s.passes, s.max_level, s.saturation) == (False, ("shading", "realistic"), 1, 0.5)
    for bad, match in (("nosuch=1", "NAME one of"), ("max_level", "NAME=VALUE"), ("max_level=two", "not a int"),
                       ("saturation=0", r"saturation must be in \(0.0, 1.0\]")):
        with pytest.raises(FaceKeepError, match=match):
            from_pairs([bad])


def test_face_detail_only_where_a_face_is_painted():
    """core.images.face_detail: an 8 x 8-texel face (eyes and mouth painted on skin, drawn
    large) has detail between its eyes and mouth, softened too; the same head with skin where
    the eyes and mouth would be, or hair all over, has none; nor has a face whose landmarks
    are missing or on top of each other."""
    from facekeep.core.images import DETAIL_FLOOR, face_detail, has_face_detail, soften
    skin, hair, eye = (200, 150, 120), (60, 40, 20), (250, 250, 250)
    texel = 24
    face = np.zeros((8 * texel, 8 * texel, 3), np.uint8)
    face[:] = skin
    face[:texel] = hair
    blank = face.copy()
    for x0 in (1, 5):
        face[4 * texel:5 * texel, x0 * texel:(x0 + 2) * texel] = eye
    face[6 * texel:7 * texel, 3 * texel:5 * texel] = (120, 30, 30)
    image = np.full((256, 256, 3), 13, np.uint8)
    image[32:32 + 8 * texel, 32:32 + 8 * texel] = face
    marks = np.array([[32 + 2 * texel, 32 + 4.5 * texel], [32 + 6 * texel, 32 + 4.5 * texel],
                      [32 + 4 * texel, 32 + 5.5 * texel], [32 + 4 * texel, 32 + 6.5 * texel],
                      [32, 32 + 4.5 * texel], [32 + 8 * texel, 32 + 4.5 * texel]])
    assert has_face_detail(image, marks) and has_face_detail(soften(image), marks)
    image[32:32 + 8 * texel, 32:32 + 8 * texel] = blank
    assert face_detail(image, marks) < DETAIL_FLOOR / 2
    image[32:32 + 8 * texel, 32:32 + 8 * texel] = hair
    assert not has_face_detail(image, marks)
    assert face_detail(image, np.full((6, 2), np.nan)) == 0.0 and face_detail(image, np.zeros((6, 2))) == 0.0
