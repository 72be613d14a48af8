"""Seeded random calls of facekeep._native, each case run in a child process (not a test itself).

    python3 tests/python/fuzz_native.py SUITE SEED COUNT

runs COUNT cases of SUITE ("cascades": random edits of Debian's cascade files, loaded and run
on the face fixture; "api": random arguments to every binding) and prints one line per case:
`case N ok|ValueError|TypeError|IndexError|<other exception name>`. A case that kills the
process (a signal) or hangs leaves its number as the last line started, which is how the
driver (test_fuzz.py) finds it. Every case is a pure function of (SUITE, SEED, N).
"""
import os
import re
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("FACEKEEP_ADDON_DIR", os.path.join(HERE, "..", "..", "addon")))

CASCADE_DIR = os.environ.get("FACEKEEP_CASCADES", "/usr/share/opencv4")
CASCADES = ["haarcascades/haarcascade_frontalface_alt2.xml", "haarcascades/haarcascade_frontalface_default.xml",
            "lbpcascades/lbpcascade_frontalface_improved.xml", "haarcascades/haarcascade_eye_tree_eyeglasses.xml"]
NUMBER = re.compile(rb"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")
EXTREMES = [b"2147483647", b"-2147483648", b"-1", b"0", b"1", b"99999", b"1e38", b"-1e38", b"nan", b"inf",
            b"4294967295", b"0.5", b"-0."]
ALLOWED = ("ValueError", "TypeError", "IndexError")
MODEL = os.path.join(HERE, "..", "..", "addon", "facekeep", "models", "face_detection_front_128x128_barracuda.onnx")


def mutate_cascade(data, rng):
    """1-3 edits: a number replaced by an extreme or a nearby value, a line dropped or doubled."""
    for _ in range(int(rng.integers(1, 4))):
        kind = rng.random()
        if kind < 0.75:
            spans = [m.span() for m in NUMBER.finditer(data)]
            a, b = spans[int(rng.integers(len(spans)))]
            if rng.random() < 0.6:
                new = EXTREMES[int(rng.integers(len(EXTREMES)))]
            else:
                try:
                    v = float(data[a:b])
                except ValueError:
                    v = 0.0
                new = str(int(v) + int(rng.integers(-40, 41))).encode()
            data = data[:a] + new + data[b:]
        else:
            lines = data.split(b"\n")
            i = int(rng.integers(len(lines)))
            lines[i:i + 1] = [] if kind < 0.88 else [lines[i], lines[i]]
            data = b"\n".join(lines)
    return data


def cascade_case(fk, rng, image, originals, tmp):
    name = CASCADES[int(rng.integers(len(CASCADES)))]
    path = os.path.join(tmp, "edited.xml")
    with open(path, "wb") as f:
        f.write(mutate_cascade(originals[name], rng))
    det = fk.FaceDetector([path], max_side=int(rng.choice([0, 128])))
    det.detect(image, rotations=[15.0] if rng.random() < 0.2 else None)


def _value(rng):
    """A random argument: a number, an array of some shape and dtype with nasty values, or junk."""
    r = rng.random()
    if r < 0.3:
        return [0, -1, 1, 3, 2 ** 31 - 1, -2 ** 31, 10 ** 9, 1e-30, 1e38, float("nan"), float("inf")][int(rng.integers(11))]
    if r < 0.85:
        shape = [(0,), (3,), (5,), (4, 4), (0, 3), (6, 3), (3, 3), (2, 4), (2, 5), (16, 16, 3), (1, 1)][int(rng.integers(11))]
        dtype = [np.float32, np.float64, np.int64, np.int32, np.uint8, np.bool_][int(rng.integers(6))]
        a = rng.normal(0, 10 ** float(rng.integers(-30, 39)), shape) if shape and np.prod(shape) else np.zeros(shape)
        if a.size and rng.random() < 0.3:
            a.flat[int(rng.integers(a.size))] = [np.nan, np.inf, -np.inf, 3e38, -1][int(rng.integers(5))]
        with np.errstate(all="ignore"):
            return a.astype(dtype)
    return [None, "x", (1, 2), [[0, 1, 2]], object()][int(rng.integers(5))]


def api_case(fk, rng, image, mesh, occ, det, bf=None):
    """One binding with random (mostly valid-shaped) arguments."""
    n = mesh.vertex_count
    scores = rng.random(n).astype(np.float32)
    if rng.random() < 0.4:
        scores[int(rng.integers(n))] = [np.nan, -1.0, np.inf, 1e38][int(rng.integers(4))]
    it = [0, 1, 5, 2 ** 31 - 1, -1, 10 ** 6][int(rng.integers(6))]
    up = [(0, 0, 1), (0, 0, 0), (np.nan, 0, 1), (1e38, 1e38, 0), _value(rng)][int(rng.integers(5))]
    view = np.eye(4, dtype=np.float32)
    view[:3, 3] = rng.normal(0, 10 ** float(rng.integers(-6, 40)), 3)
    uninit = fk.Mesh.__new__(fk.Mesh) if rng.random() < 0.1 else mesh
    calls = [
        lambda: fk.Mesh(_value(rng), _value(rng)),
        lambda: fk.Mesh(rng.normal(0, 10 ** float(rng.integers(-35, 39)), (8, 3)), [[0, 1, 2], [2, 3, 7]],
                        weld_tolerance=_value(rng)),
        lambda: fk.Occluders(_value(rng), _value(rng)),
        lambda: fk.Occluders(uninit if rng.random() < 0.5 else _value(rng)),
        lambda: occ.occluded(_value(rng), _value(rng)),
        lambda: fk.Occluders.__new__(fk.Occluders).occluded((0, 0, 0), (1, 1, 1)),
        lambda: uninit.neighbors(int(rng.integers(-2, n + 2))),
        lambda: (uninit.bounds(), uninit.weld_map, uninit.component_count(), uninit.diagonal),
        lambda: uninit.component_labels(),
        lambda: fk.latlong_directions(_value(rng), _value(rng), up=up),
        lambda: fk.geosphere_directions(_value(rng), up=up),
        lambda: fk.score_view(uninit, occ, view, _value(rng) if rng.random() < 0.5 else np.eye(4), 64, 64,
                              _value(rng), scores),
        lambda: fk.score_view(mesh, occ, view, np.eye(4), int(rng.integers(-1, 100)), 64,
                              np.array([[0, 0, 64, 64]], np.float32), scores),
        lambda: fk.dilate(uninit, scores, iterations=it),
        lambda: fk.erode(mesh, scores if rng.random() < 0.5 else _value(rng), iterations=it),
        lambda: fk.close(mesh, scores, iterations=it),
        lambda: fk.smooth(mesh, scores, iterations=it, factor=_value(rng)),
        lambda: fk.label_groups(uninit, scores),
        lambda: fk.filter_groups(mesh, scores, up=up, keep_distance=_value(rng)),
        lambda: fk.geodesic_dilate(mesh, scores, radius=_value(rng)),
        lambda: fk.mirror_max(mesh, scores if rng.random() < 0.5 else _value(rng), _value(rng), _value(rng)),
        lambda: fk.decimation_weights(_value(rng), importance=_value(rng)),
        lambda: fk.importance_weights(_value(rng)),
        lambda: fk.FaceDetector([os.path.join(CASCADE_DIR, CASCADES[0])], scale_factor=_value(rng),
                                min_neighbors=_value(rng), min_size=int(rng.integers(-5, 10 ** 6)),
                                max_side=int(rng.integers(-5, 10 ** 6))),
        lambda: det.detect(_value(rng) if rng.random() < 0.7 else image, rotations=_value(rng)),
        lambda: fk.FaceDetector(_value(rng)),
        lambda: fk.BlazeFace(_value(rng) if rng.random() < 0.5 else MODEL, score_threshold=_value(rng)),
        lambda: bf.detect(_value(rng) if rng.random() < 0.7 else image) if bf else None,
        lambda: occ.intersect(_value(rng), _value(rng)),
        lambda: fk.simplify(_value(rng), _value(rng), importance=_value(rng) if rng.random() < 0.5 else None,
                            target_triangles=int(rng.integers(-2, 10)), target_error=_value(rng),
                            importance_factor=_value(rng)),
        lambda: fk.simplify(rng.normal(0, 10 ** float(rng.integers(-35, 39)), (8, 3)),
                            [[0, 1, 2], [2, 3, 7], [1, 2, 3], [0, 0, 1], [4, 5, 6], [4, 5, 6], [6, 5, 4]],
                            importance=(rng.random(8) * 2).astype(np.float32) if rng.random() < 0.5 else None,
                            target_ratio=_value(rng) if rng.random() < 0.5 else None,
                            border_weight=_value(rng) if rng.random() < 0.3 else 20.0,
                            keep_positions=bool(rng.random() < 0.5)),
    ]
    calls[int(rng.integers(len(calls)))]()


def main(suite, seed, count):
    from facekeep import _native as fk
    from facekeep.core.images import read_bmp
    image = read_bmp(os.path.join(HERE, "..", "fixtures", "makehuman_face_512.bmp"))[::4, ::4].copy()
    originals = {}
    for name in CASCADES:
        with open(os.path.join(CASCADE_DIR, name), "rb") as f:
            originals[name] = f.read()
    pos = np.random.default_rng(7).normal(0, 1, (60, 3)).astype(np.float32)
    tris = np.array([[i, (i + 1) % 60, (i + 7) % 60] for i in range(60)])
    mesh, det = fk.Mesh(pos, tris), fk.FaceDetector([os.path.join(CASCADE_DIR, CASCADES[0])])
    occ = fk.Occluders(mesh)
    bf = fk.BlazeFace(MODEL) if os.path.isfile(MODEL) else None
    with tempfile.TemporaryDirectory() as tmp:
        for case in range(int(os.environ.get("FUZZ_START", "0")), count):
            print(f"start {case}", flush=True)
            rng = np.random.default_rng([seed, case, 0 if suite == "cascades" else 1])
            try:
                if suite == "cascades":
                    cascade_case(fk, rng, image, originals, tmp)
                else:
                    api_case(fk, rng, image, mesh, occ, det, bf)
                outcome = "ok"
            except Exception as exc:  # the driver decides which exceptions are allowed
                outcome = type(exc).__name__
                if outcome not in ALLOWED:
                    outcome += ": " + str(exc).replace("\n", " ")[:200]
            print(f"case {case} {outcome}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
