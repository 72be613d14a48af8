"""facekeep._native.simplify from Python: shapes, the vertex subset, budgets, clear errors."""
import numpy as np
import pytest


def sphere(fk, seg=32, noise=0.01, seed=0):
    rings = seg // 2
    th = np.pi * np.arange(1, rings) / rings - np.pi / 2
    ph = 2 * np.pi * np.arange(seg) / seg
    t, p = np.meshgrid(th, ph, indexing="ij")
    pos = np.c_[(np.cos(t) * np.cos(p)).ravel(), (np.cos(t) * np.sin(p)).ravel(), np.sin(t).ravel()]
    pos = np.r_[[[0, 0, -1]], pos, [[0, 0, 1]]]
    pos *= 1 + np.random.default_rng(seed).uniform(-noise, noise, (len(pos), 1))
    top = len(pos) - 1
    idx = lambda r, s: 1 + r * seg + (s % seg)  # noqa: E731
    tris = []
    for s in range(seg):
        tris += [[0, idx(0, s + 1), idx(0, s)], [top, idx(rings - 2, s), idx(rings - 2, s + 1)]]
    for r in range(rings - 2):
        for s in range(seg):
            a, b, c, d = idx(r, s), idx(r, s + 1), idx(r + 1, s), idx(r + 1, s + 1)
            tris += [[a, b, d], [a, d, c]]
    return pos.astype(np.float32), np.array(tris, np.int32)


def test_ratio_subset_and_sources(fk):
    pos, tris = sphere(fk)
    r = fk.simplify(pos, tris, target_ratio=0.1)
    assert r.triangles.dtype == np.int32 and r.triangles.shape[1] == 3
    assert len(r.triangles) <= round(0.1 * len(tris)) and len(r.triangles) >= round(0.1 * len(tris)) - 2
    assert r.input_triangles == len(tris) and r.collapses > 0 and r.error > 0
    # every corner is an input vertex, every triangle one of the input's with moved corners
    assert set(np.unique(r.triangles)) <= set(range(len(pos)))
    assert r.source.shape == (len(r.triangles),) and len(np.unique(r.source)) == len(r.source)
    assert r.positions.shape == pos.shape
    kept = r.triangles
    # the kept vertices' positions may move (optimal placement); the others are as given
    gone = np.setdiff1d(np.arange(len(pos)), kept)
    assert np.array_equal(r.positions[gone], pos[gone])


def test_keep_positions_is_exact(fk):
    pos, tris = sphere(fk)
    r = fk.simplify(pos, tris, target_triangles=100, keep_positions=True)
    assert np.array_equal(r.positions, pos)
    assert len(r.triangles) <= 100


def test_refit_moves_only_the_kept_vertices_nearer(fk):
    pos, tris = sphere(fk, seg=32, noise=0.0)
    raw = fk.simplify(pos, tris, target_ratio=0.1, refit_iterations=0)
    fit = fk.simplify(pos, tris, target_ratio=0.1)
    assert np.array_equal(raw.triangles, fit.triangles)
    kept = np.unique(fit.triangles)
    # chords lie inside the unit sphere; the fit pushes the vertices out so the triangles
    # straddle it (mean radius of the triangle centres nearer 1)
    centre = lambda r: np.linalg.norm(r.positions[r.triangles].mean(axis=1), axis=1)  # noqa: E731
    assert abs(1 - centre(fit).mean()) < 0.7 * abs(1 - centre(raw).mean())
    # and no vertex is thrown off: within twice the deepest chord centre's depth of the sphere
    assert np.abs(np.linalg.norm(fit.positions[kept], axis=1) - 1).max() <= 2 * (1 - centre(raw)).max()
    gone = np.setdiff1d(np.arange(len(pos)), kept)
    assert np.array_equal(fit.positions[gone], pos[gone])


def test_moved_vertices_say_where_their_uvs_are(fk):
    """resample_triangle / resample_weights: -1 where a vertex kept its place; where it moved,
    an input triangle and barycentric weights whose point is on the input, no farther from the
    new place than the old place is (a UV interpolated there keeps the texture in place)."""
    pos, tris = sphere(fk, noise=0.02)
    r = fk.simplify(pos, tris, target_ratio=0.1)
    t, w = r.resample_triangle, r.resample_weights
    assert t.dtype == np.int32 and t.shape == (len(pos),) and w.dtype == np.float32 and w.shape == (len(pos), 3)
    moved = np.any(r.positions != pos, axis=1)
    assert moved.any() and np.all(t[~moved] == -1) and np.all(t[moved] >= 0)
    assert np.allclose(w[moved].sum(axis=1), 1, atol=1e-5) and (w[moved] >= -1e-6).all()
    q = np.einsum("vk,vkj->vj", w[moved], pos[tris[t[moved]]].astype(np.float64))
    now, was = r.positions[moved].astype(np.float64), pos[moved].astype(np.float64)
    assert (np.linalg.norm(q - now, axis=1) <= np.linalg.norm(was - now, axis=1) + 1e-6).all()
    assert np.all(fk.simplify(pos, tris, target_ratio=0.1, keep_positions=True).resample_triangle == -1)


def test_plain_is_independent_of_a_zero_importance(fk):
    pos, tris = sphere(fk)
    a = fk.simplify(pos, tris, target_ratio=0.2)
    b = fk.simplify(pos, tris, np.zeros(len(pos), np.float32), target_ratio=0.2, importance_factor=30)
    assert np.array_equal(a.triangles, b.triangles)


def test_importance_spends_the_budget_where_it_is(fk):
    pos, tris = sphere(fk, seg=48)
    w = (pos[:, 0] > 0.5).astype(np.float32)  # one cap of the sphere
    plain = fk.simplify(pos, tris, target_ratio=0.1)
    weighted = fk.simplify(pos, tris, w, target_ratio=0.1, importance_factor=20)
    in_cap = lambda r: np.isin(np.unique(r.triangles), np.flatnonzero(w)).sum()  # noqa: E731
    assert in_cap(weighted) > 1.5 * in_cap(plain)


@pytest.mark.parametrize("kwargs, message", [
    (dict(target_triangles=-1), "target_triangles"),
    (dict(target_ratio=1.5), "target_ratio"),
    (dict(target_ratio=0.5, target_triangles=3), "not both"),
    (dict(importance_factor=-1), "importance_factor"),
    (dict(target_error=float("nan")), "target_error"),
    (dict(border_weight=float("inf")), "border_weight"),
    (dict(importance=np.full(4, 2.0, np.float32)), "importance"),
    (dict(refit_iterations=-1), "refit_iterations"),
    (dict(refit_regularization=0.0), "refit_regularization"),
    (dict(refit_reverse_weight=float("nan")), "refit_reverse_weight"),
    (dict(importance=np.zeros(3, np.float32)), "importance"),
])
def test_bad_arguments_are_named(fk, kwargs, message):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    tris = np.array([[0, 1, 2], [1, 3, 2]])
    with pytest.raises(ValueError, match=message):
        fk.simplify(pos, tris, **kwargs)


def test_bad_meshes_are_refused(fk):
    tris = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match="positions"):
        fk.simplify(np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], np.float32), tris)
    with pytest.raises(ValueError, match="out of range"):
        fk.simplify(np.zeros((3, 3), np.float32), np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="empty"):
        fk.simplify(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32))
    # no triangles: nothing to do, nothing returned
    r = fk.simplify(np.zeros((3, 3), np.float32), np.zeros((0, 3), np.int32))
    assert r.triangles.shape == (0, 3)


def _surface_error(pos, tris, r):
    """Mean distance of the input's vertices to the LOD's vertices' sphere fit: for a unit sphere
    simplified, how far its kept vertices are from radius 1 (in units of the radius)."""
    kept = np.unique(r.triangles)
    centre = pos.astype(np.float64).mean(axis=0)
    return float(np.abs(np.linalg.norm(r.positions[kept].astype(np.float64) - centre, axis=1) - 1).mean())


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_a_mesh_far_from_the_origin_simplifies_as_at_the_origin(fk, dtype):
    """The error does not grow with the distance from the origin: a unit sphere 1e5 and 1e6
    units away (float32, as Blender gives it; float64 also at 2**30) keeps its shape and its
    triangle budget as well as at the origin."""
    pos, tris = sphere(fk, seg=32, noise=0.0)
    at_origin = fk.simplify(pos, tris, target_ratio=0.1)
    base = _surface_error(pos, tris, at_origin)
    far = (1e5, 1e6) if dtype == np.float32 else (1e5, 1e6, 2.0 ** 30)
    for d in far:
        moved = (pos.astype(np.float64) + d).astype(dtype)
        r = fk.simplify(moved, tris, target_ratio=0.1)
        assert r.positions.dtype == dtype
        assert abs(len(r.triangles) - len(at_origin.triangles)) <= 2, d
        # float32 1e6 away holds positions only to 1/16 of a unit: the input itself is that coarse
        ulp = float(np.spacing(np.float32(d))) if dtype == np.float32 else 0.0
        assert _surface_error(moved, tris, r) <= 2 * base + ulp, (d, _surface_error(moved, tris, r), base)


def test_a_weld_tolerance_that_welds_everything_is_refused(fk):
    pos, tris = sphere(fk, seg=16, noise=0.0)
    for bad in (1.0, 5.0, float("nan"), -1e-6):
        with pytest.raises(ValueError, match="weld_tolerance"):
            fk.simplify(pos, tris, target_ratio=0.5, weld_tolerance=bad)
    with pytest.raises(ValueError, match="welds all"):
        fk.simplify(pos, tris, target_ratio=0.5, weld_tolerance=0.9)
    # a mesh whose every triangle is degenerate as given is no tolerance's fault: an empty result
    flat = np.zeros((3, 3), np.float32)
    assert len(fk.simplify(flat, np.array([[0, 1, 2]]), target_ratio=0.5).triangles) == 0


def _exact_distance(p, lod_pos, lod_tris):
    """Distance from p to the nearest point of the triangles (Ericson's regions, every triangle)."""
    A, B, C = (lod_pos[lod_tris[:, k]].astype(np.float64) for k in range(3))
    ab, ac = B - A, C - A
    d1, d2 = (ab * (p - A)).sum(1), (ac * (p - A)).sum(1)
    d3, d4 = (ab * (p - B)).sum(1), (ac * (p - B)).sum(1)
    d5, d6 = (ab * (p - C)).sum(1), (ac * (p - C)).sum(1)
    vc, vb, va = d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4
    with np.errstate(all="ignore"):
        s = va + vb + vc
        q = A + ab * (vb / s)[:, None] + ac * (vc / s)[:, None]  # inside
        cases = [((d1 <= 0) & (d2 <= 0), A), ((d3 >= 0) & (d4 <= d3), B),
                 ((vc <= 0) & (d1 >= 0) & (d3 <= 0), A + ab * (d1 / (d1 - d3))[:, None]),
                 ((d6 >= 0) & (d5 <= d6), C), ((vb <= 0) & (d2 >= 0) & (d6 <= 0), A + ac * (d2 / (d2 - d6))[:, None]),
                 ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
                  B + (C - B) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None])]
        done = np.zeros(len(A), bool)
        for m, at in cases:
            m = m & ~done
            q[m] = at[m]
            done |= m
    return float(np.sqrt(((q - p) ** 2).sum(1)).min())


def test_distances_to_the_lod_are_measured_and_change_nothing(fk):
    """measure_distances: each input vertex's distance to the LOD's surface, found by a walk over
    the LOD, so never below the exact distance (and equal to it on a sphere); the LOD itself is
    the same as without; a vertex in no triangle has none (NaN)."""
    pos, tris = sphere(fk, seg=32, noise=0.02)
    pos = np.r_[pos, [[5.0, 5.0, 5.0]]].astype(np.float32)  # a vertex in no triangle
    for kw in ({}, {"keep_positions": True}, {"refit_iterations": 0}):
        r = fk.simplify(pos, tris, target_ratio=0.1, measure_distances=True, **kw)
        plain = fk.simplify(pos, tris, target_ratio=0.1, **kw)
        assert plain.distances is None
        assert np.array_equal(r.triangles, plain.triangles) and np.array_equal(r.positions, plain.positions)
        d = r.distances
        assert d.shape == (len(pos),) and np.isnan(d[-1]) and np.isfinite(d[:-1]).all()
        exact = np.array([_exact_distance(p.astype(np.float64), r.positions, r.triangles) for p in pos[:-1]])
        assert (d[:-1] >= exact - 1e-6).all()
        assert np.mean(np.abs(d[:-1] - exact) <= 1e-6) >= 0.95, kw
        assert d[:-1].max() > 0


def test_the_lod_does_not_depend_on_the_number_of_threads(fk):
    # the ranking runs on all cores: each thread writes only its own nodes' entries, so one
    # thread and three give the same LOD, bit for bit
    import os
    import subprocess
    import sys
    script = f"""
import sys, hashlib, numpy as np
sys.path.insert(0, {os.path.dirname(os.path.dirname(fk.__file__))!r})
from facekeep import _native as fk
sys.path.insert(0, {os.path.dirname(__file__)!r})
from test_simplify import sphere
pos, tris = sphere(fk, seg=160, noise=0.01)
imp = np.clip(pos[:, 2], 0, 1).astype(np.float32)
r = fk.simplify(pos, tris, imp, target_triangles=len(tris) // 10, importance_factor=50.0)
print(hashlib.sha256(np.asarray(r.triangles).tobytes() + np.asarray(r.positions).tobytes()).hexdigest())
"""
    out = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                          env=dict(os.environ, OMP_NUM_THREADS=str(n))).stdout for n in (1, 3)]
    assert out[0] and out[0] == out[1]
