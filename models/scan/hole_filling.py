"""Hole filling of range images: the recursive 5x5 valid-median filter of paper 000.

Every pass replaces each hole that has at least one valid pixel in its 5x5 window
with the median of those valid values; filled pixels count as valid in the next pass
(Jacobi order: a pass reads only the previous pass's values, so the result does not
depend on scan order). Valid pixels are never changed.
"""

from __future__ import annotations

import cv2
import numpy as np

WINDOW = 5


def _window_medians(padded: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Median of the non-NaN values in the 5x5 window centred on each (row, col).

    ``padded`` is the image with a NaN border of WINDOW // 2 pixels; rows and cols are
    in unpadded coordinates, each window holds at least one value.
    """
    offsets = np.arange(WINDOW)
    windows = padded[
        rows[:, None, None] + offsets[None, :, None], cols[:, None, None] + offsets[None, None, :]
    ].reshape(len(rows), WINDOW * WINDOW)
    windows.sort(axis=1)  # NaN sorts last
    counts = np.count_nonzero(~np.isnan(windows), axis=1)
    index = np.arange(len(rows))
    low, high = windows[index, (counts - 1) // 2], windows[index, counts // 2]
    return low + 0.5 * (high - low)  # the midpoint without overflowing near the dtype's max


def _frontier(known: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unknown pixels with a known pixel in their 5x5 window (a whole-image pass)."""
    kernel = np.ones((WINDOW, WINDOW), np.uint8)
    return np.nonzero(cv2.dilate(known, kernel) > known)


def _next_frontier(
    known: np.ndarray, rows: np.ndarray, cols: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Unknown pixels within the 5x5 window of the pixels just filled (rows, cols).

    Only the neighbourhood of the last frontier can change. When that frontier is
    small against the image (one large hole: a thin ring growing inwards) it is cheaper
    to look there than to dilate the whole image again, which makes filling a large
    hole linear in its area instead of area x passes.
    """
    if rows.size * WINDOW * WINDOW > known.size // 8:
        return _frontier(known)
    n_rows, n_cols = known.shape
    offsets = np.arange(-(WINDOW // 2), WINDOW // 2 + 1)
    cand_rows, cand_cols = np.broadcast_arrays(
        (rows[:, None, None] + offsets[None, :, None]).clip(0, n_rows - 1),
        (cols[:, None, None] + offsets[None, None, :]).clip(0, n_cols - 1),
    )
    flat = np.unique(np.ravel_multi_index((cand_rows.ravel(), cand_cols.ravel()), known.shape))
    flat = flat[known.ravel()[flat] == 0]
    return np.unravel_index(flat, known.shape)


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
    filled : ndarray, same shape as ``image``, its dtype if floating else float32; NaN
        where still unfilled
    passes : int, number of passes run (0 when there was no hole)
    """
    image = np.asarray(image)
    valid = np.asarray(valid, dtype=bool)
    if image.shape != valid.shape or image.ndim != 2:
        raise ValueError(f"image {image.shape} and valid {valid.shape} must be equal 2-D shapes")
    if not valid.any():
        raise ValueError("cannot fill holes: no valid pixel")
    out_dtype = image.dtype if np.issubdtype(image.dtype, np.floating) else np.float32
    half = WINDOW // 2
    padded = np.full((image.shape[0] + 2 * half, image.shape[1] + 2 * half), np.nan, out_dtype)
    core = padded[half:-half, half:-half]
    core[valid] = image[valid]
    known = valid.astype(np.uint8)
    limit = (max(image.shape) + 1) // 2 if max_passes is None else max_passes
    rows, cols = _frontier(known)
    passes = 0
    while passes < limit and rows.size:
        core[rows, cols] = _window_medians(padded, rows, cols)  # reads the previous pass only
        known[rows, cols] = 1
        passes += 1
        rows, cols = _next_frontier(known, rows, cols)
    return core.copy(), passes
