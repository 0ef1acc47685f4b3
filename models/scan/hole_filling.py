"""Hole filling of range images: the recursive 5x5 valid-median filter of paper 000.

Every pass replaces each hole that has at least one valid pixel in its 5x5 window
with the median of those valid values; filled pixels count as valid in the next pass
(Jacobi order: a pass reads only the previous pass's values, so the result does not
depend on scan order). Valid pixels are never changed.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

WINDOW = 5


def _frontier_medians(values: np.ndarray, known: np.ndarray, rows, cols) -> np.ndarray:
    """Median of the known values in the 5x5 window around each (row, col)."""
    half = WINDOW // 2
    padded = np.pad(np.where(known, values, np.nan), half, constant_values=np.nan)
    offsets = np.arange(-half, half + 1)
    window_rows = rows[:, None, None] + half + offsets[None, :, None]
    window_cols = cols[:, None, None] + half + offsets[None, None, :]
    windows = padded[window_rows, window_cols].reshape(len(rows), WINDOW * WINDOW)
    windows.sort(axis=1)  # NaN sorts last
    counts = np.count_nonzero(~np.isnan(windows), axis=1)
    index = np.arange(len(rows))
    low = windows[index, (counts - 1) // 2]
    high = windows[index, counts // 2]
    return 0.5 * (low + high)


def fill_holes(
    image: np.ndarray, valid: np.ndarray, max_passes: int | None = None
) -> tuple[np.ndarray, int]:
    """Fill the invalid pixels of a range image by recursive 5x5 valid-median filtering.

    Parameters
    ----------
    image : ndarray of shape (n_rows, n_cols), float
        Values at invalid pixels are ignored.
    valid : ndarray of bool, same shape
        At least one pixel must be valid.
    max_passes : int, optional
        Stop after this many passes even if holes remain. By default passes run until
        every hole is filled, which takes at most ceil(max(n_rows, n_cols) / 2) passes
        (each pass grows the filled region by two pixels in every direction).

    Returns
    -------
    filled : ndarray, same shape and dtype as ``image``; NaN where still unfilled
    passes : int, number of passes run (0 when there was no hole)
    """
    image = np.asarray(image)
    valid = np.asarray(valid, dtype=bool)
    if image.shape != valid.shape or image.ndim != 2:
        raise ValueError(f"image {image.shape} and valid {valid.shape} must be equal 2-D shapes")
    if not valid.any():
        raise ValueError("cannot fill holes: no valid pixel")
    out_dtype = image.dtype if np.issubdtype(image.dtype, np.floating) else np.float32
    filled = np.where(valid, image, np.nan).astype(out_dtype)
    known = valid.copy()
    limit = (max(image.shape) + 1) // 2 if max_passes is None else max_passes
    footprint = np.ones((WINDOW, WINDOW), dtype=bool)
    passes = 0
    while passes < limit and not known.all():
        frontier = ~known & ndimage.binary_dilation(known, structure=footprint)
        rows, cols = np.nonzero(frontier)
        filled[rows, cols] = _frontier_medians(filled, known, rows, cols)
        known[rows, cols] = True
        passes += 1
    return filled, passes
