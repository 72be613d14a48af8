import numpy as np
import pytest

from conftest import grid


def test_grid_one_ring(fk):
    pos, tris = grid(2, 1, 0, 2, 0, 1, 0)
    m = fk.Mesh(pos, tris)
    assert m.vertex_count == 6 and m.triangle_count == 4 and m.node_count == 6
    assert m.neighbors(4).tolist() == [0, 1, 3, 5]
    assert m.neighbors(2).tolist() == [1, 5]
    np.testing.assert_array_equal(m.bounds(), [[0, 0, 0], [2, 1, 0]])
    assert m.component_count() == 1
    with pytest.raises(IndexError):
        m.neighbors(6)


def test_seam_is_welded_scores_stay_per_vertex(fk):
    # quad split on its diagonal; the second triangle has its own copies of 0 and 2
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0], [1, 1, 0]], np.float32)
    tris = np.array([[4, 1, 5], [0, 2, 3]], np.int64)
    m = fk.Mesh(pos, tris)
    assert m.vertex_count == 6 and m.node_count == 4
    assert m.weld_map[4] == m.weld_map[0] and m.weld_map[5] == m.weld_map[2]
    assert m.neighbors(1).tolist() == [0, 2]
    assert m.component_count() == 1
    unwelded = fk.Mesh(pos, tris, weld_tolerance=0.0)
    assert unwelded.node_count == 4  # identical positions weld even at tolerance 0


def test_float64_and_uint32_inputs_are_accepted(fk):
    pos, tris = grid(1, 1, 0, 1, 0, 1, 0)
    m = fk.Mesh(pos.astype(np.float64), tris.astype(np.uint32))
    assert m.vertex_count == 4
    assert "4 vertices" in repr(m)


@pytest.mark.parametrize("positions, triangles, message", [
    (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32), "positions is empty"),
    (np.zeros((4, 2), np.float32), np.zeros((0, 3), np.int32), "positions must have shape (N, 3)"),
    (np.zeros(12, np.float32), np.zeros((0, 3), np.int32), "positions must have shape (N, 3)"),
    (np.array([["a", "b", "c"]]), np.zeros((0, 3), np.int32), "positions has dtype"),
    (np.zeros((3, 3), np.float32), np.array([[0, 1, 2.0]]), "triangles has dtype"),
    (np.zeros((3, 3), np.float32), np.array([[0, 1, 3]]), "triangles[0, 2] = 3 is out of range"),
    (np.zeros((3, 3), np.float32), np.array([[0, -1, 2]]), "triangles[0, 1] = -1 is out of range"),
    (np.zeros((3, 3), np.float32), np.array([[0, 1]]), "triangles must have shape (N, 3)"),
    (np.array([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]), "non-finite"),
    (np.array([[0, 0, 0], [np.inf, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]), "row 1"),
])
def test_bad_meshes_raise_value_error(fk, positions, triangles, message):
    with pytest.raises(ValueError) as err:
        fk.Mesh(positions, triangles)
    assert message in str(err.value)


def test_bad_weld_tolerance(fk):
    pos, tris = grid(1, 1, 0, 1, 0, 1, 0)
    with pytest.raises(ValueError, match="weld_tolerance"):
        fk.Mesh(pos, tris, weld_tolerance=-1)


def test_degenerate_triangles_are_skipped(fk):
    pos, tris = grid(1, 1, 0, 1, 0, 1, 0)
    tris = np.vstack([tris, [[0, 0, 1], [3, 3, 3]]])
    m = fk.Mesh(pos, tris)
    assert m.valid_triangle_count == 2
    assert m.neighbors(0).tolist() == [1, 2, 3]


def test_occluders(fk):
    pos, tris = grid(1, 1, -1, 1, -1, 1, 0)
    occ = fk.Occluders(pos, tris)
    assert occ.triangle_count == 2
    assert occ.occluded((0, 0, 1), (0, 0, -1))
    assert not occ.occluded((0, 0, 1), (0, 0, 0.5))
    assert fk.Occluders(fk.Mesh(pos, tris)).vertex_count == 4
    with pytest.raises(ValueError, match="triangles is empty"):
        fk.Occluders(pos, np.zeros((0, 3), np.int32))
    with pytest.raises(ValueError, match="out of range"):
        fk.Occluders(pos, np.array([[0, 1, 9]]))
