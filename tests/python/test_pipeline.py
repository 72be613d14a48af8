"""End to end at module level: a synthetic character with a known face region,
many views, score_view + close + filter_groups + smooth + importance_weights.

The "detector" here is an oracle: in each view where the face looks toward the
camera it boxes the projected face region; in one view it also boxes a knee
(a false positive like the ones real cascades make on feet and collars)."""
import numpy as np

from conftest import look_at, perspective, project

UP = np.array([0, 0, 1.0])


def uv_sphere(centre, radius, n_lat=16, n_lon=24):
    pts = [(0, 0, -1.0)]
    for i in range(1, n_lat):
        th = np.pi * i / n_lat - np.pi / 2
        for j in range(n_lon):
            ph = 2 * np.pi * j / n_lon
            pts.append((np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), np.sin(th)))
    pts.append((0, 0, 1.0))
    pts = np.array(pts) * radius + centre
    tris = []
    for j in range(n_lon):  # bottom cap, rings, top cap
        tris.append((0, 1 + (j + 1) % n_lon, 1 + j))
    for i in range(n_lat - 2):
        for j in range(n_lon):
            a, b = 1 + i * n_lon + j, 1 + i * n_lon + (j + 1) % n_lon
            tris += [(a, b, b + n_lon), (a, b + n_lon, a + n_lon)]
    top = len(pts) - 1
    for j in range(n_lon):
        tris.append((top, 1 + (n_lat - 2) * n_lon + j, 1 + (n_lat - 2) * n_lon + (j + 1) % n_lon))
    return pts.astype(np.float32), np.array(tris, np.int32)


def character():
    body, btris = uv_sphere(np.array([0, 0, 0.8]), 1.0)
    body[:, :2] *= 0.25   # a tall capsule-like body, z from -0.2 to 1.8 ... squashed below
    body[:, 2] = (body[:, 2] - 0.8) * 0.8 + 0.8
    head, htris = uv_sphere(np.array([0, 0, 1.8]), 0.15)
    pos = np.vstack([body, head])
    tris = np.vstack([btris, htris + len(body)])
    is_head = np.r_[np.zeros(len(body), bool), np.ones(len(head), bool)]
    normal = (pos - np.array([0, 0, 1.8])) / 0.15
    is_face = is_head & (normal @ np.array([0, -1.0, 0]) > 0.5)
    return pos, tris, is_head, is_face


def test_face_region_wins(fk):
    pos, tris, is_head, is_face = character()
    mesh = fk.Mesh(pos, tris)
    occ = fk.Occluders(pos, tris)
    centre = (pos.min(0) + pos.max(0)) / 2
    size = 256
    proj = perspective(40, 0.1, 100)
    scores = np.zeros(mesh.vertex_count, np.float32)
    knee = np.array([0, -0.25, 0.3])
    views = fk.latlong_directions(8, 3)
    for k, d in enumerate(views):
        view = look_at(centre + 5 * d, centre, UP)
        rects = []
        if d @ np.array([0, -1, 0]) > 0.5:
            px = project(pos[is_face], view, proj, size, size)
            x0, y0 = px.min(0)
            x1, y1 = px.max(0)
            rects.append((x0, y0, x1 - x0, y1 - y0))
        if k == 0:
            kx, ky = project(knee[None], view, proj, size, size)[0]
            rects.append((kx - 15, ky - 15, 30, 30))
        if rects:
            fk.score_view(mesh, occ, view, proj, size, size, np.array(rects, np.float32), scores)

    assert scores[~is_head].max() > 0  # the knee box did score the body
    closed = fk.close(mesh, scores, iterations=1)
    filtered, info = fk.filter_groups(mesh, closed, up=UP, keep_distance=0.1)
    assert info.group_count >= 2
    assert filtered[~is_head].max() == 0, "the false positive on the knee survived"
    weights = fk.importance_weights(fk.smooth(mesh, filtered, iterations=2))
    assert weights[~is_head].max() == 0
    face, back = weights[is_face], weights[is_head & ~is_face]
    assert face.mean() > 0.3
    assert face.mean() > 3 * back.mean()
    # the most important vertex is on the face
    assert is_face[weights.argmax()]


def test_landmark_names_follow_the_detector_order():
    from facekeep.core.detectors import LANDMARKS
    from facekeep.core.results import Landmark
    assert [m.key for m in Landmark] == list(LANDMARKS) and [int(m) for m in Landmark] == list(range(len(LANDMARKS)))
