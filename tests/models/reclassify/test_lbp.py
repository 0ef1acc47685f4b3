"""Batched uniform LBP against scikit-image's, window by window, bit for bit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from skimage.feature import local_binary_pattern

from models.reclassify.lbp import N_CODES, lbp_histograms, lbp_size, uniform_lbp


def _skimage_codes(windows):
    with warnings.catch_warnings():  # "floating-point images may give unexpected results"
        warnings.simplefilter("ignore", UserWarning)
        return np.array([local_binary_pattern(w, P=8, R=1, method="uniform") for w in windows])


def _tie_windows(rng, shape):
    """Windows full of exact ties: few levels, 2 x 2 blocks, flat, huge offsets."""
    blocks = np.repeat(np.repeat(rng.random((8, shape[0] // 2 + 1, shape[1] // 2 + 1)), 2, 1), 2, 2)
    return np.concatenate(
        [
            rng.integers(0, 3, (8,) + shape).astype(np.float64),
            blocks[:, : shape[0], : shape[1]],
            rng.choice([0.1, 1 / 3, np.pi, 2.7, 0.0], size=(8,) + shape),
            np.full((2,) + shape, 1.3),
            rng.integers(0, 3, (4,) + shape) * 1e6 + 0.1,
        ]
    )


@pytest.mark.parametrize("shape", [(32, 32), (28, 56), (5, 7), (1, 9)])
def test_codes_match_skimage_on_random_and_tied_windows(rng, shape):
    windows = np.concatenate([rng.random((12,) + shape), _tie_windows(rng, shape)])
    codes = uniform_lbp(windows)
    assert codes.dtype == np.uint8 and codes.shape == windows.shape
    np.testing.assert_array_equal(codes, _skimage_codes(windows))


def test_float32_windows_and_many_chunks(rng):
    # float32 BA-like windows (scikit-image converts to float64; so do we); 40 windows of
    # 32 x 32 span several internal chunks.
    windows = (rng.random((40, 32, 32)) * np.pi).astype(np.float32)
    windows[::5] = np.float32(np.pi / 3) * rng.integers(0, 3, (8, 32, 32))
    np.testing.assert_array_equal(uniform_lbp(windows), _skimage_codes(windows))
    np.testing.assert_array_equal(uniform_lbp(windows[3]), _skimage_codes(windows[3:4])[0])


@pytest.mark.parametrize(("shape", "cell"), [((32, 32), 8), ((28, 56), 8), ((20, 13), 4)])
def test_histograms_are_per_cell_densities_of_skimage_codes(rng, shape, cell):
    windows = np.concatenate([rng.random((6,) + shape), _tie_windows(rng, shape)[:10]])
    ours = lbp_histograms(windows, cell=cell)
    assert ours.shape == (len(windows), lbp_size(shape, cell))
    rows, cols = shape[0] // cell, shape[1] // cell
    for window_codes, row in zip(_skimage_codes(windows), ours, strict=True):
        expected = [
            np.histogram(
                window_codes[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell],
                bins=N_CODES,
                range=(0, N_CODES),
                density=True,
            )[0]
            for r in range(rows)
            for c in range(cols)
        ]
        np.testing.assert_allclose(row, np.concatenate(expected), atol=1e-12)
    np.testing.assert_allclose(ours.reshape(len(windows), -1, N_CODES).sum(-1), 1.0)


def test_sizes_single_window_and_errors(rng):
    assert lbp_size((32, 32)) == 160 and lbp_size((28, 56)) == 210
    window = rng.random((32, 32))
    np.testing.assert_array_equal(lbp_histograms(window), lbp_histograms(window[None])[0])
    with pytest.raises(ValueError, match="no whole 8 x 8 cell"):
        lbp_histograms(rng.random((2, 7, 40)))
    with pytest.raises(ValueError, match="expected"):
        uniform_lbp(rng.random(5))
