"""The native module's limits (issue 12, item 8): what used to abort, segfault, hang or raise
MemoryError is a ValueError / TypeError that names the argument and its allowed range."""
import numpy as np
import pytest

from conftest import ALT2, grid


@pytest.fixture(scope="module")
def scene(fk):
    pos, tris = grid(4, 4, -1, 1, -1, 1, 0)
    mesh = fk.Mesh(pos, tris)
    return mesh, fk.Occluders(mesh)


def test_objects_that_were_never_constructed(fk, scene):
    mesh, occ = scene
    with pytest.raises(TypeError, match="this Mesh was never constructed"):
        fk.Mesh.__new__(fk.Mesh).neighbors(0)
    with pytest.raises(TypeError, match="this Mesh was never constructed"):
        fk.Mesh.__new__(fk.Mesh).vertex_count
    with pytest.raises(TypeError, match="this Occluders was never constructed"):
        fk.Occluders.__new__(fk.Occluders).occluded((0, 0, 0), (1, 1, 1))
    blank = fk.Mesh.__new__(fk.Mesh)
    with pytest.raises(TypeError, match=r"mesh \(a Mesh\) was never constructed"):
        fk.dilate(blank, np.zeros(25, np.float32))
    with pytest.raises(TypeError, match="never constructed"):
        fk.Occluders(blank)
    with pytest.raises(TypeError, match=r"occluders \(an Occluders\) was never constructed"):
        fk.score_view(mesh, fk.Occluders.__new__(fk.Occluders), np.eye(4), np.eye(4), 8, 8,
                      np.zeros((0, 4)), np.zeros(mesh.vertex_count, np.float32))
    with pytest.raises(TypeError, match="never constructed"):
        fk.FaceDetector.__new__(fk.FaceDetector).detect(np.zeros((8, 8), np.uint8))


@pytest.mark.parametrize("origin", [(np.nan, 0, 0), (np.inf, 0, 0), (-1e38, 0, 0)])
def test_rays_embree_cannot_trace(scene, origin):
    _, occ = scene
    with pytest.raises(ValueError, match=r"origin and target must be finite points within -1e17\.\.1e17"):
        occ.occluded(origin, (1e38, 1, 1))


@pytest.mark.parametrize("scale", [3e38, 1e20])
def test_coordinates_beyond_the_range(fk, scale):
    pos, tris = grid(2, 2, -1, 1, -1, 1, 0)
    with pytest.raises(ValueError, match=r"positions\[\d, \d\] = .* outside the allowed range -1e17\.\.1e17"):
        fk.Mesh(pos * np.float32(scale), tris)
    with pytest.raises(ValueError, match="outside the allowed range"):
        fk.Occluders(pos * np.float32(scale), tris)


def test_tiny_coordinates_keep_their_connectivity(fk):
    pos, tris = grid(3, 3, -1, 1, -1, 1, 0)
    small = fk.Mesh(pos * np.float32(1e-30), tris)
    assert small.diagonal > 0 and small.node_count == 16
    assert small.component_count() == 1


@pytest.mark.parametrize("name", ["dilate", "erode", "close", "label_groups", "filter_groups"])
def test_negative_scores(fk, scene, name):
    mesh, _ = scene
    s = np.zeros(mesh.vertex_count, np.float32)
    s[3] = -1
    with pytest.raises(ValueError, match=r"scores\[3\] = -1 is negative"):
        getattr(fk, name)(mesh, s)


def test_nan_in_accumulated_scores(fk, scene):
    mesh, occ = scene
    s = np.zeros(mesh.vertex_count, np.float32)
    s[0] = np.nan
    with pytest.raises(ValueError, match="scores holds a non-finite value"):
        fk.score_view(mesh, occ, np.eye(4), np.eye(4), 8, 8, np.array([[0, 0, 8, 8]], np.float32), s)


@pytest.mark.parametrize("name", ["dilate", "erode", "close", "smooth"])
def test_iterations_are_bounded(fk, scene, name):
    mesh, _ = scene
    with pytest.raises(ValueError, match=r"iterations must be in 0\.\.1000, got 2147483647"):
        getattr(fk, name)(mesh, np.ones(mesh.vertex_count, np.float32), iterations=2 ** 31 - 1)


def test_morphology_stops_when_nothing_changes(fk, scene):
    mesh, _ = scene
    s = np.zeros(mesh.vertex_count, np.float32)
    s[0] = 1
    assert np.array_equal(fk.close(mesh, s, iterations=1000), fk.close(mesh, s, iterations=40))


def test_camera_far_beyond_the_range(fk, scene):
    mesh, occ = scene
    view = np.eye(4, dtype=np.float32)
    view[0, 3] = 1e30
    with pytest.raises(ValueError, match=r"view puts the camera at .* outside -1e17\.\.1e17"):
        fk.score_view(mesh, occ, view, np.eye(4), 8, 8, np.array([[0, 0, 8, 8]], np.float32),
                      np.zeros(mesh.vertex_count, np.float32))


def test_sampling_and_detector_ranges(fk):
    with pytest.raises(ValueError, match=r"n_long must be in 1\.\.1000, got 1000000000"):
        fk.latlong_directions(10 ** 9, 1)
    for kw, match in (({"scale_factor": 1.0000001}, r"scale_factor must be in 1\.01\.\.10"),
                      ({"scale_factor": 1e9}, r"scale_factor must be in 1\.01\.\.10"),
                      ({"min_neighbors": 10 ** 6}, r"min_neighbors must be in 0\.\.1000"),
                      ({"max_side": 10 ** 7}, r"max_side must be in 0\.\.65536")):
        with pytest.raises(ValueError, match=match):
            fk.FaceDetector([ALT2], **kw)
