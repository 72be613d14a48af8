import numpy as np
import pytest

from conftest import grid

# strip 0..7 (tests/native/test_morphology.cpp):
# 4---5---6---7
# | / | / | / |
# 0---1---2---3


@pytest.fixture
def strip(fk):
    return fk.Mesh(*grid(3, 1, 0, 3, 0, 1, 0))


def test_morphology(fk, strip):
    s = np.array([2, 0, 0, 0, 0, 4, 0, 0], np.float32)
    np.testing.assert_array_equal(fk.dilate(strip, s), [2, 3, 0, 0, 3, 4, 4, 0])
    np.testing.assert_array_equal(fk.erode(strip, [2, 3, 0, 0, 3, 4, 4, 0]), [2, 0, 0, 0, 3, 4, 0, 0])
    np.testing.assert_array_equal(fk.close(strip, s), [2, 0, 0, 0, 3, 4, 0, 0])
    np.testing.assert_array_equal(s, [2, 0, 0, 0, 0, 4, 0, 0])  # input untouched
    np.testing.assert_array_equal(fk.dilate(strip, s, iterations=0), s)


def test_groups(fk, strip):
    labels = fk.label_groups(strip, [1, 0, 0, 1, 1, 0, 0, 1])
    assert labels.dtype == np.int32
    assert labels.tolist() == [1, 0, 0, 2, 1, 0, 0, 2]


def test_filter_groups_height_bias(fk):
    # three separate triangles, model 2 tall: A low (scores 1.5), B high (1.0), C beside B (0.5)
    tri = lambda x, zs: np.array([[x, 0, zs[0]], [x + 0.1, 0, zs[1]], [x + 0.05, 0, zs[2]]], np.float32)
    pos = np.vstack([tri(0, (0, 0, 0.3)), tri(1, (1.7, 2, 2)), tri(1.15, (1.7, 2, 2))])
    mesh = fk.Mesh(pos, np.arange(9).reshape(3, 3))
    s = np.array([1.5] * 3 + [1.0] * 3 + [0.5] * 3, np.float32)
    out, info = fk.filter_groups(mesh, s, up=(0, 0, 1), keep_distance=0.1)
    assert info.dominant_group == 2 and info.group_count == 3
    assert info.kept_groups == [2, 3]
    assert info.biased_max_score == pytest.approx(1.95, abs=1e-5)
    assert info.groups[0].biased_score == pytest.approx(1.575, abs=1e-5)
    assert info.labels.tolist() == [1, 1, 1, 2, 2, 2, 3, 3, 3]
    np.testing.assert_allclose(out, [0, 0, 0, 1, 1, 1, 0.5, 0.5, 0.5])
    none, info = fk.filter_groups(mesh, np.zeros(9, np.float32))
    assert info.dominant_group == 0 and info.biased_max_score == 0 and not none.any()


def test_weights(fk, strip):
    np.testing.assert_array_equal(fk.decimation_weights([0, 1, 2, 4], importance=2), [1, 1.5, 2, 3])
    np.testing.assert_array_equal(fk.importance_weights([0, 1, 2, 4]), [0, 0.25, 0.5, 1])
    np.testing.assert_array_equal(fk.importance_weights(np.zeros(3)), [0, 0, 0])
    out = fk.smooth(strip, [1, 0, 0, 0, 0, 0, 0, 0], iterations=1, factor=0.5)
    np.testing.assert_array_equal(out, [0.5, 0.125, 0, 0, 0.25, 0.125, 0, 0])


@pytest.mark.parametrize("call, message", [
    (lambda fk, m: fk.dilate(m, np.zeros(7, np.float32)), r"scores must have shape \(8,\)"),
    (lambda fk, m: fk.erode(m, np.zeros((8, 1), np.float32)), "scores must have shape"),
    (lambda fk, m: fk.close(m, np.full(8, np.nan, np.float32)), "non-finite"),
    (lambda fk, m: fk.close(m, np.zeros(8, np.float32), iterations=-2), "iterations"),
    (lambda fk, m: fk.label_groups(m, np.zeros(9, np.float32)), "scores must have shape"),
    (lambda fk, m: fk.filter_groups(m, np.zeros(8, np.float32), up=(0, 0, 0)), "up"),
    (lambda fk, m: fk.filter_groups(m, np.zeros(8, np.float32), keep_distance=np.nan), "keep_distance"),
    (lambda fk, m: fk.smooth(m, np.zeros(8, np.float32), factor=2), "factor"),
    (lambda fk, m: fk.smooth(m, ["x"] * 8), "values has dtype"),
    (lambda fk, m: fk.decimation_weights([1, np.inf]), "non-finite"),
    (lambda fk, m: fk.decimation_weights([1, 2], importance=-1), "importance"),
    (lambda fk, m: fk.importance_weights(np.zeros((2, 2))), "scores must have shape"),
])
def test_bad_arguments(fk, strip, call, message):
    with pytest.raises(ValueError, match=message):
        call(fk, strip)


def test_geodesic_dilate(fk):
    # a row of vertices 0.25 apart: 1 at vertex 0 falls off over 0.5
    mesh = fk.Mesh(*grid(4, 1, 0, 1, 0, 1, 0))
    v = np.zeros(10, np.float32)
    v[0] = 1
    out = fk.geodesic_dilate(mesh, v, radius=0.5)
    np.testing.assert_allclose(out[:3], [1, 0.5, 0], atol=1e-6)
    with pytest.raises(ValueError, match="radius"):
        fk.geodesic_dilate(mesh, v, radius=-1)
    with pytest.raises(ValueError, match="values must have shape"):
        fk.geodesic_dilate(mesh, v[:3], radius=1)


def test_mirror_max(fk):
    # a row of vertices 0.25 apart on x in [0, 1], mirrored about x = 0.5
    mesh = fk.Mesh(*grid(4, 1, 0, 1, 0, 1, 0))
    v = np.zeros(10, np.float32)
    v[0], v[6] = 1, 0.5
    out = fk.mirror_max(mesh, v, [0.5, 0, 0], [1, 0, 0])
    np.testing.assert_array_equal(out, [1, 0, 0, 0, 1, 0, 0.5, 0, 0.5, 0])
    np.testing.assert_array_equal(v[[4, 8]], [0, 0])  # the input stays as it was
    with pytest.raises(ValueError, match="normal must not be 0"):
        fk.mirror_max(mesh, v, [0.5, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="point must have shape"):
        fk.mirror_max(mesh, v, [0.5, 0], [1, 0, 0])
    with pytest.raises(ValueError, match="values must have shape"):
        fk.mirror_max(mesh, v[:3], [0.5, 0, 0], [1, 0, 0])


def _pieces(*grids):
    """Several grids as one mesh (positions, triangles renumbered), each its own piece."""
    pos, tris, n = [], [], 0
    for p, t in grids:
        pos.append(p)
        tris.append(t + n)
        n += len(p)
    return np.concatenate(pos), np.concatenate(tris)


def test_component_labels(fk):
    # a face (4 x 4 quads), an eyebrow strip over it, a brim plate in front: three pieces,
    # numbered by their lowest vertex
    pos, tris = _pieces(grid(4, 4, 0, 1, 0, 1, 0), grid(2, 1, 0.1, 0.4, 0.8, 0.85, 0.01),
                        grid(1, 1, 0.9, 1.2, 0.9, 1.0, 0.3))
    mesh = fk.Mesh(pos, tris)
    labels = mesh.component_labels()
    assert labels.dtype == np.int32 and mesh.component_count() == 3
    np.testing.assert_array_equal(labels, np.repeat([0, 1, 2], [25, 6, 4]))
    # a piece split only by a seam (copies of the same positions) stays one
    seam = fk.Mesh(*_pieces(grid(1, 1, 0, 1, 0, 1, 0), grid(1, 1, 1, 2, 0, 1, 0)))
    np.testing.assert_array_equal(seam.component_labels(), np.zeros(8, np.int32))


def test_mirror_pieces_are_those_with_weight_or_a_landmark(fk):
    from facekeep.core.verdict import mirror_pieces
    face, brow, eye, brim = (grid(4, 4, 0, 1, 0, 1, 0), grid(2, 1, 0.1, 0.4, 0.8, 0.85, 0.01),
                             grid(2, 2, 0.6, 0.8, 0.5, 0.7, -0.01), grid(3, 1, 0.9, 1.2, 0.9, 1.0, 0.3))
    pos, tris = _pieces(face, brow, eye, brim)
    mesh = fk.Mesh(pos, tris)
    labels = mesh.component_labels()
    weighted = np.zeros(len(pos), bool)
    weighted[labels == 0] = pos[labels == 0, 1] > 0.3   # part of the skin
    weighted[np.flatnonzero(labels == 1)[0]] = True     # one vertex of the eyebrow
    eye_vertex = int(np.flatnonzero(labels == 2)[4])    # the eyeball: no weight, but an eye's landmark
    marks = {"right_eye": {"vertex": 6}, "left_eye": {"vertex": eye_vertex}, "mouth": {"vertex": 2},
             "right_ear": {"vertex": int(np.flatnonzero(labels == 3)[0])}}  # (ears say nothing)
    np.testing.assert_array_equal(mirror_pieces(mesh, weighted, marks), labels != 3)
    # the brim with weight of its own may gain, and then every piece may
    weighted[np.flatnonzero(labels == 3)[0]] = True
    assert mirror_pieces(mesh, weighted, marks) is None
    # no landmarks (the cascades) or no weight: nothing to say
    assert mirror_pieces(mesh, weighted, {}) is None
    assert mirror_pieces(mesh, np.zeros(len(pos), bool), marks) is None


def test_the_mirror_gives_nothing_to_a_piece_beside_the_face(fk):
    # a flat face (4 x 4 quads on x, y in [0, 1]) scored on its left half, and a plate beside
    # it (a brim corner); the eyes found off-centre (x 0.2 and 0.9, as on a block head), so the
    # mirror image of the face's left edge (x 0 -> 1.1) lies nearer the plate than the face
    from facekeep.core.settings import Settings
    from facekeep.core.verdict import face_weights, mirrored, shape_weights
    pos, tris = _pieces(grid(4, 4, 0, 1, 0, 1, 0), grid(1, 1, 1.05, 1.3, 0, 1, 0.05))
    mesh = fk.Mesh(pos, tris)
    face = np.arange(len(pos)) < 25
    filtered = np.where(face & (pos[:, 0] < 0.3), 1.0, 0.0).astype(np.float32)
    marks = {"right_eye": {"position": [0.2, 0.6, 0], "vertex": 16},
             "left_eye": {"position": [0.9, 0.6, 0], "vertex": 19},
             "mouth": {"position": [0.55, 0.2, 0], "vertex": 7}}
    s = Settings()
    plain = mirrored(fk, mesh, shape_weights(fk, mesh, filtered, pos, s), marks, True)
    assert plain[~face].max() > 0.5  # (what the mirror alone does)
    weights, allowed = face_weights(fk, mesh, filtered, pos, marks, s)
    np.testing.assert_array_equal(allowed, face)
    assert weights[~face].max() == 0
    np.testing.assert_array_equal(weights[face], plain[face])
    # one piece: the same as before
    one = fk.Mesh(pos[:25], tris[:32])
    w1, allowed1 = face_weights(fk, one, filtered[:25], pos[:25], marks, s)
    assert allowed1 is None
    np.testing.assert_array_equal(w1, mirrored(fk, one, shape_weights(fk, one, filtered[:25], pos[:25], s), marks, True))


def _box(lo, hi, cuts):
    """A box from lo to hi whose sides are cut into cuts x cuts quads, as one welded piece
    (each side its own vertices, as a split-normals export has them)."""
    pos, tris = [], []
    lo, hi = np.asarray(lo, np.float32), np.asarray(hi, np.float32)
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for end in (lo[axis], hi[axis]):
            p, t = grid(cuts, cuts, 0, 1, 0, 1, 0)
            side = np.empty_like(p)
            side[:, a] = lo[a] + p[:, 0] * (hi[a] - lo[a])
            side[:, b] = lo[b] + p[:, 1] * (hi[b] - lo[b])
            side[:, axis] = end
            tris.append(t + sum(len(q) for q in pos))
            pos.append(side)
    return np.concatenate(pos).astype(np.float32), np.concatenate(tris)


def test_flat_sides_of_a_box_a_sphere_and_a_turned_box(fk):
    from facekeep.core.geometry import flat_sides
    from test_pipeline import uv_sphere
    pos, tris = _box((-1, -1, 0), (1, 1, 2), 4)
    sides = flat_sides(pos, tris, fk.Mesh(pos, tris).weld_map)
    assert len(np.unique(sides)) == 6 and (sides >= 0).all()
    np.testing.assert_array_equal(np.bincount(np.unique(sides, return_inverse=True)[1].ravel()), [32] * 6)
    # turned by an angle float32 cannot hold exactly, and far from the origin: still six
    c, s = np.cos(0.3), np.sin(0.3)
    turned = (pos @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], np.float32).T + 1000).astype(np.float32)
    assert len(np.unique(flat_sides(turned, tris, fk.Mesh(turned, tris).weld_map))) == 6
    # a dense sphere has no flat side larger than one of its (planar) quads
    sp, st = uv_sphere(np.zeros(3), 1.0, 32, 48)
    ss = flat_sides(sp, st, fk.Mesh(sp, st).weld_map)
    assert np.bincount(ss[ss >= 0]).max() == 2
    # degenerate and empty input
    assert (flat_sides(np.zeros((3, 3), np.float32), np.array([[0, 1, 2]]), np.zeros(3, np.int32)) == -1).all()
    assert flat_sides(pos, np.zeros((0, 3), np.int64), np.arange(len(pos))).size == 0


FRONT = (0, -1.0, 0)


def test_flat_side_weights_cover_the_side_the_face_is_painted_on(fk):
    from facekeep.core.geometry import flat_sides
    from facekeep.core.verdict import flat_side_weights
    pos, tris = _box((-1, -1, 0), (1, 1, 2), 4)
    mesh = fk.Mesh(pos, tris)
    sides = flat_sides(pos, tris, mesh.weld_map)
    front = np.isclose(pos[:, 1], -1)
    centre = front & (np.abs(pos[:, 0]) < 0.6) & (np.abs(pos[:, 2] - 1) < 0.6)  # 3 x 3 of the 5 x 5
    w = np.where(centre, 0.8, 0.0).astype(np.float32)
    w[centre & np.isclose(pos[:, 0], 0) & np.isclose(pos[:, 2], 1)] = 1.0
    mark = [int(np.flatnonzero(centre)[4])]  # an eye's vertex on the front
    out = flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, mark)
    assert (out[front] == 1.0).all() and (out[~front] == 0).all()
    # the sides that only touch the front's edge get nothing: a weighted edge holds none of
    # their triangles
    w_edge = np.where(front, 1.0, 0.0).astype(np.float32)
    np.testing.assert_array_equal(flat_side_weights(w_edge, pos, tris, sides, mesh.weld_map, FRONT, mark), w_edge)
    # below the region's level nothing spreads; without sides nothing changes
    np.testing.assert_array_equal(flat_side_weights(w * 0.5, pos, tris, sides, mesh.weld_map, FRONT, mark), w * 0.5)
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, None, mesh.weld_map, FRONT, mark), w)
    # a side the face does not look along does not spread (a box head's side holding the
    # falloff), nor does anything without a face direction
    side = np.isclose(pos[:, 0], 1) & (pos[:, 1] < 0.1) & (np.abs(pos[:, 2] - 1) < 0.6)
    w_side = np.where(side, 1.0, 0.0).astype(np.float32)
    side_mark = [int(np.flatnonzero(np.isclose(pos[:, 0], 1) & np.isclose(pos[:, 1], 0) & np.isclose(pos[:, 2], 1))[0])]
    np.testing.assert_array_equal(flat_side_weights(w_side, pos, tris, sides, mesh.weld_map, FRONT, mark), w_side)
    assert (flat_side_weights(w_side, pos, tris, sides, mesh.weld_map, (1, 0, 0), side_mark)[np.isclose(pos[:, 0], 1)] == 1).all()
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, sides, mesh.weld_map, [], mark), w)
    # nor a side no landmark lies on (the face is painted elsewhere)
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, side_mark), w)
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, []), w)
    # a character that is all one plane (a cut-out) is left alone
    p, t = grid(4, 4, 0, 1, 0, 1, 0)
    one = fk.Mesh(p, t)
    flat = flat_sides(p, t, one.weld_map)
    wf = np.where((p[:, 0] > 0.3) & (p[:, 0] < 0.8) & (p[:, 1] > 0.3) & (p[:, 1] < 0.8), 1.0, 0).astype(np.float32)
    np.testing.assert_array_equal(flat_side_weights(wf, p, t, flat, one.weld_map, (0, 0, 1), [12]), wf)


def test_flat_side_weights_leave_planar_quads_alone(fk):
    # a UV sphere's quads are planar (two triangles each): a region on it grows only on the
    # quads at a landmark's vertex
    from facekeep.core.geometry import flat_sides
    from facekeep.core.verdict import flat_side_weights
    from test_pipeline import uv_sphere
    pos, tris = uv_sphere(np.zeros(3), 1.0, 16, 24)
    mesh = fk.Mesh(pos, tris)
    sides = flat_sides(pos, tris, mesh.weld_map)
    assert (sides >= 0).any()
    w = np.clip((-pos[:, 1] - 0.5) * 4, 0, 1).astype(np.float32)
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, []), w)
    eye = int(np.argmin(np.linalg.norm(pos - (0.3, -0.9, 0.3), axis=1)))
    out = flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, [eye])
    grown = np.flatnonzero(out != w)
    assert 0 < len(grown) <= 4 and np.linalg.norm(pos[grown] - pos[eye], axis=1).max() < 0.5


def test_flat_side_weights_find_the_sides_only_when_needed(fk):
    from facekeep.core.geometry import flat_sides
    from facekeep.core.verdict import flat_side_weights
    pos, tris = _box((-1, -1, 0), (1, 1, 2), 4)
    mesh = fk.Mesh(pos, tris)
    asked = []

    def sides():
        asked.append(1)
        return flat_sides(pos, tris, mesh.weld_map)
    front = np.isclose(pos[:, 1], -1)
    centre = front & (np.abs(pos[:, 0]) < 0.6) & (np.abs(pos[:, 2] - 1) < 0.6)
    w = np.where(centre, 1.0, 0.0).astype(np.float32)
    mark = [int(np.flatnonzero(centre)[4])]
    # nothing at the region's level, or the face looking away from it: never asked
    np.testing.assert_array_equal(flat_side_weights(w * 0.4, pos, tris, sides, mesh.weld_map, FRONT, mark), w * 0.4)
    np.testing.assert_array_equal(flat_side_weights(w, pos, tris, sides, mesh.weld_map, (0, 1, 0), mark), w)
    assert not asked
    out = flat_side_weights(w, pos, tris, sides, mesh.weld_map, FRONT, mark)
    assert asked == [1] and (out[front] == 1.0).all()
