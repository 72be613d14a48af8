# Type stub of facekeep._native (native/python/*.cpp). Shapes in brackets: V vertices,
# T triangles, R boxes. Bad arguments raise ValueError (or TypeError) naming the argument;
# help(facekeep._native) has the full docstrings. tests/python/test_stub.py checks that
# this file names every public attribute of the module.
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str
api: int  # the add-on's NATIVE_API this module was built for

class Mesh:
    def __init__(self, positions: ArrayLike, triangles: ArrayLike, weld_tolerance: float = 1e-6) -> None: ...
    vertex_count: int
    triangle_count: int
    valid_triangle_count: int
    node_count: int
    diagonal: float
    weld_map: NDArray[np.int32]  # [V]
    def neighbors(self, v: int) -> NDArray[np.int32]: ...
    def bounds(self) -> NDArray[np.float32]: ...  # [2, 3]
    def component_count(self) -> int: ...
    def component_labels(self) -> NDArray[np.int32]: ...

class Occluders:
    def __init__(self, positions_or_mesh: ArrayLike, triangles: Optional[ArrayLike] = None) -> None: ...
    vertex_count: int
    triangle_count: int
    def occluded(self, origin: ArrayLike, target: ArrayLike) -> bool: ...
    def intersect(self, origins: ArrayLike, directions: ArrayLike) -> Tuple[NDArray[np.float32], NDArray[np.int32]]: ...

def latlong_directions(n_long: int, n_lat: int, up: ArrayLike = (0.0, 0.0, 1.0)) -> NDArray[np.float32]: ...
def geosphere_directions(level: int, up: ArrayLike = (0.0, 0.0, 1.0)) -> NDArray[np.float32]: ...

class Detections:
    boxes: NDArray[np.float32]    # [R, 5] x, y, w, h, confidence
    cascade: NDArray[np.int32]    # [R] index into FaceDetector.cascade_files
    angle: NDArray[np.float32]    # [R] in-plane rotation, degrees
    landmarks: NDArray[np.float32]  # [R, 6, 2] eyes (subject's right, left), nose tip, mouth, ears; NaN for cascades
    def __len__(self) -> int: ...

class FaceDetector:
    def __init__(self, cascade_files: Sequence[str], scale_factor: float = 1.1, min_neighbors: int = 3,
                 min_size: int = 0, max_size: int = 0, equalize: bool = True, max_side: int = 0,
                 confidence: str = "neighbors", crop: bool = True) -> None: ...
    cascade_files: List[str]
    def detect(self, image: ArrayLike, rotations: Optional[ArrayLike] = None, min_size: int = -1) -> Detections: ...

class BlazeFace:
    def __init__(self, model_file: str, score_threshold: float = 0.5, iou_threshold: float = 0.3) -> None: ...
    input_size: int
    model_file: str
    def detect(self, image: ArrayLike) -> Detections: ...

def score_view(mesh: Mesh, occluders: Occluders, view: ArrayLike, projection: ArrayLike, width: int, height: int,
               rects: ArrayLike, scores: NDArray[np.float32], depth_tolerance: float = -1.0) -> int: ...

def dilate(mesh: Mesh, scores: ArrayLike, iterations: int = 1) -> NDArray[np.float32]: ...
def erode(mesh: Mesh, scores: ArrayLike, iterations: int = 1) -> NDArray[np.float32]: ...
def close(mesh: Mesh, scores: ArrayLike, iterations: int = 1) -> NDArray[np.float32]: ...
def label_groups(mesh: Mesh, scores: ArrayLike) -> NDArray[np.int32]: ...

class GroupInfo:
    vertex_count: int
    max_score: float
    mean: Tuple[float, float, float]
    height_bias: float
    biased_score: float

class FilterInfo:
    dominant_group: int
    biased_max_score: float
    group_count: int
    kept_groups: List[int]
    model_height: float
    groups: List[GroupInfo]
    labels: NDArray[np.int32]

def filter_groups(mesh: Mesh, scores: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0),
                  keep_distance: float = 0.1) -> Tuple[NDArray[np.float32], FilterInfo]: ...
def decimation_weights(scores: ArrayLike, importance: float = 1.0) -> NDArray[np.float32]: ...
def importance_weights(scores: ArrayLike) -> NDArray[np.float32]: ...
def geodesic_dilate(mesh: Mesh, values: ArrayLike, radius: float) -> NDArray[np.float32]: ...
def mirror_max(mesh: Mesh, values: ArrayLike, point: ArrayLike, normal: ArrayLike) -> NDArray[np.float32]: ...
def smooth(mesh: Mesh, values: ArrayLike, iterations: int = 1, factor: float = 0.5) -> NDArray[np.float32]: ...

class SimplifyResult:
    triangles: NDArray[np.int32]
    source: NDArray[np.int32]
    positions: NDArray[np.float32] | NDArray[np.float64]
    resample_triangle: NDArray[np.int32]
    resample_weights: NDArray[np.float32]
    distances: NDArray[np.float32] | None
    phases: dict[str, float]
    collapses: int
    error: float
    input_triangles: int

def simplify(positions: ArrayLike, triangles: ArrayLike, importance: ArrayLike | None = None,
             target_triangles: int = 0, target_ratio: float | None = None, target_error: float = ...,
             importance_factor: float = 0.0, weld_tolerance: float = 1e-6, border_weight: float = 20.0,
             keep_positions: bool = False, refit_iterations: int = 2, refit_reverse_weight: float = 0.5,
             refit_regularization: float = 0.05, measure_distances: bool = False) -> SimplifyResult: ...
