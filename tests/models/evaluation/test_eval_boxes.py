"""Box area, IoU (hand-worked values, exclusive ends) and greedy NMS vs brute force."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from models.evaluation.boxes import box_area, iou, iou_matrix, nms


def test_area_uses_exclusive_ends():
    assert box_area([0, 0, 10, 10]) == 100
    assert box_area([3, 3, 4, 4]) == 1  # a single pixel
    assert box_area([5, 5, 5, 9]) == 0  # empty
    assert box_area([5, 5, 2, 9]) == 0  # inverted counts as empty
    np.testing.assert_array_equal(box_area(np.zeros((2, 3, 4))), np.zeros((2, 3)))


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [
        ([0, 0, 10, 10], [5, 0, 15, 10], 50 / 150),  # half overlap: 50 / (100 + 100 - 50)
        ([0, 0, 10, 10], [10, 0, 20, 10], 0.0),  # touching edges share no pixel
        ([0, 0, 10, 10], [9, 0, 19, 10], 10 / 190),  # one shared column
        ([0, 0, 10, 10], [0, 0, 5, 5], 25 / 100),  # contained
        ([0, 0, 10, 10], [0, 0, 10, 10], 1.0),
        ([0, 0, 10, 10], [2, 3, 12, 13], 56 / 144),  # 8 x 7 overlap
        ([0, 0, 0, 0], [0, 0, 0, 0], 0.0),  # empty boxes: IoU 0, not NaN
    ],
)
def test_iou_hand_worked(a, b, expected):
    assert iou(a, b) == pytest.approx(expected)
    assert iou(b, a) == pytest.approx(expected)


def test_iou_broadcasts_and_rejects_bad_shape():
    a = np.array([[0, 0, 10, 10], [5, 0, 15, 10]])
    np.testing.assert_allclose(iou(a, [0, 0, 10, 10]), [1.0, 1 / 3])
    with pytest.raises(ValueError):
        iou([0, 0, 1], [0, 0, 1, 1])


def _random_boxes(rng, n):
    xy = rng.integers(0, 50, size=(n, 2))
    wh = rng.integers(1, 30, size=(n, 2))
    return np.hstack([xy, xy + wh]).astype(float)


def test_iou_matrix_matches_elementwise(rng):
    a, b = _random_boxes(rng, 7), _random_boxes(rng, 5)
    m = iou_matrix(a, b)
    assert m.shape == (7, 5)
    for i in range(7):
        for j in range(5):
            assert m[i, j] == pytest.approx(float(iou(a[i], b[j])))
    np.testing.assert_allclose(iou_matrix(b, a), m.T)
    assert iou_matrix(np.zeros((0, 4)), b).shape == (0, 5)


def _nms_brute_force(boxes, scores, threshold):
    """Reference: visit by decreasing score, keep a box if no kept box overlaps it > thr."""
    order = sorted(range(len(scores)), key=lambda k: (-scores[k], k))
    kept = []
    for k in order:
        x0, y0, x1, y1 = boxes[k]
        ok = True
        for q in kept:
            a0, b0, a1, b1 = boxes[q]
            iw = max(0.0, min(x1, a1) - max(x0, a0))
            ih = max(0.0, min(y1, b1) - max(y0, b0))
            inter = iw * ih
            union = (x1 - x0) * (y1 - y0) + (a1 - a0) * (b1 - b0) - inter
            if union > 0 and inter / union > threshold:
                ok = False
                break
        if ok:
            kept.append(k)
    return kept


@pytest.mark.parametrize("threshold", [0.0, 0.3, 0.5, 0.7])
def test_nms_matches_brute_force(rng, threshold):
    for _ in range(20):
        n = int(rng.integers(0, 40))
        boxes = _random_boxes(rng, n)
        scores = np.round(rng.random(n), 1)  # ties on purpose
        kept = nms(boxes, scores, threshold)
        assert kept.dtype == np.intp
        assert kept.tolist() == _nms_brute_force(boxes.tolist(), scores.tolist(), threshold)


def test_nms_max_kept_is_the_head_of_the_full_result(rng):
    boxes = _random_boxes(rng, 200)
    scores = np.round(rng.random(200), 2)
    full = nms(boxes, scores, 0.3)
    for max_kept in (0, 1, 7, len(full), len(full) + 5):
        assert nms(boxes, scores, 0.3, max_kept=max_kept).tolist() == full[:max_kept].tolist()
    with pytest.raises(ValueError, match="max_kept"):
        nms(boxes, scores, 0.3, max_kept=-1)


def test_nms_matches_opencv(rng):
    # OpenCV's NMSBoxes takes (x, y, w, h) and float32 scores >= its score threshold;
    # scores given as their ranks keep the order exact (ties broken by input order).
    boxes = rng.uniform(0, 300, (3000, 2))
    boxes = np.hstack([boxes, boxes + rng.uniform(5, 40, (3000, 2))])
    scores = rng.standard_normal(3000)
    ranks = np.empty(3000, dtype=np.float32)
    ranks[np.argsort(-scores, kind="stable")] = np.arange(3000, 0, -1)
    for threshold in (0.1, 0.5, 0.8):
        reference = cv2.dnn.NMSBoxes(
            np.hstack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]]), ranks, 0.0, threshold
        )
        assert nms(boxes, scores, threshold).tolist() == np.ravel(reference).tolist()


def test_nms_hand_example():
    boxes = [[0, 0, 10, 10], [1, 0, 11, 10], [20, 20, 30, 30], [5, 0, 15, 10]]
    scores = [0.9, 0.8, 0.7, 0.95]
    # 3 (0.95) kept; 0 vs 3: IoU 1/3 -> kept; 1 vs 0: IoU 90/110 -> suppressed; 2 kept
    assert nms(boxes, scores, 0.5).tolist() == [3, 0, 2]
    with pytest.raises(ValueError):
        nms(boxes, scores[:2])
