"""Geometry the detection needs (no bpy): rotations, the robust box of a point cloud, camera
rays, vertex normals, axes, and the smoothstep every falloff uses."""
import math

import numpy as np

from .settings import UP_AXES

# A vertex is an outlier when it lies further outside the box of the 1st..99th percentiles
# than that box's own size: a stray vertex at 1e20 (a broken export) would otherwise set the
# framing, the weld tolerance and the model height. Real characters have no such vertex: the
# percentile box of a T-pose already spans its arms, and nothing of a body lies a whole
# body-size beyond it.
OUTLIER_PERCENTILE = 1.0


def rotate(v, axis, degrees):
    """Rodrigues rotation of v about a unit axis."""
    a = math.radians(degrees)
    axis = np.asarray(axis, float)
    v = np.asarray(v, float)
    return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * (axis @ v) * (1 - math.cos(a))


def robust_box(positions, counted=None):
    """(lo, hi, outlier mask) of (V, 3) points; lo..hi holds every counted point that is not an
    outlier. counted: the points the percentiles are taken over (None: all), e.g. the vertices
    of faces, so that loose points, however many, neither set the box nor push the surface out
    of it (they are not drawn; the mask marks the ones outside the box as outliers too)."""
    p = np.asarray(positions, np.float64)
    base = p if counted is None or not np.any(counted) else p[counted]
    lo, hi = np.percentile(base, [OUTLIER_PERCENTILE, 100 - OUTLIER_PERCENTILE], axis=0)
    size = float(np.max(hi - lo))
    far = ((p < lo - size) | (p > hi + size)).any(axis=1)
    keep = ~far if counted is None or not np.any(counted) else (~far & counted)
    inner = p[keep]
    return inner.min(0), inner.max(0), far


def pixel_rays(view, projection, width, height, pixels):
    """Camera rays through pixels (N, 2), origin top-left: (origins, directions) in world space,
    from the near to the far plane (perspective or orthographic, OpenGL clip conventions)."""
    inv = np.linalg.inv(np.asarray(projection, np.float64) @ np.asarray(view, np.float64))
    x = 2.0 * pixels[:, 0] / width - 1.0
    y = 1.0 - 2.0 * pixels[:, 1] / height
    ends = []
    for z in (-1.0, 1.0):
        c = np.stack([x, y, np.full_like(x, z), np.ones_like(x)], axis=1) @ inv.T
        ends.append(c[:, :3] / c[:, 3:4])
    return ends[0], ends[1] - ends[0]


def vertex_normals(positions, triangles):
    """Area-weighted unit vertex normals (zero for a vertex of no triangle)."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(triangles, np.int64)
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    # bincount, not np.add.at: 0.34 s instead of 1.46 s for 1M triangles
    out = np.stack([sum(np.bincount(t[:, k], weights=n[:, c], minlength=len(p)) for k in range(3))
                    for c in range(3)], axis=1)
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return (out / np.where(length > 0, length, 1.0)).astype(np.float32)


def face_up(right_eye, left_eye, mouth):
    """The face's up (not normalised): from the mouth to between the eyes."""
    return (np.asarray(right_eye) + np.asarray(left_eye)) / 2 - np.asarray(mouth)


def nearest_axis(v):
    """The name of the axis (core.settings.UP_AXES) nearest to the direction v."""
    return max(UP_AXES, key=lambda n: float(np.asarray(UP_AXES[n], np.float64) @ np.asarray(v, np.float64)))


def on_axis(v):
    """Whether the direction v is a coordinate axis (as the probe's six; to float precision)."""
    v = np.asarray(v, np.float64)
    return bool(np.allclose(v, UP_AXES[nearest_axis(v)], rtol=0.0, atol=1e-6))


def same_camera(direction, up, other_direction, other_up):
    """Whether two full views are rendered by the same camera (direction and camera up equal to
    float precision): the same image."""
    return bool(np.allclose(direction, other_direction, rtol=0.0, atol=1e-6) and
                np.allclose(up, other_up, rtol=0.0, atol=1e-6))


def smoothstep(x):
    """3t^2 - 2t^3 of x clipped to 0..1, in x's own precision (float32 in, float32 out)."""
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def unique_rows(columns):
    """The distinct rows of equal-length 1-D `columns` (numbers; -0.0 equals 0.0), as
    np.unique(np.stack(columns, axis=1), axis=0, return_index=True, return_inverse=True) gives
    them: (the first row of each distinct one, in the rows' lexicographic order; every row's
    index into those). np.unique with an axis sorts the rows as records, one comparison per
    field (4 s of a 1.8M-triangle character's 28 s of LODs); here every column becomes its
    values' ranks, the ranks one int64 key, and one 1-D sort does the rest."""
    columns = [np.asarray(c).ravel() for c in columns]
    n = len(columns[0]) if columns else 0
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    key = np.zeros(n, np.int64)
    span = 1
    for col in columns:
        if col.dtype.kind in "iub":
            lo = int(col.min())
            code = col.astype(np.int64) - lo
            size = int(col.max()) - lo + 1
            if size > n:  # sparse values: their ranks instead
                values, code = np.unique(col, return_inverse=True)
                size = len(values)
        else:
            values, code = np.unique(col, return_inverse=True)
            size = len(values)
        if span * size >= 2 ** 62:  # the key would overflow: the rows so far as ranks first
            values, key = np.unique(key, return_inverse=True)
            span = len(values)
        key = key * size + code.reshape(-1)
        span *= size
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)


def _join(count, pairs):
    """Labels 0..count-1 made equal along `pairs` (int64[K, 2]): each element's label is the
    lowest index it is joined to."""
    label = np.arange(count, dtype=np.int64)
    if not len(pairs):
        return label
    a, b = pairs[:, 0], pairs[:, 1]
    while True:
        low = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        np.minimum.at(new, label, new)  # (the roots too)
        while True:  # pointer jumping to the roots
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            return label
        label = new


def flat_sides(positions, triangles, nodes):
    """The flat sides of a mesh: triangles joined across their shared (welded) edges when each
    lies in the other's plane to the positions' own float32 precision (a box's side, however
    finely cut; a curved surface, however dense, is not one). Returns int64[T]: a side's label
    (its lowest triangle) for every triangle, -1 for a triangle flat with none of its
    neighbours or without area."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(triangles, np.int64)
    w = np.asarray(nodes, np.int64)[t]
    out = np.full(len(t), -1, np.int64)
    if not len(t):
        return out
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    length = np.linalg.norm(n, axis=1)
    unit = n / np.where(length > 0, length, 1.0)[:, None]
    offset = np.einsum("ij,ij->i", unit, p[t[:, 0]])
    # a float32 coordinate is good to half a unit in its last place: a point of the plane is off
    # it by at most a few of those of the largest coordinate
    tol = 4.0 * float(np.finfo(np.float32).eps) * max(float(np.abs(p).max()), 1e-30)
    tri = np.repeat(np.arange(len(t)), 3)
    a, b = w.ravel(), np.roll(w, -1, axis=1).ravel()
    opposite = np.roll(t, -2, axis=1).ravel()  # the corner not on the edge
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((hi, lo))
    same = (lo[order][1:] == lo[order][:-1]) & (hi[order][1:] == hi[order][:-1])
    i, j = order[:-1][same], order[1:][same]
    ti, tj = tri[i], tri[j]
    ok = (length[ti] > 0) & (length[tj] > 0) & (np.einsum("ij,ij->i", unit[ti], unit[tj]) > 0)
    ok &= np.abs(np.einsum("ij,ij->i", unit[ti], p[opposite[j]]) - offset[ti]) <= tol
    ok &= np.abs(np.einsum("ij,ij->i", unit[tj], p[opposite[i]]) - offset[tj]) <= tol
    pairs = np.stack([ti[ok], tj[ok]], axis=1)
    if not len(pairs):
        return out
    members = np.unique(pairs)
    label = _join(len(members), np.searchsorted(members, pairs))
    out[members] = members[label]
    return out
