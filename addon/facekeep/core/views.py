"""Where the cameras look (no bpy): every view plan of a detection run with its constants, the
sampling levels (thesis §3.2), the head views, the close-ups around a found face, and the up-axis
probe's six cameras."""
import numpy as np

from .geometry import rotate

# Level 0 of the geosphere holds the two poles, which look straight down on the head (or up
# from the feet): directions within ~8 degrees of the up axis are dropped.
POLE_COSINE = 0.99
# Close-up offsets (yaw, pitch in degrees) around the direction the face was seen from, in
# order of use: the cascades find the samples' faces from 0 to +-45 degrees of yaw (the weakest,
# the UFO:AI female head, to +-20) and at smaller pitch (shared/assets/SOURCES.md).
REFINE_OFFSETS = ((0, 0), (25, 0), (-25, 0), (0, 20), (0, -20), (45, 0), (-45, 0), (0, 35), (0, -35))
# Head views: a ring of this many directions around the up axis, framed on the top of the model
HEAD_VIEWS = 8


def sampling_levels(fk, settings):
    """Lists of view directions, rendered level by level: one latitude/longitude grid (FIXED),
    or the geosphere's levels 0..max_level without the poles (DYNAMIC)."""
    s = settings
    if s.sampling == "FIXED":
        return [fk.latlong_directions(s.n_long, s.n_lat, up=s.up)]
    up = np.asarray(s.up, np.float32)
    out = []
    for level in range(s.max_level + 1):
        d = fk.geosphere_directions(level, up=up)
        if level == 0:  # the poles look straight down/up on the head: useless
            d = d[np.abs(d @ up) < POLE_COSINE]
        out.append(d)
    return out


def head_level(points, up, head_fraction):
    """(heights of `points` along up, the height above which the top head_fraction of the model
    lies: where a head is)."""
    h = points @ up
    return h, h.min() + (1.0 - head_fraction) * (h.max() - h.min())


# Head views frame points spread over the surface by area (surface_points): a low-poly head's
# eight vertices put a frame's centre on its crown
SURFACE_POINTS = 20000


def surface_points(positions, triangles, count=SURFACE_POINTS, seed=0):
    """`count` points spread over the triangles by area (the same points for the same mesh)."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(triangles, np.int64)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    if not np.isfinite(area).all() or area.sum() <= 0:
        return p
    rng = np.random.default_rng(seed)
    k = rng.choice(len(t), count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a[k] + u[:, None] * (b[k] - a[k]) + v[:, None] * (c[k] - a[k])


def head_directions(fk, up):
    """The head views' directions: a ring around the up axis."""
    return fk.latlong_directions(HEAD_VIEWS, 1, up=up)


def closeup_directions(face, up, count):
    """`count` close-up directions around the unit direction `face` (where the face looks, or
    the views that saw it), REFINE_OFFSETS' yaw about up and pitch about the side axis."""
    side = np.cross(up, face)
    if np.linalg.norm(side) < 1e-6:
        side = np.array([1.0, 0, 0])
    side /= np.linalg.norm(side)
    dirs = []
    for yaw, pitch in REFINE_OFFSETS[:count]:
        d = rotate(rotate(face, up, yaw), side, pitch)
        dirs.append(d / np.linalg.norm(d))
    return dirs


def probe_cameras():
    """The up-axis probe's six cameras: (direction along +-X, +-Y, +-Z, camera up); the views
    along Z look with +Y up, the others with +Z up."""
    return [(d, (0.0, 1.0, 0.0) if abs(d[2]) > 0.5 else (0.0, 0.0, 1.0)) for d in np.vstack([np.eye(3), -np.eye(3)])]
