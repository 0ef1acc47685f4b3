"""The HOG + linear SVM benchmark peer (bench/peers/hog_svm.py) against independent
references: skimage's HOG of cropped windows and pasted copies of a known pattern."""

from __future__ import annotations

import cv2
import numpy as np
from skimage.feature import hog

from bench.peers.hog_svm import (
    HogSvmDetector,
    aspect_box,
    hog_grid,
    score_grid,
    window_blocks,
    window_descriptor,
)
from models.evaluation.boxes import iou_matrix

CELL = 4


def _skimage_hog(window: np.ndarray, feature_vector: bool = False) -> np.ndarray:
    return hog(
        window,
        orientations=9,
        pixels_per_cell=(CELL, CELL),
        cells_per_block=(2, 2),
        block_norm="L2-Hys",
        feature_vector=feature_vector,
        channel_axis=None,
    )


def test_sliding_window_slices_the_hog_of_the_window(rng):
    image = rng.random((64, 80)).astype(np.float32)
    window, (top, left) = (16, 24), (3, 5)  # window size in pixels, top-left cell
    y0, x0 = top * CELL, left * CELL
    y1, x1 = y0 + window[0], x0 + window[1]
    blocks = window_blocks(window, CELL)
    assert blocks == (3, 5)
    grid = hog_grid(image, CELL)
    sliced = window_descriptor(grid, top, left, blocks)

    # With a one-cell margin the crop's gradients at the window border see the same
    # neighbours as in the whole image: the inner blocks are the window's.
    margin = _skimage_hog(image[y0 - CELL : y1 + CELL, x0 - CELL : x1 + CELL])
    np.testing.assert_allclose(sliced, margin[1:4, 1:6].reshape(-1), rtol=1e-5, atol=1e-6)

    # skimage zeroes the gradient across the border of an image; make the neighbours
    # across the window border symmetric so the whole-image gradient is zero there too,
    # and the sliced window must equal hog(window) itself.
    image[y0 - 1] = image[y0 + 1]
    image[y1] = image[y1 - 2]
    image[:, x0 - 1] = image[:, x0 + 1]
    image[:, x1] = image[:, x1 - 2]
    grid = hog_grid(image, CELL)
    cropped = _skimage_hog(image[y0:y1, x0:x1], feature_vector=True)
    np.testing.assert_allclose(
        window_descriptor(grid, top, left, blocks), cropped, rtol=1e-5, atol=1e-6
    )


def test_score_grid_is_the_dot_product_of_each_window(rng):
    grid = rng.random((9, 12, 2, 2, 9))
    weights = rng.normal(size=(3, 4, 2, 2, 9))
    scores = score_grid(grid, weights, bias=-0.25)
    assert scores.shape == (7, 9)
    for row, col in [(0, 0), (6, 8), (3, 2)]:
        expected = window_descriptor(grid, row, col, (3, 4)) @ weights.reshape(-1) - 0.25
        assert np.isclose(scores[row, col], expected)


def test_aspect_box_grows_the_short_side_about_the_centre():
    # 20 wide, 40 high into a 3:2 (width:height) window: 60 wide, centred on x = 20.
    assert aspect_box([10, 20, 30, 60], (32, 48)) == (-10.0, 20.0, 50.0, 60.0)
    # 90 wide, 30 high: 60 high, centred on y = 15.
    assert aspect_box([0, 0, 90, 30], (32, 48)) == (0.0, -15.0, 90.0, 45.0)


def test_a_positive_is_the_window_the_detector_slides_over_it(rng):
    # A square object in a 3:2 window: its positive is the HOG of the level window that
    # holds it unstretched, at scale 1 the window of the whole image's block grid.
    image = rng.random((80, 96)).astype(np.float32)
    detector = HogSvmDetector(("object",))
    positive = detector._positive(image, [24, 16, 56, 48], (32, 48), flip=False)
    expected = window_descriptor(hog_grid(image, CELL), 4, 4, window_blocks((32, 48), CELL))
    np.testing.assert_allclose(positive, expected, rtol=1e-5, atol=1e-6)


PATTERN_HW = (24, 36)


def _pattern() -> np.ndarray:
    """A distinctive 24 x 36 object: a bright frame with a diagonal bar."""
    h, w = PATTERN_HW
    pattern = np.zeros(PATTERN_HW, dtype=np.float32)
    pattern[:3], pattern[-3:], pattern[:, :3], pattern[:, -3:] = 1.0, 1.0, 1.0, 1.0
    for r in range(h):
        c = int(r * (w - 1) / (h - 1))
        pattern[r, max(c - 1, 0) : c + 2] = 1.0
    return pattern


def _scene(rng, n_objects: int, shape=(120, 200)):
    """Smooth noise with ``n_objects`` non-overlapping pasted copies of the pattern."""
    noise = rng.random(shape).astype(np.float32)
    image = 0.3 * cv2.GaussianBlur(noise, (0, 0), 2.0)
    h, w = PATTERN_HW
    boxes: list[list[float]] = []
    while len(boxes) < n_objects:
        y, x = int(rng.integers(0, shape[0] - h)), int(rng.integers(0, shape[1] - w))
        box = [x, y, x + w, y + h]
        if boxes and iou_matrix([box], boxes).max() > 0:
            continue
        boxes.append(box)
        image[y : y + h, x : x + w] = np.maximum(image[y : y + h, x : x + w], _pattern())
    return image, np.asarray(boxes, dtype=np.float64)


def test_finds_pasted_copies_of_a_pattern(rng):
    train = [_scene(rng, 2) for _ in range(4)]
    detector = HogSvmDetector(("pattern",), n_random_negatives=30).fit(
        [im for im, _ in train], [b for _, b in train], [np.ones(len(b)) for _, b in train], rng
    )
    assert detector.windows_ == [(32, 48)]  # aspect 1.5 at height 32
    image, truth = _scene(rng, 3)
    detections = detector.detect(image, threshold=0.0)
    assert detections, "nothing detected"
    best = np.stack([d.box for d in detections[: len(truth)]])
    overlaps = iou_matrix(truth, best)
    # The three best-scoring detections are the three copies, one each.
    assert np.all(overlaps.max(axis=1) > 0.5)
    assert sorted(overlaps.argmax(axis=1).tolist()) == [0, 1, 2]
