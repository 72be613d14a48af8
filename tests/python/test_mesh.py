import numpy as np
import pytest

from conftest import grid


def test_binding_contract(fk):
    """What the binding adds to the C++ Mesh (tests/native/test_mesh.cpp owns the welding and
    one-ring cases): int32 arrays out, bounds as [2, 3], IndexError for a vertex out of range."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0], [1, 1, 0]], np.float32)
    m = fk.Mesh(pos, np.array([[4, 1, 5], [0, 2, 3]], np.int64))
    assert m.neighbors(1).dtype == np.int32 and m.neighbors(1).tolist() == [0, 2]
    assert m.weld_map.dtype == np.int32 and m.weld_map.shape == (6,) and m.weld_map[4] == m.weld_map[0]
    assert m.bounds().dtype == np.float32 and m.bounds().shape == (2, 3)
    with pytest.raises(IndexError):
        m.neighbors(6)
    with pytest.raises(IndexError):
        m.neighbors(-1)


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


def test_unique_rows_is_np_unique_of_the_rows():
    from facekeep.core.geometry import unique_rows
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 200))
        cols = []
        for kind in rng.integers(0, 4, int(rng.integers(1, 5))):
            if kind == 0:
                cols.append(rng.integers(0, 5, n))
            elif kind == 1:
                cols.append((rng.integers(-3, 3, n) * 0.5).astype(np.float32))
            elif kind == 2:  # sparse and huge: the key must not overflow
                cols.append(rng.integers(0, 2 ** 40, n) * rng.integers(0, 2, n))
            else:  # -0.0 and 0.0 are one value, as np.unique has them
                cols.append(rng.choice([0.0, -0.0, 1.5, -2.0], n))
        _, first, inverse = np.unique(np.stack([c.astype(np.float64) for c in cols], axis=1), axis=0,
                                      return_index=True, return_inverse=True)
        got_first, got_inverse = unique_rows(cols)
        assert np.array_equal(got_first, first) and np.array_equal(got_inverse, inverse.ravel())
    first, inverse = unique_rows([np.zeros(0, np.int64)])
    assert len(first) == 0 and len(inverse) == 0
