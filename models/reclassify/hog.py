"""Dense HOG of many equally sized windows at once (the HOG half of paper 000's HOG-LBP
feature, Section IV), numerically the same as ``skimage.feature.hog`` with
``orientations``, ``pixels_per_cell=(cell, cell)``, ``cells_per_block=block``,
``block_norm="L2-Hys"``, no ``transform_sqrt``, on a 2-D window:

1. gradients by central differences without the 1/2 (``g[1:-1] = I[2:] - I[:-2]``), 0
   on the first and last row/column;
2. unsigned orientation in degrees, ``arctan2(g_row, g_col) mod 180``, hard-assigned to
   ``orientations`` equal bins; each cell's histogram is the sum of its pixels'
   gradient magnitudes per bin divided by the cell's pixel count;
3. overlapping blocks of ``block`` cells (stride one cell), each L2-normalised, clipped
   at 0.2 and L2-normalised again (``eps = 1e-5``), flattened block by block in
   (block row, block col, cell row, cell col, orientation) order.

Pixels beyond the last whole cell are ignored, as in scikit-image.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-5


def _orientation_bins(g_row: np.ndarray, g_col: np.ndarray, orientations: int) -> np.ndarray:
    """Bin of ``arctan2(g_row, g_col)`` (float64 gradients) in degrees mod 180 among
    ``orientations`` equal bins. The angle is taken in float32 (~25x faster than float64
    here); the few pixels within float32 error of a bin edge are redone in float64 the
    way scikit-image computes them, so every pixel lands in the same bin as there."""
    width = np.pi / orientations
    angle = np.arctan2(g_row.astype(np.float32), g_col.astype(np.float32))
    angle[angle < 0] += np.float32(np.pi)
    position = angle / np.float32(width)
    bins = position.astype(np.int64)
    near_edge = np.abs(position - np.rint(position)) < 1e-3
    if near_edge.any():
        exact = (
            np.rad2deg(
                np.arctan2(g_row[near_edge].astype(np.float64), g_col[near_edge].astype(np.float64))
            )
            % 180.0
        )
        bins[near_edge] = (exact // (180.0 / orientations)).astype(np.int64)
    return np.clip(bins, 0, orientations - 1)


def hog(windows, orientations: int = 9, cell: int = 8, block=(3, 3)) -> np.ndarray:
    """HOG descriptors of ``windows`` (``(n, H, W)`` or one ``(H, W)``), float64
    ``(n, n_features)`` (or ``(n_features,)`` for one window)."""
    windows = np.asarray(windows, dtype=np.float64)
    single = windows.ndim == 2
    if single:
        windows = windows[None]
    if windows.ndim != 3:
        raise ValueError(f"expected (n, H, W) windows, got shape {windows.shape}")
    n, height, width = windows.shape
    n_cells_row, n_cells_col = height // cell, width // cell
    b_row, b_col = (int(v) for v in block)
    if n_cells_row < b_row or n_cells_col < b_col:
        raise ValueError(
            f"a {height} x {width} window holds {n_cells_row} x {n_cells_col} cells of "
            f"{cell} px, fewer than one {b_row} x {b_col} block"
        )
    g_row = np.zeros_like(windows)
    g_col = np.zeros_like(windows)
    np.subtract(windows[:, 2:, :], windows[:, :-2, :], out=g_row[:, 1:-1, :])
    np.subtract(windows[:, :, 2:], windows[:, :, :-2], out=g_col[:, :, 1:-1])
    magnitude = np.hypot(g_col, g_row)
    bins = _orientation_bins(g_row, g_col, orientations)

    rows, cols = n_cells_row * cell, n_cells_col * cell
    magnitude, bins = magnitude[:, :rows, :cols], bins[:, :rows, :cols]
    # Cell histograms: one bincount over (window, cell row, cell col, bin) indices.
    cell_row = np.arange(rows) // cell
    cell_col = np.arange(cols) // cell
    index = (
        (np.arange(n)[:, None, None] * n_cells_row + cell_row[None, :, None]) * n_cells_col
        + cell_col[None, None, :]
    ) * orientations + bins
    total = n * n_cells_row * n_cells_col * orientations
    histogram = np.bincount(index.ravel(), weights=magnitude.ravel(), minlength=total)
    histogram = histogram.reshape(n, n_cells_row, n_cells_col, orientations) / (cell * cell)

    n_blocks_row, n_blocks_col = n_cells_row - b_row + 1, n_cells_col - b_col + 1
    blocks = np.stack(
        [
            np.stack(
                [histogram[:, r : r + b_row, c : c + b_col] for c in range(n_blocks_col)],
                axis=1,
            )
            for r in range(n_blocks_row)
        ],
        axis=1,
    )  # (n, n_blocks_row, n_blocks_col, b_row, b_col, orientations)
    axes = (3, 4, 5)
    out = blocks / np.sqrt(np.sum(blocks**2, axis=axes, keepdims=True) + _EPS**2)
    out = np.minimum(out, 0.2)
    out = out / np.sqrt(np.sum(out**2, axis=axes, keepdims=True) + _EPS**2)
    out = out.reshape(n, -1)
    return out[0] if single else out
