"""What a detection run passes around and returns (no bpy): the renderer and detector it is
given (protocols: blender/render.py and the native detector; tests use fakes), the progress it
yields, the metrics and result it ends with, and the landmark names."""
import dataclasses
import enum
import typing

import numpy as np


class Landmark(enum.IntEnum):
    """BlazeFace's six keypoints, in the order of its output (core.detectors.LANDMARKS)."""
    RIGHT_EYE = 0
    LEFT_EYE = 1
    NOSE_TIP = 2
    MOUTH = 3
    RIGHT_EAR = 4
    LEFT_EAR = 5

    @property
    def key(self):
        """The name reports and metrics use ("right_eye", ...)."""
        return self.name.lower()


def landmark_positions(landmarks):
    """{name: (3,) float64} of Metrics.landmarks (name -> {position, vertex, views}; the object
    property and the reports hold the same as JSON): where each landmark is, those without a
    position left out."""
    return {k: np.asarray(v["position"], np.float64) for k, v in (landmarks or {}).items()
            if isinstance(v, dict) and v.get("position") is not None}


# the landmarks whose agreement decides whether a CNN box counts: the eyes, the nose tip and
# the mouth (the ears are often hidden)
CORE_LANDMARKS = (Landmark.RIGHT_EYE, Landmark.LEFT_EYE, Landmark.NOSE_TIP, Landmark.MOUTH)
# the eyes and the mouth: the triangle that says where a face looks and which way is up
EYES_AND_MOUTH = (Landmark.RIGHT_EYE, Landmark.LEFT_EYE, Landmark.MOUTH)


@dataclasses.dataclass
class View:
    """One rendered direction of a search."""
    direction: list               # unit vector from the model toward the camera
    kind: str                     # "sampling" (levels, head views) or "refine" (close-ups)
    frame: object = None          # (N, 3) points the view frames; None: the whole character
    index: int = 0                # its place in the search's views
    boxes: int = 0                # boxes its images gave


@dataclasses.dataclass
class Box:
    """One detector box, cast onto the character."""
    view: int                     # the View it was found in (index)
    pass_name: str                # the render pass of the image
    kind: str                     # the view's kind
    cascade: int                  # which source found it (core.detectors.Sources index)
    neighbors: float              # its score (a cascade's neighbours, the CNN's confidence)
    vertices: np.ndarray          # the vertices it gave score to
    gains: np.ndarray             # and how much, per vertex
    has_landmarks: bool = False   # the detector gave it eyes, nose, mouth, ears
    marks: dict = dataclasses.field(default_factory=dict)  # Landmark -> 3D point on the surface


@dataclasses.dataclass
class RenderedView:
    image: np.ndarray        # (H, W, 3) uint8, top row first
    view: np.ndarray         # (4, 4) world -> camera
    projection: np.ndarray   # (4, 4) camera -> clip (OpenGL)


class Renderer(typing.Protocol):
    """Renders the character (blender/render.py; tests use a fake one)."""

    def render(self, direction, pass_name, frame=None, up=None) -> RenderedView:
        """direction: unit vector from the model toward the camera; frame: (N, 3) points the
        view must show (None: the whole character); up: the camera's up (None: the settings')."""


class Detector(typing.Protocol):
    """Finds faces in one image (the native FaceDetector; tests use an oracle)."""

    def detect(self, image):
        """-> an object with boxes (float32[R, 5] x, y, w, h, confidence) and cascade (int[R])."""


@dataclasses.dataclass
class Progress:
    done: int
    total: int
    message: str


@dataclasses.dataclass
class Metrics:
    """What a run measured; reports, the object's custom property and the panel read it."""
    confidence: float            # agreement of directions and boxes on the face region, 0..1
    views: int                   # rendered directions (sampling + close-ups)
    sampling_views: int
    refine_views: int
    renders: int                 # images (views x passes)
    boxes: int                   # detector boxes over all images
    hit_views: int               # sampling directions with at least one box
    agreeing_views: int          # directions whose boxes landed on the face region
    agreeing_sampling_views: int
    boxes_on_face: int
    box_share_on_face: float
    facing_views: int            # sampling directions within 60 degrees of the face direction (0: unknown)
    facing_views_agreeing: int   # of them, those whose boxes landed on the face region
    sources_agreeing: list       # names of the detectors (cascade files, blazeface) with boxes on the face
    passes_agreeing: list
    biased_max_score: float      # thesis §3.6.3
    group_count: int
    kept_groups: list
    face_vertices: int           # vertices of the kept region
    important_vertices: int      # weight >= 0.5
    vertices: int
    outlier_vertices: int        # stray vertices far outside the model (ignored)
    warnings: list
    up_axis: str                 # the up axis the run used (found from the landmarks when AUTO)
    up_axis_detected: bool       # True when AUTO found it (never without a face)
    probe_renders: int           # AUTO: the images of the up-axis probe
    landmarks: dict              # name -> {position [x, y, z], vertex, views}: BlazeFace's, on the face
    landmark_views: int          # directions whose landmarks landed on the face region
    face_direction: list         # unit vector the face looks along (from the eyes and mouth), or []
    review: str = ""             # why a found face should be checked by eye ("" when it need not)

    def to_dict(self):
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Result:
    status: str                  # "ok" or "no_face"
    weights: np.ndarray          # (V,) importance in [0, 1]
    scores: np.ndarray           # (V,) raw accumulated scores
    region: np.ndarray           # (V,) bool: the kept face region before smoothing
    metrics: Metrics
    timings: dict
    message: str = ""
