"""Batched HOG against scikit-image's, window by window."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.feature import hog as skimage_hog

from models.reclassify.hog import cell_histograms, hog, hog_size


def _skimage(windows, orientations=9, block=(3, 3)):
    return np.array(
        [
            skimage_hog(
                window,
                orientations=orientations,
                pixels_per_cell=(8, 8),
                cells_per_block=block,
                block_norm="L2-Hys",
            )
            for window in windows
        ]
    )


@pytest.mark.parametrize("shape", [(32, 32), (28, 56), (40, 61)])
@pytest.mark.parametrize(("orientations", "block"), [(9, (3, 3)), (12, (2, 2))])
def test_matches_skimage(rng, shape, orientations, block):
    windows = rng.random((60,) + shape)
    # Some windows with exact bin-edge gradients: integer steps give 0/45/90/135 degrees.
    windows[:5] = rng.integers(0, 4, (5,) + shape)
    windows[5] = 0.7  # flat: all-zero histograms, features 0
    ours = hog(windows, orientations=orientations, cell=8, block=block)
    assert ours.shape == (60, hog_size(shape, orientations, 8, block))
    np.testing.assert_allclose(ours, _skimage(windows, orientations, block), atol=1e-6)


@pytest.mark.parametrize("shape", [(32, 32), (28, 56)])
def test_float32_windows_match_skimage_on_float32(rng, shape):
    # BA windows are float32: scikit-image then takes the gradients in float32 too.
    windows = (rng.random((40,) + shape) * np.pi).astype(np.float32)
    windows[:4] = rng.integers(0, 3, (4,) + shape).astype(np.float32) * np.float32(np.pi / 3)
    np.testing.assert_allclose(hog(windows), _skimage(windows), atol=1e-6)


def test_inexact_bin_edges_and_many_chunks(rng):
    # 7 bins: the float32 edges 180/7 * i are not the exact ones; 150 windows of 40 x 61
    # span several internal chunks.
    windows = rng.random((150, 40, 61))
    windows[::7] = rng.integers(-3, 4, (len(windows[::7]), 40, 61))
    np.testing.assert_allclose(hog(windows, orientations=7), _skimage(windows, 7), atol=1e-6)


def test_same_windows_same_bits_with_threads(rng):
    """Training is reproducible: the features do not depend on how OpenCV's threads
    split the work (cv2.magnitude's did, by an ulp here and there)."""
    windows = (rng.random((600, 32, 32)) * np.pi).astype(np.float32)
    threads = cv2.getNumThreads()
    try:
        cv2.setNumThreads(4)
        first = hog(windows)
        for _ in range(3):
            np.testing.assert_array_equal(hog(windows), first)
        cv2.setNumThreads(1)
        np.testing.assert_array_equal(hog(windows), first)
    finally:
        cv2.setNumThreads(threads)


def test_orientation_rounding_to_180_is_in_no_bin():
    # Pixel (5, 5): g_row = 1e-17 - 2e-17, g_col = 1 - 0. scikit-image's orientation
    # rad2deg(-1e-17) % 180 rounds to 180.0, past the last bin edge: it counts nowhere.
    window = np.zeros((16, 16))
    window[4, 5], window[6, 5] = 2e-17, 1e-17
    window[5, 6] = 1.0
    cells = cell_histograms(window[None])[0]
    # Left in cell (0, 0): (5, 7) with g_col = -1 (180 % 180 = 0: bin 0), (4, 6) and
    # (6, 6) with g_row = +-1 (90 degrees: bin 4), and 1e-17 at (3, 5), (7, 5) (bin 4).
    np.testing.assert_allclose(cells[0, 0], [1 / 64, 0, 0, 0, 2 / 64, 0, 0, 0, 0], atol=1e-15)
    ours = hog(window, block=(1, 1))
    np.testing.assert_allclose(ours, _skimage([window], 9, (1, 1))[0], atol=1e-6)


def test_single_window_and_too_small(rng):
    window = rng.random((32, 32))
    np.testing.assert_allclose(hog(window), hog(window[None])[0])
    with pytest.raises(ValueError, match="fewer than one 3 x 3 block"):
        hog(rng.random((3, 20, 40)))
    assert hog_size((32, 32)) == 324 and hog_size((28, 56)) == 405
