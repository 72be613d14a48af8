import numpy as np
import pytest

from conftest import grid, look_at, ortho

# 5 x 5 vertices on z = 0 over [-1, 1]^2, index = row * 5 + col (row 0 at y = -1), seen
# by an orthographic camera from z = 5 over [-2, 2]^2 on 100 x 100 pixels:
# pixel x = 25 x + 50, y = 50 - 25 y.
VIEW = look_at((0, 0, 5), (0, 0, 0), (0, 1, 0))
PROJ = ortho(2, 1, 10)


def at(x, y):
    return int(round((y + 1) * 2)) * 5 + int(round((x + 1) * 2))


@pytest.fixture
def scene(fk):
    pos, tris = grid(4, 4, -1, 1, -1, 1, 0)
    return fk.Mesh(pos, tris), fk.Occluders(pos, tris), pos, tris


def test_binding_contract(fk, scene):
    """What the binding adds to the C++ stage (tests/native/test_scoring.cpp owns the numbers):
    lists and (R, 5) arrays of any real dtype are boxes, the scores array is accumulated in
    place (not copied), the return value counts the vertices that gained."""
    mesh, occ, _, _ = scene
    scores = np.zeros(mesh.vertex_count, np.float32)
    alias = scores
    n = fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [[25, 25, 50, 50]], scores)
    assert n == int((scores > 0).sum()) and scores is alias and scores[at(0, 0)] == pytest.approx(1.0)
    before = scores.copy()
    fk.score_view(mesh, occ, VIEW.astype(np.float64), PROJ, 100, 100, np.array([[25, 25, 50, 50, 2]], np.int32),
                  scores)
    assert scores[at(0, 0)] == pytest.approx(before[at(0, 0)] + 2.0)


def test_empty_and_outside_boxes(fk, scene):
    mesh, occ, _, _ = scene
    scores = np.zeros(mesh.vertex_count, np.float32)
    assert fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, np.zeros((0, 4), np.float32), scores) == 0
    assert fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [], scores) == 0
    assert fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [[200, 200, 50, 50], [10, 10, -5, 5]], scores) == 0
    # partly outside: clipped to 0..50, the circle is centred on world x = -1
    assert fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [[-50, 25, 100, 50]], scores) == 6
    assert scores[at(-1, 0)] == pytest.approx(1.0)
    assert not np.isnan(scores).any()


def bad(name, **change):
    args = dict(view=VIEW, projection=PROJ, width=100, height=100, rects=[[25, 25, 50, 50]])
    args.update(change)
    return pytest.param(args, name, id=name + "-" + "-".join(change))


nan_view = VIEW.copy()
nan_view[1, 1] = np.nan
@pytest.mark.parametrize("args, message", [
    bad("view", view=np.eye(3, dtype=np.float32)),
    bad("view", view=nan_view),
    bad("view", view=np.zeros((4, 4), np.float32)),
    bad("projection", projection=np.zeros((4, 4), np.float32)),
    bad("projection", projection=np.full((4, 4), np.inf, np.float32)),
    bad("width", width=0),
    bad("height", height=-3),
    bad("rects", rects=[[1, 2, 3]]),
    bad("rects", rects=[[1, 2, 3, np.nan]]),
    bad("rects", rects=[["a", "b", "c", "d"]]),
])
def test_bad_arguments(fk, scene, args, message):
    mesh, occ, _, _ = scene
    scores = np.zeros(mesh.vertex_count, np.float32)
    with pytest.raises(ValueError, match=message):
        fk.score_view(mesh, occ, scores=scores, **args)
    assert not scores.any()


@pytest.mark.parametrize("scores", [
    np.zeros(25, np.float64),       # wrong dtype: cannot be accumulated in place
    np.zeros(24, np.float32),       # wrong length
    np.zeros((25, 1), np.float32),  # wrong ndim
    np.zeros(50, np.float32)[::2],  # not contiguous
    [0.0] * 25,                     # not an array
])
def test_bad_scores(fk, scene, scores):
    mesh, occ, _, _ = scene
    with pytest.raises(ValueError, match="scores"):
        fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [[25, 25, 50, 50]], scores)


def test_read_only_scores(fk, scene):
    mesh, occ, _, _ = scene
    scores = np.zeros(25, np.float32)
    scores.flags.writeable = False
    with pytest.raises(ValueError, match="writeable"):
        fk.score_view(mesh, occ, VIEW, PROJ, 100, 100, [[25, 25, 50, 50]], scores)
