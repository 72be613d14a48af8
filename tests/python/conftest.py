"""Shared fixtures: the built module, the real-face image, small meshes and cameras."""
import os
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
# the add-on as built here, or another copy of it (FACEKEEP_ADDON_PARENT: the folder holding
# facekeep/, e.g. build-release/stage, the release build's cores)
sys.path.insert(0, os.environ.get("FACEKEEP_ADDON_PARENT") or str(ROOT / "addon"))

from facekeep.core.images import read_bmp  # noqa: E402

CASCADES = pathlib.Path(os.environ.get("FACEKEEP_CASCADES", "/usr/share/opencv4"))
ALT2 = str(CASCADES / "haarcascades" / "haarcascade_frontalface_alt2.xml")
LBP = str(CASCADES / "lbpcascades" / "lbpcascade_frontalface_improved.xml")


@pytest.fixture(scope="session")
def fk():
    from facekeep import _native
    return _native


@pytest.fixture(scope="session")
def face_image():
    """MakeHuman head from the front, 512x512 RGB (tests/fixtures/make_face_fixture.py)."""
    return read_bmp(ROOT / "tests" / "fixtures" / "makehuman_face_512.bmp")


def grid(nx, ny, x0, x1, y0, y1, z):
    xs = np.linspace(x0, x1, nx + 1, dtype=np.float32)
    ys = np.linspace(y0, y1, ny + 1, dtype=np.float32)
    X, Y = np.meshgrid(xs, ys)
    pos = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z, np.float32)], axis=1).astype(np.float32)
    tris = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c = a + 1, a + nx + 1
            tris += [(a, b, c + 1), (a, c + 1, c)]
    return pos, np.array(tris, np.int32).reshape(-1, 3)


def look_at(eye, target, up):
    """World -> camera (camera looks down -Z, +Y up), as Blender's matrix_world.inverted()."""
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m.astype(np.float32)


def perspective(fov_deg, near, far, aspect=1.0):
    t = 1.0 / np.tan(np.radians(fov_deg) / 2)
    return np.array([[t / aspect, 0, 0, 0], [0, t, 0, 0],
                     [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
                     [0, 0, -1, 0]], np.float32)


def ortho(h, near, far):
    return np.array([[1 / h, 0, 0, 0], [0, 1 / h, 0, 0],
                     [0, 0, -2 / (far - near), -(far + near) / (far - near)], [0, 0, 0, 1]], np.float32)


def project(points, view, proj, width, height):
    """Pixel coordinates (origin top-left) of world points, the convention score_view uses."""
    p = np.c_[points, np.ones(len(points))] @ (proj.astype(np.float64) @ view).T
    ndc = p[:, :3] / p[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) / 2 * width, (1 - ndc[:, 1]) / 2 * height]
