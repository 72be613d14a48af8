"""core/lod.py: the importance the simplifier reads, and the --lods / panel ratio parsing."""
import numpy as np
import pytest

from facekeep.core import lod

MARKS = {"right_eye": {"position": [-0.03, 0, 0]}, "left_eye": {"position": [0.03, 0, 0]},
         "nose_tip": {"position": [0, -0.02, -0.03]}, "mouth": {"position": [0, 0, -0.06]}}


def test_curve_levels():
    pts = np.array([[-0.03, 0, 0],      # on an eye: the core
                    [0.0, 0.0, 0.04],   # on the face, off the features (forehead)
                    [0.0, 0.05, -0.02],  # behind the face, outside the face group: the head
                    [0.0, 0.0, -1.0]],  # the body
                   np.float32)
    face = np.array([1.0, 1.0, 0.0, 0.0], np.float32)
    w = lod.importance(pts, face, MARKS)
    assert w[0] == pytest.approx(1.0)
    assert w[1] == pytest.approx(lod.FACE_LEVEL, abs=1e-6) or w[1] >= lod.FACE_LEVEL
    assert w[1] < 1.0
    assert 0 < w[2] <= lod.HEAD_LEVEL + 1e-6  # the head around the face, at most the head level (float32)
    assert w[3] == 0.0
    # the eyes' core never reaches beyond the face group
    assert lod.importance(pts, np.zeros(4, np.float32), MARKS).max() == 0.0


def test_core_falls_off_just_outside_its_radius():
    r = lod.CORE_RADIUS * 0.06  # MARKS' eye distance is 0.06
    out = 1.0 + lod.CORE_FALLOFF
    pts = np.array([[-0.03 - f * r, 0.0, 0.0] for f in (0.0, 0.99, 1.0 + lod.CORE_FALLOFF / 2, out * 1.01)], np.float32)
    w = lod.core_weights(pts, MARKS)
    assert w[0] == 1.0 and w[1] == 1.0
    assert w[2] == pytest.approx(0.5, abs=1e-3)  # the smoothstep's middle
    assert w[3] == 0.0
    # what the face and the head cost stays put whatever the core's factor
    assert 1 + lod.IMPORTANCE_FACTOR * lod.FACE_LEVEL == pytest.approx(lod.FACE_COST)
    assert 1 + lod.IMPORTANCE_FACTOR * lod.HEAD_LEVEL == pytest.approx(lod.HEAD_COST)


def test_without_landmarks_the_face_group_is_the_importance():
    face = np.linspace(0, 1, 5).astype(np.float32)
    pts = np.zeros((5, 3), np.float32)
    assert np.array_equal(lod.importance(pts, face, {}), face)
    assert np.array_equal(lod.importance(pts, face, {"right_eye": {"position": [0, 0, 0]}}), face)


def test_feature_region_is_fixed_by_the_eye_distance():
    pts = np.array([[-0.03, 0, 0], [-0.03 + 0.25 * 0.06 * 0.99, 0, 0], [-0.03 + 0.25 * 0.06 * 1.2, 0, 0]], np.float32)
    assert lod.feature_region(pts, MARKS).tolist() == [True, True, False]
    assert not lod.feature_region(pts, {}).any()


@pytest.mark.parametrize("text, ratios", [("0.5,0.25,0.1", (0.5, 0.25, 0.1)), (" 0.3 ", (0.3,)), ("0.1,0.5", (0.1, 0.5))])
def test_parse_ratios(text, ratios):
    assert lod.parse_ratios(text) == ratios


@pytest.mark.parametrize("text", ["", "0", "1", "0.5,x", "-0.1", "nan"])
def test_bad_ratios(text):
    with pytest.raises(ValueError):
        lod.parse_ratios(text)
