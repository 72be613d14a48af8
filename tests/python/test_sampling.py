import numpy as np
import pytest


def test_latlong(fk):
    d = fk.latlong_directions(4, 1)
    assert d.dtype == np.float32 and d.shape == (4, 3)
    np.testing.assert_allclose(d, [[0, -1, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0]], atol=1e-6)
    d = fk.latlong_directions(8, 3)
    lat = np.degrees(np.arcsin(d[:, 2]))
    np.testing.assert_allclose(sorted(set(np.round(lat, 3))), [-45, 0, 45], atol=1e-3)
    y_up = fk.latlong_directions(1, 1, up=(0, 1, 0))
    np.testing.assert_allclose(y_up, [[0, 0, 1]], atol=1e-6)


def test_geosphere_levels(fk):
    sizes = [len(fk.geosphere_directions(k)) for k in range(5)]
    assert sizes == [6, 12, 48, 192, 768]
    all_dirs = np.vstack([fk.geosphere_directions(k) for k in range(4)])
    np.testing.assert_allclose(np.linalg.norm(all_dirs, axis=1), 1, atol=1e-6)
    # no direction repeats across levels
    d = np.linalg.norm(all_dirs[:, None] - all_dirs[None], axis=2)
    assert (d + np.eye(len(all_dirs)) * 9).min() > 1e-3
    np.testing.assert_allclose(fk.geosphere_directions(0)[:2], [[0, -1, 0], [1, 0, 0]], atol=1e-6)


@pytest.mark.parametrize("call, message", [
    (lambda fk: fk.latlong_directions(0, 1), "n_long"),
    (lambda fk: fk.latlong_directions(4, 0), "n_lat"),
    (lambda fk: fk.latlong_directions(4, 1, up=(0, 0, 0)), "up"),
    (lambda fk: fk.latlong_directions(4, 1, up=(0, 1)), "up must have shape (3,)"),
    (lambda fk: fk.geosphere_directions(-1), "level"),
    (lambda fk: fk.geosphere_directions(2, up=(np.nan, 0, 1)), "up"),
])
def test_bad_sampling_arguments(fk, call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call(fk)
