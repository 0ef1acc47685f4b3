"""The paper's cropped-and-scaled test protocol (models.detection.cropped)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from models.detection.cropped import CROP_SIZE, cropped_tests, evaluate_cropped
from models.detection.detector import view_group
from models.detection.hough import Detection
from models.detection.training import LabelledImage

CLASSES = ("chair", "monitor")


def _scan() -> LabelledImage:
    """A 300 x 400 image with: chair A (56 x 56 px, fit factor 0.5), chair B beside it
    at the same scale, chair C twice as large, a monitor and a 6 px chair."""
    rng = np.random.default_rng(0)
    boxes = np.array(
        [
            [100, 100, 156, 156],  # A
            [170, 110, 226, 166],  # B, same scale, 14 px right of A
            [40, 160, 152, 272],  # C, 112 px: factor 0.25
            [240, 40, 268, 68],  # monitor, 28 px: factor 1
            [300, 250, 306, 256],  # too small: no crop of its own (an ignore region)
        ],
        dtype=np.float64,
    )
    return LabelledImage(
        name="hand",
        image=rng.random((300, 400), dtype=np.float32),
        boxes=boxes,
        labels=np.array([1, 1, 1, 2, 1]),
        views=np.full(5, -1),
    )


def test_crops_are_the_scan_scaled_for_each_object():
    item = _scan()
    tests = cropped_tests([item], CLASSES, rng=0)
    # One crop per object of at least 10 x 10 px, in object order.
    assert [t.label for t in tests] == [1, 1, 1, 2]
    for test, box in zip(tests, item.boxes[:4], strict=True):
        factor = min(28 / (box[3] - box[1]), 56 / (box[2] - box[0]))
        scaled = cv2.resize(
            item.image,
            (round(400 * factor), round(300 * factor)),
            interpolation=cv2.INTER_AREA if factor < 1 else cv2.INTER_LINEAR,
        )
        assert test.image.shape[0] <= CROP_SIZE and test.image.shape[1] <= CROP_SIZE
        # The crop is a window of the scaled scan, at the offset its region says.
        x0, y0 = (int(round(v * factor)) for v in test.region[:2])
        window = scaled[y0 : y0 + test.image.shape[0], x0 : x0 + test.image.shape[1]]
        np.testing.assert_allclose(test.image, window, atol=1e-5)
        # The object lies wholly inside its crop (jitter 20 < 64 - 56 / 2).
        inside = test.transform.to_target(box)
        assert inside[0] >= 0 and inside[1] >= 0
        assert inside[2] <= test.image.shape[1] + 1e-9 and inside[3] <= test.image.shape[0] + 1e-9


def test_crop_is_centred_on_its_object_without_jitter():
    item = _scan()
    for test, box in zip(cropped_tests([item], CLASSES, jitter=0), item.boxes[:2], strict=False):
        centre = test.transform.to_target(box)
        # A and B are far from the border of their scaled scans: exactly centred.
        assert (centre[0] + centre[2]) / 2 == pytest.approx(CROP_SIZE / 2, abs=0.5)
        assert (centre[1] + centre[3]) / 2 == pytest.approx(CROP_SIZE / 2, abs=0.5)


def test_crop_truths_same_scale_regular_other_scales_ignored():
    item = _scan()
    tests = cropped_tests([item], CLASSES, rng=0)
    a = tests[0]
    by_box = {tuple(t["box"]): t["difficult"] for t in a.truth}
    # A itself and B (same scale, wholly inside A's crop) are truths; C (half the
    # scale) overlaps the crop but is an ignore region; boxes are whole (not clipped
    # to the crop); the monitor is not a chair truth.
    assert a.region[2] < 300  # the 6 px chair is outside A's crop
    assert by_box == {
        (100.0, 100.0, 156.0, 156.0): False,
        (170.0, 110.0, 226.0, 166.0): False,
        (40.0, 160.0, 152.0, 272.0): True,
    }
    assert all(t["label"] == "chair" for t in a.truth)
    # C's crop (the whole scan scaled by 1/4) holds every chair: C the truth, the
    # rest, A and B at twice its scale and the 6 px chair, ignore regions.
    c = {tuple(t["box"]): t["difficult"] for t in tests[2].truth}
    assert c == {
        (100.0, 100.0, 156.0, 156.0): True,
        (170.0, 110.0, 226.0, 166.0): True,
        (40.0, 160.0, 152.0, 272.0): False,
        (300.0, 250.0, 306.0, 256.0): True,
    }
    # The monitor's crop has the monitor alone (factor 1: a 128 px window).
    monitor = tests[3]
    assert [t["box"] for t in monitor.truth] == [[240.0, 40.0, 268.0, 68.0]]
    assert monitor.image.shape == (CROP_SIZE, CROP_SIZE)


def test_crop_placement_is_seeded():
    item = _scan()
    regions = [t.region for t in cropped_tests([item], CLASSES, rng=3)]
    again = [t.region for t in cropped_tests([item], CLASSES, rng=3)]
    other = [t.region for t in cropped_tests([item], CLASSES, rng=4)]
    np.testing.assert_array_equal(regions, again)
    assert not np.array_equal(regions, other)
    with pytest.raises(ValueError, match="jitter"):
        cropped_tests([item], CLASSES, jitter=-1)


class _Oracle:
    """Answers each crop, in order, with one box per object of the crop's class at
    the true place (in crop pixels) moved down by ``shift`` object heights, and a
    better-scoring box of the other class on it (which must not count). With
    ``n_views`` (of 12 annotated views) it is a multiview detector reporting each box
    with its truth's view group."""

    classes = CLASSES
    source_views = 12
    height_gates = None  # no floor to fit

    def __init__(self, item, shift: float = 0.0, n_views: int | None = None):
        views = None if n_views is None else [view_group(item.views, 12, n_views)]
        self.tests = iter(cropped_tests([item], CLASSES, rng=0, views=views))
        self.shift, self.n_views = shift, n_views
        self.thresholds, self.caps, self.views, self.scans = [], [], [], []

    def run_settings(self, reclassify=True, calibrated=True, **overrides) -> dict:
        # One stage, never calibrated.
        threshold = float(overrides["threshold"])
        return {"threshold": threshold, "reclassify": False, "calibrated": False}

    def detect(self, image, depth, floor=None, reclassify=True, to_image=None, **overrides):
        assert overrides["scales"] == (1.0,) and floor is None
        self.thresholds.append(overrides["threshold"])
        self.caps.append(overrides.get("max_detections", "the detector's"))
        test = next(self.tests)
        self.scans.append((depth, to_image, test.transform))
        np.testing.assert_array_equal(image, test.image)
        found, self.views = [], []
        for k, truth in enumerate(test.truth):
            if truth["difficult"]:
                continue
            box = test.transform.to_target(np.asarray(truth["box"]))
            box = box + self.shift * (box[3] - box[1]) * np.array([0, 1, 0, 1])
            found.append(Detection(label=test.label, score=1.0 - 0.1 * k, box=box, scale=1.0))
            found.append(Detection(label=3 - test.label, score=2.0, box=box, scale=1.0))
            self.views += [truth["view"]] * 2
        return found

    def detections_json(self, detections):
        return [
            {"label": CLASSES[d.label - 1], "view": view, "score": d.score, "box": list(d.box)}
            for d, view in zip(detections, self.views, strict=True)
        ]


def test_evaluate_cropped_maps_boxes_back_to_the_scan():
    item = _scan()
    perfect = evaluate_cropped(_Oracle(item, 0.0), [item])
    assert perfect["classes"]["chair"]["ap"] == pytest.approx(1.0)
    assert perfect["classes"]["monitor"]["ap"] == pytest.approx(1.0)
    assert perfect["protocol"]["crops"] == {"chair": 3, "monitor": 1}
    assert (perfect["protocol"]["size"], perfect["protocol"]["jitter"]) == (CROP_SIZE, 20)
    # Boxes two heights down overlap no truth: every detection is a false positive.
    missed = evaluate_cropped(_Oracle(item, 2.0), [item])
    assert missed["classes"]["chair"]["ap"] == 0.0
    assert missed["classes"]["monitor"]["ap"] == 0.0


def test_evaluate_cropped_scores_every_peak_unless_told():
    item = _scan()
    oracle = _Oracle(item, 0.0)
    report = evaluate_cropped(oracle, [item])
    assert oracle.thresholds == [-np.inf] * 4 and report["protocol"]["threshold"] == -np.inf
    assert oracle.caps == [None] * 4  # not cut at the detector's max_detections
    oracle = _Oracle(item, 0.0)
    evaluate_cropped(oracle, [item], threshold=0.5)
    assert oracle.thresholds == [0.5] * 4
    with pytest.raises(ValueError, match="scale 1"):
        evaluate_cropped(_Oracle(item, 0.0), [item], scales=(1.0, 0.5))


def test_evaluate_cropped_groups_truth_views_like_the_detector():
    item = _scan()
    item.views = np.array([0, 7, 11, 3, 0])  # groups of 6 views: 0, 1, 1, 0, 0
    report = evaluate_cropped(_Oracle(item, n_views=2), [item])
    views = report["classes"]["chair"]["views"]
    # Chair crops: A's and B's hold A (group 0) and B (group 1); C's holds C (group 1).
    assert (views["0"]["n_truth"], views["1"]["n_truth"]) == (2, 3)
    assert views["0"]["ap"] == pytest.approx(1.0) and views["1"]["ap"] == pytest.approx(1.0)


def test_gated_crops_give_the_detector_the_scan_and_where_the_crop_lies():
    item = _scan()
    item.depth = np.full(item.image.shape, 3.0, dtype=np.float32)
    oracle = _Oracle(item)
    plain = evaluate_cropped(oracle, [item])
    assert plain["protocol"]["name"] == "cropped"
    assert all(depth is None and to_image is None for depth, to_image, _ in oracle.scans)
    oracle = _Oracle(item)
    gated = evaluate_cropped(oracle, [item], gated=True)
    assert gated["protocol"]["name"] == "cropped_gated"
    assert len(oracle.scans) == 4
    for depth, to_image, transform in oracle.scans:
        assert depth is item.depth and to_image == transform
