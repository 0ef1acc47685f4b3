"""Batched HOG against scikit-image's, window by window."""

from __future__ import annotations

import numpy as np
import pytest
from skimage.feature import hog as skimage_hog

from models.reclassify.hog import hog


@pytest.mark.parametrize("shape", [(32, 32), (28, 56), (40, 61)])
@pytest.mark.parametrize(("orientations", "block"), [(9, (3, 3)), (12, (2, 2))])
def test_matches_skimage(rng, shape, orientations, block):
    windows = rng.random((60,) + shape)
    # Some windows with exact bin-edge gradients: integer steps give 0/45/90/135 degrees.
    windows[:5] = rng.integers(0, 4, (5,) + shape)
    ours = hog(windows, orientations=orientations, cell=8, block=block)
    for window, row in zip(windows, ours, strict=True):
        expected = skimage_hog(
            window,
            orientations=orientations,
            pixels_per_cell=(8, 8),
            cells_per_block=block,
            block_norm="L2-Hys",
        )
        np.testing.assert_allclose(row, expected, atol=1e-6)


def test_single_window_and_too_small(rng):
    window = rng.random((32, 32))
    np.testing.assert_allclose(hog(window), hog(window[None])[0])
    with pytest.raises(ValueError, match="fewer than one 3 x 3 block"):
        hog(rng.random((3, 20, 40)))
