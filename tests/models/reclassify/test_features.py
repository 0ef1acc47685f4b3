"""HOG-LBP layout against scikit-image, and box windows against hand-worked crops."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
from skimage.feature import hog as skimage_hog
from skimage.feature import local_binary_pattern

from models.reclassify.features import (
    WINDOW_SHAPES,
    cell_means,
    hog_lbp,
    hog_lbp_size,
    window_features,
    window_stack,
)


def _skimage_hog_lbp(window):
    """The feature built the way a user would with scikit-image, cell by cell."""
    hog = skimage_hog(window, pixels_per_cell=(8, 8), cells_per_block=(3, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        codes = local_binary_pattern(window, P=8, R=1, method="uniform")
    rows, cols = window.shape[0] // 8, window.shape[1] // 8
    lbp = [
        np.histogram(codes[r * 8 : r * 8 + 8, c * 8 : c * 8 + 8], bins=10, range=(0, 10))[0] / 64
        for r in range(rows)
        for c in range(cols)
    ]
    return np.concatenate([hog, *lbp])


@pytest.mark.parametrize(("name", "size"), [("chair", 484), ("sofa", 615)])
def test_hog_lbp_matches_skimage_and_sizes(rng, name, size):
    shape = WINDOW_SHAPES[name]
    assert hog_lbp_size(shape) == size
    windows = (rng.random((20,) + shape) * np.pi).astype(np.float32)
    windows[:3] = np.float32(np.pi / 4) * rng.integers(0, 4, (3,) + shape)
    ours = hog_lbp(windows)
    assert ours.dtype == np.float64 and ours.shape == (20, size)
    expected = np.array([_skimage_hog_lbp(w) for w in windows])
    np.testing.assert_allclose(ours, expected, atol=1e-6)
    np.testing.assert_allclose(hog_lbp(windows[4]), ours[4])


def test_integer_box_of_window_size_is_the_crop(rng):
    image = rng.random((50, 60)).astype(np.float32)
    windows = window_stack(image, [[7, 3, 39, 35], [0, 0, 32, 32]], (32, 32))
    assert windows.dtype == np.float32 and windows.shape == (2, 32, 32)
    np.testing.assert_array_equal(windows[0], image[3:35, 7:39])
    np.testing.assert_array_equal(windows[1], image[:32, :32])


def test_box_twice_the_window_averages_2x2_blocks(rng):
    blocks = rng.random((14, 28)).astype(np.float32)
    image = np.repeat(np.repeat(blocks, 2, 0), 2, 1)  # 28 x 56, constant per 2 x 2 block
    window = window_stack(image, [[0, 0, 56, 28]], (14, 28))[0]
    np.testing.assert_array_equal(window, blocks)
    # And a 2x box placed on odd pixels straddles the blocks: hand-worked mean of 4 values.
    window = window_stack(image, [[1, 1, 5, 5]], (2, 2))[0]
    np.testing.assert_allclose(window[0, 0], image[1:3, 1:3].mean(), rtol=1e-6)


def test_fractional_box_weights_pixels_by_overlap():
    image = np.array([[1.0, 2.0, 4.0, 8.0]], np.float32)
    # Columns [0.5, 2.5) onto 2 pixels: [0.5, 1.5) -> (1 + 2) / 2, [1.5, 2.5) -> (2 + 4) / 2.
    window = window_stack(image, [[0.5, 0, 2.5, 1]], (1, 2))[0]
    np.testing.assert_allclose(window, [[1.5, 3.0]], rtol=1e-7)
    # One output pixel over [0.25, 3.0): (0.75 * 1 + 2 + 4) / 2.75.
    window = window_stack(image, [[0.25, 0, 3, 1]], (1, 1))[0]
    np.testing.assert_allclose(window, [[(0.75 + 2 + 4) / 2.75]], rtol=1e-6)


def test_same_as_cv2_inter_area_on_integer_boxes(rng):
    # Boxes that shrink, or zoom, along both axes (where cv2 is pure area averaging; a
    # box that shrinks along one axis and zooms along the other is not compared: cv2
    # then takes its zooming path along both).
    image = (rng.random((361, 361)) * np.pi).astype(np.float32)
    cases = [
        ([10, 20, 74, 84], (32, 32)),  # 2x
        ([10, 20, 74, 84], (28, 56)),
        ([10, 20, 47, 61], (32, 32)),  # non-integer shrink
        ([100, 100, 213, 171], (28, 56)),
        ([5, 7, 25, 19], (32, 32)),  # zoom
        ([5, 7, 25, 19], (28, 56)),
    ]
    for (x0, y0, x1, y1), shape in cases:
        crop = image[y0:y1, x0:x1]
        expected = cv2.resize(crop, shape[::-1], interpolation=cv2.INTER_AREA)
        ours = window_stack(image, [[x0, y0, x1, y1]], shape)[0]
        np.testing.assert_allclose(ours, expected, atol=2e-6)


def test_boxes_past_the_border_are_clipped_and_empty_ones_named(rng):
    image = rng.random((40, 50)).astype(np.float32)
    clipped = window_stack(image, [[-10, -5, 20, 30], [30, 20, 80, 60]], (16, 16))
    np.testing.assert_array_equal(
        clipped, window_stack(image, [[0, 0, 20, 30], [30, 20, 50, 40]], (16, 16))
    )
    with pytest.raises(
        ValueError, match=r"box 1 \[60.0, 0.0, 70.0, 10.0\] has no pixel inside the 40 x 50 image"
    ):
        window_stack(image, [[0, 0, 10, 10], [60, 0, 70, 10]], (8, 8))
    with pytest.raises(ValueError, match="box 0"):
        window_stack(image, [[5, 5, 5, 9]], (8, 8))  # zero width
    with pytest.raises(ValueError, match="box 0"):
        window_stack(image, [[np.nan, 0, 5, 9]], (8, 8))


def test_missing_pixels_empty_stacks_and_non_finite_windows(rng):
    image = rng.random((40, 50)).astype(np.float32)
    holes = image.copy()
    holes[0] = np.nan  # BA images have NaN where there is no return
    filled = image.copy()
    filled[0] = 0
    boxes = [[0, 0, 20, 20], [3.5, 0.5, 40, 33]]
    np.testing.assert_array_equal(
        window_stack(holes, boxes, (32, 32)), window_stack(filled, boxes, (32, 32))
    )
    empty = window_stack(image, np.zeros((0, 4)), (28, 56))
    assert empty.shape == (0, 28, 56) and hog_lbp(empty).shape == (0, 615)
    with pytest.raises(ValueError, match="finite"):
        hog_lbp(holes[:32, :32])


def test_cell_means_and_the_extended_feature_set():
    windows = np.arange(2 * 24 * 24, dtype=np.float32).reshape(2, 24, 24)
    means = cell_means(windows)
    assert means.shape == (2, 9)
    # Cell (1, 2) of window 0: rows 8..15, cols 16..23 (index 1 * 3 + 2).
    assert means[0, 5] == pytest.approx(windows[0, 8:16, 16:24].mean())
    extended = window_features(windows, "hog_lbp_means")
    np.testing.assert_array_equal(extended[:, :-9], hog_lbp(windows))
    np.testing.assert_array_equal(extended[:, -9:], means)
    np.testing.assert_array_equal(window_features(windows), hog_lbp(windows))
    with pytest.raises(ValueError, match="unknown feature set 'sift'"):
        window_features(windows, "sift")
