import numpy as np
import pytest

from conftest import ALT2, LBP, ROOT

# The fixture's face, checked by eye: eyes at y ~ 255, mouth ~ 325, chin ~ 360.
FACE_CENTRE = np.array([257.0, 290.0])


def on_face(boxes, centre=FACE_CENTRE):
    centres = boxes[:, :2] + boxes[:, 2:4] / 2
    return (np.abs(centres - centre) < [40, 45]).all(axis=1) & (boxes[:, 2] > 60) & (boxes[:, 2] < 200)


def test_real_render_face_is_found(fk, face_image):
    det = fk.FaceDetector([ALT2, LBP])
    found = det.detect(face_image)
    boxes = found.boxes
    assert len(found) == len(boxes) and boxes.dtype == np.float32 and boxes.shape[1] == 5
    assert len(boxes) >= 2
    assert on_face(boxes).all(), boxes
    assert (boxes[:, 4] >= 3).all()  # neighbour counts >= min_neighbors
    assert set(found.cascade.tolist()) == {0, 1} and found.cascade.dtype == np.int32
    assert det.cascade_files == [ALT2, LBP]


@pytest.mark.parametrize("convert", [
    lambda im: im.mean(axis=2).astype(np.uint8),                      # gray
    lambda im: np.dstack([im, np.full(im.shape[:2], 255, np.uint8)]),  # RGBA
    lambda im: im.astype(np.float32) / 255.0,                         # float RGB
    lambda im: (im.astype(np.float64) / 255.0)[:, :, :1],             # float64, 1 channel
    lambda im: im[:, ::-1],                                           # not C-contiguous, mirrored
])
def test_image_layouts(fk, face_image, convert):
    det = fk.FaceDetector([ALT2])
    boxes = det.detect(convert(face_image)).boxes
    assert len(boxes) >= 1
    # the face is near the image's vertical midline, so a mirrored image has it there too
    mirrored_centre = np.array([512 - FACE_CENTRE[0], FACE_CENTRE[1]])
    assert on_face(boxes, FACE_CENTRE).all() and on_face(boxes, mirrored_centre).all(), boxes


def test_downsampled_detection_scales_boxes_back(fk, face_image):
    boxes = fk.FaceDetector([ALT2], max_side=256).detect(face_image).boxes
    assert len(boxes) >= 1 and on_face(boxes).all(), boxes


def test_upside_down_image_finds_nothing_until_rotated(fk, face_image):
    flipped = np.ascontiguousarray(face_image[::-1])  # Blender's bottom-row-first order
    det = fk.FaceDetector([ALT2, LBP])
    assert len(det.detect(flipped)) == 0
    found = det.detect(flipped, rotations=[180])
    assert len(found.boxes) > 0 and (found.angle == 180).all()
    # the face of the flipped image is at y = 512 - 290
    assert on_face(found.boxes, np.array([FACE_CENTRE[0], 512 - FACE_CENTRE[1]])).all()


def test_blank_image_has_no_face(fk):
    det = fk.FaceDetector([ALT2, LBP])
    assert det.detect(np.zeros((128, 128), np.uint8)).boxes.shape == (0, 5)


@pytest.mark.parametrize("kwargs, message", [
    (dict(cascade_files=["/no/such/cascade.xml"]), "/no/such/cascade.xml"),
    (dict(cascade_files=[]), "cascade_files is empty"),
    (dict(cascade_files=[ALT2], scale_factor=1.0), "scale_factor"),
    (dict(cascade_files=[ALT2], min_neighbors=-1), "min_neighbors"),
    (dict(cascade_files=[ALT2], min_size=50, max_size=20), "max_size"),
    (dict(cascade_files=[ALT2], confidence="loud"), "confidence"),
])
def test_bad_detector_arguments(fk, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fk.FaceDetector(**kwargs)


def test_file_that_is_not_a_cascade(fk, tmp_path):
    junk = tmp_path / "junk.xml"
    junk.write_text("this is not xml")
    with pytest.raises(ValueError, match="junk.xml"):
        fk.FaceDetector([str(junk)])


@pytest.mark.parametrize("image, message", [
    (np.zeros((0, 10), np.uint8), "empty"),
    (np.zeros((10, 10, 2), np.uint8), "channels"),
    (np.zeros(10, np.uint8), "2-D"),
    (np.zeros((10, 10), np.complex64), "dtype"),
    (np.zeros((10, 10), np.int16), "dtype"),
    ("not an image", "dtype"),
])
def test_bad_images(fk, image, message):
    det = fk.FaceDetector([ALT2])
    with pytest.raises(ValueError, match=message):
        det.detect(image)
    with pytest.raises(ValueError, match="rotations"):
        det.detect(np.zeros((10, 10), np.uint8), rotations=[np.nan])


MODELS = ROOT / "addon" / "facekeep" / "models"
BACK = str(MODELS / "face_detection_back_256x256_barracuda.onnx")


def test_blazeface_binding_contract(fk, face_image):
    """What the binding adds (tests/native/test_blazeface.cpp owns decoding and NMS):
    Detections with landmarks float32[R, 6, 2]; the cascades' landmarks are NaN."""
    det = fk.BlazeFace(BACK)
    assert det.input_size == 256 and det.model_file == BACK
    found = det.detect(face_image)
    assert len(found) == 1 and found.boxes.shape == (1, 5) and 0.5 < found.boxes[0, 4] <= 1
    assert found.landmarks.dtype == np.float32 and found.landmarks.shape == (1, 6, 2)
    eyes_y = found.landmarks[0, :2, 1]
    assert (eyes_y < found.landmarks[0, 3, 1]).all()  # the eyes above the mouth
    assert (found.cascade == 0).all()
    cascades = fk.FaceDetector([ALT2]).detect(face_image)
    assert cascades.landmarks.shape == (len(cascades), 6, 2) and np.isnan(cascades.landmarks).all()
    assert len(det.detect(np.zeros((64, 64), np.uint8))) == 0


def test_blazeface_refuses_other_files(fk, tmp_path):
    other = tmp_path / "model.onnx"
    other.write_bytes(b"\x08\x07" + bytes(1000))
    with pytest.raises(ValueError, match="not a BlazeFace model FaceKeep knows"):
        fk.BlazeFace(str(other))
    with pytest.raises(ValueError, match="score_threshold"):
        fk.BlazeFace(BACK, score_threshold=-1)


def test_hybrid_closeups_search_only_large_faces(fk, face_image):
    """HYBRID's close-ups run the cascades only for faces of at least CLOSEUP_MIN_FACE of the
    image side (a close-up frames the found face); the sampling views run BlazeFace alone, and
    CASCADES (the thesis) searches every scale everywhere."""
    from facekeep.core import detectors
    from facekeep.core.settings import Settings
    hybrid = detectors.Sources(fk, Settings(detector="HYBRID"))
    if not any(isinstance(det, fk.BlazeFace) for _, det in hybrid.parts):
        pytest.skip("BlazeFace model not fetched")
    assert not any(isinstance(det, fk.FaceDetector) for _, det in hybrid.parts)
    wrapped = [det for _, det in hybrid.closeup.parts if isinstance(det, detectors.LargeFaces)]
    assert len(wrapped) == 1
    # the fixture's face is ~140 px of 512: found at a quarter of 512 (128 px), not at 0.3 (154 px)
    found = hybrid.closeup.detect(face_image)
    cascade_boxes = found.boxes[found.cascade < len(Settings().cascades)]
    assert len(cascade_boxes) >= 1 and (cascade_boxes[:, 2] >= 128).all() and on_face(cascade_boxes).all()
    # the same face at half the size (~70 px) in a 512 px image: under a quarter of it
    small = np.empty_like(face_image)
    small[:] = face_image[0, 0]
    small[128:384, 128:384] = face_image[::2, ::2]
    found = wrapped[0].detect(small)
    assert len(found.boxes) == 0
    assert len(fk.FaceDetector(Settings().cascade_paths()).detect(small).boxes) >= 1  # every scale: found
    thesis = detectors.Sources(fk, Settings(detector="CASCADES"))
    assert thesis.closeup is thesis


def test_hybrid_closeups_run_the_short_range_model(fk):
    """A close-up's face fills the frame: HYBRID runs BlazeFace FRONT there (with the cascades),
    not BACK, which the sampling views and the up-axis probe (landmark_detector) keep; with BACK
    alone, BACK stays in the close-ups."""
    from facekeep.core import detectors
    from facekeep.core.settings import Settings
    both = detectors.Sources(fk, Settings(detector="HYBRID", cnn_model="BOTH"))
    cnn = lambda parts: sorted(both.names[first] for first, det in parts if isinstance(det, fk.BlazeFace))  # noqa: E731
    if cnn(both.parts) != ["blazeface-back", "blazeface-front"]:
        pytest.skip("BlazeFace models not fetched")
    assert cnn(both.closeup.parts) == ["blazeface-front"]
    assert cnn(both.landmark_detector.parts) == ["blazeface-back", "blazeface-front"]
    back = detectors.Sources(fk, Settings(detector="HYBRID", cnn_model="BACK"))
    assert [back.names[f] for f, det in back.closeup.parts if isinstance(det, fk.BlazeFace)] == ["blazeface-back"]


def test_detectors_load_in_the_background_and_a_bad_file_is_reported_at_first_use(fk, tmp_path):
    """Sources loads its detectors on a second thread; the first use waits for all of them, and
    a cascade that does not load is a FaceKeepError naming it (before any image is detected),
    every time it is asked again."""
    from facekeep.core import detectors
    from facekeep.core.errors import FaceKeepError
    from facekeep.core.settings import Settings
    junk = tmp_path / "junk.xml"
    junk.write_text("this is not xml")
    sources = detectors.Sources(fk, Settings(detector="CASCADES", cascades=(str(junk),)))
    assert sources.names == ["junk.xml"]  # known at once: the reports name the sources
    for _ in range(2):
        with pytest.raises(FaceKeepError, match="junk.xml"):
            sources.detect(np.zeros((64, 64, 3), np.uint8))
    good = detectors.Sources(fk, Settings(detector="CASCADES"))
    assert [type(det) for _, det in good.parts] == [fk.FaceDetector] and good.closeup is good


def same_found(a, b):
    return (np.array_equal(a.boxes, b.boxes) and np.array_equal(a.cascade, b.cascade)
            and np.array_equal(a.landmarks, b.landmarks, equal_nan=True))


@pytest.mark.parametrize("detector", ["HYBRID", "CASCADES"])
def test_images_are_searched_two_at_a_time_with_the_same_results(fk, face_image, detector, monkeypatch):
    """detect_images: two images at once, the second by second copies of the detectors on the
    helper thread; every image's result is what detect() alone gives, in order (an odd count
    too), for the views, the close-ups and the probe's landmark detector."""
    from facekeep.core import detectors
    from facekeep.core.settings import Settings
    monkeypatch.setattr(detectors, "PAIRS", True)  # (also on a one-core machine)
    sources = detectors.Sources(fk, Settings(detector=detector))
    turned = [np.ascontiguousarray(np.rot90(face_image, k)) for k in range(4)]
    images = [face_image, np.zeros_like(face_image), turned[2], turned[1], face_image[::2, ::2]]
    candidates = [sources, sources.closeup] + ([sources.landmark_detector] if detector == "HYBRID" else [])
    for det in candidates:
        twin = det._twin_parts()
        assert twin is not None and len(twin) == len(det.parts)
        assert all(a is not b and type(a) is type(b) for (_, a), (_, b) in zip(det.parts, twin))
        alone = [det.detect(image) for image in images]
        assert len(alone[0].boxes) >= 1 and len(alone[1].boxes) == 0
        for count in (1, 2, 5):
            together = detectors.detect_images(det, images[:count])
            assert len(together) == count and all(same_found(a, b) for a, b in zip(alone, together))


def test_an_error_of_either_image_of_a_pair_is_raised(fk, face_image, monkeypatch):
    """A failure on the helper thread (or on the caller's) reaches the caller, after both
    images of the pair are done."""
    from facekeep.core import detectors
    from facekeep.core.settings import Settings
    monkeypatch.setattr(detectors, "PAIRS", True)
    sources = detectors.Sources(fk, Settings(detector="CASCADES"))
    bad = np.zeros((0, 5, 3), np.uint8)  # an empty image: the native detector refuses it
    for pair in ([face_image, bad], [bad, face_image]):
        with pytest.raises(ValueError):
            sources.detect_many(pair)
    assert len(sources.detect_many([face_image, face_image])) == 2  # and the next pair works


def test_a_detector_without_detect_many_is_asked_image_by_image():
    from facekeep.core import detectors

    class One:
        def __init__(self):
            self.seen = []

        def detect(self, image):
            self.seen.append(image)
            return image * 2

    one = One()
    assert detectors.detect_images(one, [1, 2, 3]) == [2, 4, 6] and one.seen == [1, 2, 3]
