"""Dense HOG of many equally sized windows at once (the HOG half of paper 000's HOG-LBP
feature, Section IV), numerically the same as ``skimage.feature.hog`` with
``orientations``, ``pixels_per_cell=(cell, cell)``, ``cells_per_block=block``,
``block_norm="L2-Hys"``, no ``transform_sqrt``, ``feature_vector=True``, on each 2-D
window:

1. gradients by central differences without the 1/2 (``g[1:-1] = I[2:] - I[:-2]``), 0
   on the first and last row/column, in the window's float type (float32 for float32 or
   float16 windows, float64 otherwise, as scikit-image);
2. unsigned orientation in degrees, ``rad2deg(arctan2(g_row, g_col)) % 180``,
   hard-assigned to ``orientations`` bins whose edges are float32 multiples of
   ``float32(180 / orientations)`` (scikit-image's Cython keeps them in C ``float``); a
   pixel at or past the last edge is in no bin. Each cell's histogram is the sum of its
   pixels' gradient magnitudes ``hypot(g_row, g_col)`` per bin divided by the cell's
   pixel count;
3. overlapping blocks of ``block`` cells (stride one cell), each L2-normalised, clipped
   at 0.2 and L2-normalised again (``eps = 1e-5``), flattened block by block in
   (block row, block col, cell row, cell col, orientation) order.

Pixels beyond the last whole cell are ignored, as in scikit-image. Every pixel lands in
the same bin as in scikit-image (exact, see ``_orientation_bins``); magnitudes are
float32 and summed in float64, where scikit-image sums them in a C ``float``: the
features agree to ~1e-7 (tested at 1e-6). The same windows always give the same bits,
whatever the number of threads.

Speed (why it looks the way it does): windows are processed in chunks of ~64k pixels so
that every intermediate array stays in the L2 cache; the angle is a SIMD float32
``arctan2`` turned into a bin by one table look-up; cell histograms are one
``bincount`` per chunk over a precomputed (cell, bin) index; block normalisation works
on per-cell squared norms summed over sliding windows, so no block array is built before
the one output array.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

_EPS = 1e-5
#: Pixels per chunk: a few float32/int64 arrays of this size fit in a 1-4 MiB L2 cache.
_CHUNK_PIXELS = 1 << 16
#: Table cells per orientation bin for the float32 angle -> bin look-up.
_GRID = 1024
#: Safety margin (in bin units) around each bin edge, far above the float32 angle error
#: (~1e-6 bin) and the float32 rounding of the edges themselves (~4e-7 bin).
_MARGIN = 1e-4


def _work_dtype(dtype) -> np.dtype:
    """The float type scikit-image computes HOG gradients in for windows of ``dtype``:
    float32 for float16/float32, float64 for everything else."""
    dtype = np.dtype(dtype)
    return np.dtype(np.float32) if dtype in (np.float16, np.float32) else np.dtype(np.float64)


def _bin_edges(orientations: int) -> np.ndarray:
    """scikit-image's bin edges in degrees: ``float32(180 / n) * i`` in float32,
    ``i = 0 .. n`` (as float64 for comparing float64 orientations)."""
    width = np.float32(180.0 / orientations)
    return (width * np.arange(orientations + 1, dtype=np.float32)).astype(np.float64)


_TABLES: dict[int, tuple[np.ndarray, np.float32, np.float32]] = {}


def _bin_table(orientations: int) -> tuple[np.ndarray, np.float32, np.float32]:
    """Look-up table from ``t = int(angle * scale + offset)`` (float32 angle in radians,
    ``[-pi, pi]``) to the orientation bin, ``-1`` where the table cell comes within
    ``_MARGIN`` of a bin edge (those pixels are redone exactly), and the two constants.

    ``u = angle * n / pi + n`` runs over ``[0, 2n]``; the bin is ``floor(u) mod n``
    (negative angles are the same unsigned orientation plus 180 degrees)."""
    if orientations not in _TABLES:
        n = orientations
        size = 2 * n * _GRID + 2
        low = np.arange(size) / _GRID - _MARGIN  # u range of each cell, widened
        high = (np.arange(size) + 1) / _GRID + _MARGIN
        table = (np.floor(low).astype(np.int64) % n).astype(np.int16)  # int16: 5x faster take
        table[np.floor(low) != np.floor(high)] = -1
        scale = np.float32(n / np.pi * _GRID)
        _TABLES[n] = (table, scale, np.float32(n * _GRID))
    return _TABLES[orientations]


def _exact_bins(g_row: np.ndarray, g_col: np.ndarray, orientations: int) -> np.ndarray:
    """scikit-image's bin of each (float64) gradient, ``-1`` for no bin (an orientation
    that rounds to 180 degrees or lies past a last edge below 180)."""
    orientation = np.rad2deg(np.arctan2(g_row, g_col)) % 180.0
    bins = np.searchsorted(_bin_edges(orientations), orientation, side="right") - 1
    bins[bins >= orientations] = -1
    return bins


def _orientation_bins(
    g_row: np.ndarray, g_col: np.ndarray, orientations: int, exact, height: int
) -> tuple[np.ndarray, bool]:
    """Bins (int16, contiguous, same shape as the float32 gradient views ``g_row``,
    ``g_col``, (k, rows, cols)) and whether any pixel is in no bin (marked ``-1``).

    The angle is taken in float32; pixels whose float32 angle is within ``_MARGIN`` bin of
    an edge are recomputed the way scikit-image does (float64 ``arctan2``, ``rad2deg``,
    ``% 180``, float32 edges) from ``exact(flat_index) -> (g_row, g_col)`` (the gradients
    in scikit-image's own float type), so every pixel lands in scikit-image's bin. Of
    those, ``g_row == 0`` (flat regions, horizontal gradients) is bin 0 without
    recomputing: its orientation is 0 or 180 % 180 = 0."""
    table, scale, offset = _bin_table(orientations)
    angle = np.arctan2(g_row, g_col)
    angle *= scale
    angle += offset
    bins = table.take(angle.astype(np.int32))
    # First and last image rows have g_row = 0, so orientation 0 (bin 0); setting them
    # here keeps these 2 / H of all pixels out of the exact redo below.
    bins[:, 0] = 0
    if bins.shape[1] == height:
        bins[:, -1] = 0
    near = np.flatnonzero(bins < 0)
    if not near.size:
        return bins, False
    flat_bins = bins.reshape(-1)
    rows, cols = exact(near)
    redo = rows != 0
    flat_bins[near[~redo]] = 0
    if not redo.any():
        return bins, False
    exact_bins = _exact_bins(
        rows[redo].astype(np.float64), cols[redo].astype(np.float64), orientations
    )
    flat_bins[near[redo]] = exact_bins
    return bins, bool((exact_bins < 0).any())


def _gradients(windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of contiguous ``windows`` (n, H, W) in their dtype:
    ``(g_row, g_col)``, each (n, H, W), 0 on the first and last row (g_row) or column
    (g_col). Taken on the flattened windows (long contiguous runs, few numpy loop
    calls) and the wrapped-around border values overwritten with 0."""
    n, height, width = windows.shape
    line = windows.reshape(-1)
    g_row = np.empty_like(line)
    np.subtract(line[2 * width :], line[: -2 * width], out=g_row[width:-width])
    g_row = g_row.reshape(n, height, width)
    g_row[:, 0] = 0
    g_row[:, -1] = 0
    g_col = np.empty_like(line)
    np.subtract(line[2:], line[:-2], out=g_col[1:-1])
    g_col = g_col.reshape(n, height, width)
    g_col[:, :, 0] = 0
    g_col[:, :, -1] = 0
    return g_row, g_col


def cell_histograms(windows, orientations: int = 9, cell: int = 8) -> np.ndarray:
    """Orientation histograms of the whole ``cell`` x ``cell`` cells of ``windows``
    (n, H, W): float64 (n, H // cell, W // cell, orientations), each the sum of the
    cell's gradient magnitudes per bin divided by ``cell**2`` (scikit-image's
    ``orientation_histogram`` before block normalisation). ``ValueError`` for
    non-finite windows."""
    windows = np.asarray(windows)
    dtype = _work_dtype(windows.dtype)
    windows = np.ascontiguousarray(windows, dtype=dtype)
    if not np.isfinite(windows).all():  # a NaN angle has no table cell
        raise ValueError("HOG windows must be finite (set missing BA pixels to 0 first)")
    n, height, width = windows.shape
    n_cells_row, n_cells_col = height // cell, width // cell
    rows, cols = n_cells_row * cell, n_cells_col * cell
    histogram = np.zeros((n, n_cells_row, n_cells_col, orientations))
    if n == 0 or rows == 0 or cols == 0:
        return histogram
    per_window = n_cells_row * n_cells_col * orientations
    chunk = max(1, _CHUNK_PIXELS // (height * width))
    # (window in chunk, cell) part of the bincount index, the same for every chunk.
    cell_index = (np.arange(rows)[:, None] // cell) * n_cells_col + np.arange(cols) // cell
    base = (
        np.arange(min(chunk, n))[:, None, None] * per_window + cell_index * orientations
    ).astype(np.int64)
    flat = histogram.reshape(-1)
    for start in range(0, n, chunk):
        part = windows[start : start + chunk]
        k = len(part)
        g_row, g_col = _gradients(part)
        if dtype == np.float32:
            row32, col32 = g_row, g_col
        else:
            row32, col32 = g_row.astype(np.float32), g_col.astype(np.float32)

        def exact(index, g_row=g_row, g_col=g_col):
            # flat index in the (k, rows, cols) crop -> the full (k, H, W) gradients
            w, rest = np.divmod(index, rows * cols)
            full = w * (height * width) + (rest // cols) * width + rest % cols
            return g_row.reshape(-1).take(full), g_col.reshape(-1).take(full)

        bins, missing = _orientation_bins(
            row32[:, :rows, :cols], col32[:, :rows, :cols], orientations, exact, height
        )
        # sqrt(x^2 + y^2) in float32, 5x faster than np.hypot. Not cv2.magnitude: its
        # last bits depend on how OpenCV's threads split the array.
        magnitude = np.multiply(col32, col32)
        magnitude += row32 * row32
        magnitude = np.sqrt(magnitude, out=magnitude)[:, :rows, :cols]
        if missing:  # in no bin: counted nowhere (rare, see _exact_bins)
            magnitude = np.where(bins < 0, 0, magnitude)
            bins[bins < 0] = 0
        index = np.add(bins, base[:k], dtype=np.int64)
        flat[start * per_window : (start + k) * per_window] = np.bincount(
            index.reshape(-1), weights=magnitude.reshape(-1), minlength=k * per_window
        )
    histogram /= cell * cell
    return histogram


def hog_size(shape, orientations: int = 9, cell: int = 8, block=(3, 3)) -> int:
    """Length of the HOG descriptor of one ``shape`` = (H, W) window."""
    n_blocks_row = shape[0] // cell - block[0] + 1
    n_blocks_col = shape[1] // cell - block[1] + 1
    return max(n_blocks_row, 0) * max(n_blocks_col, 0) * block[0] * block[1] * orientations


def window_batch(windows) -> tuple[np.ndarray, bool]:
    """``windows`` as an ``(n, H, W)`` array, and whether a single ``(H, W)`` window was
    given (the features of one window are returned as one vector)."""
    windows = np.asarray(windows)
    single = windows.ndim == 2
    if single:
        windows = windows[None]
    if windows.ndim != 3:
        raise ValueError(f"expected (n, H, W) windows, got shape {windows.shape}")
    return windows, single


def hog(windows, orientations: int = 9, cell: int = 8, block=(3, 3)) -> np.ndarray:
    """HOG descriptors of ``windows`` (``(n, H, W)`` or one ``(H, W)``, any real dtype;
    float32 is the fast path), float64 ``(n, hog_size((H, W)))`` (or ``(hog_size,)`` for
    one window), laid out as scikit-image's ``feature_vector``: (block row, block col,
    cell row in block, cell col in block, orientation). Windows must be finite
    (``ValueError`` otherwise; scikit-image would return NaN features)."""
    windows, single = window_batch(windows)
    n, height, width = windows.shape
    n_cells_row, n_cells_col = height // cell, width // cell
    b_row, b_col = (int(v) for v in block)
    if n_cells_row < b_row or n_cells_col < b_col:
        raise ValueError(
            f"a {height} x {width} window holds {n_cells_row} x {n_cells_col} cells of "
            f"{cell} px, fewer than one {b_row} x {b_col} block"
        )
    histogram = cell_histograms(windows, orientations, cell)
    out = _normalise_blocks(histogram, b_row, b_col).reshape(
        n, hog_size((height, width), orientations, cell, block)
    )
    return out[0] if single else out


@functools.lru_cache(maxsize=32)
def _block_index(n_cells_row: int, n_cells_col: int, orientations: int, b_row: int, b_col: int):
    """Flat index into one window's (cell row, cell col, orientation) histogram of every
    output value, in (block row, block col, cell row, cell col, orientation) order."""
    cells = np.arange(n_cells_row * n_cells_col * orientations).reshape(
        n_cells_row, n_cells_col, orientations
    )
    blocks = sliding_window_view(cells, (b_row, b_col), axis=(0, 1))
    return np.ascontiguousarray(blocks.transpose(0, 1, 3, 4, 2)).reshape(-1)


def _normalise_blocks(histogram: np.ndarray, b_row: int, b_col: int) -> np.ndarray:
    """L2-Hys of every (b_row, b_col) block of cells of ``histogram`` (n, cr, cc, o):
    float64 (n, blocks, b_row * b_col * o), blocks in row-major order. The first norm is
    a sum of the cells' squared norms over the block's cells; the blocks are gathered
    once into one contiguous array (a ``take`` along the window axis)."""
    n, n_cells_row, n_cells_col, orientations = histogram.shape
    n_blocks_row, n_blocks_col = n_cells_row - b_row + 1, n_cells_col - b_col + 1
    squares = np.einsum("nrco,nrco->nrc", histogram, histogram)
    block_squares = np.zeros((n, n_blocks_row, n_blocks_col))
    for i in range(b_row):
        for j in range(b_col):
            block_squares += squares[:, i : i + n_blocks_row, j : j + n_blocks_col]
    index = _block_index(n_cells_row, n_cells_col, orientations, b_row, b_col)
    n_blocks = n_blocks_row * n_blocks_col
    per_block = b_row * b_col * orientations
    flat = histogram.reshape(n, n_cells_row * n_cells_col * orientations)
    out = flat.take(index, axis=1).reshape(n, n_blocks, per_block)
    out /= np.sqrt(block_squares + _EPS**2).reshape(n, n_blocks, 1)
    np.minimum(out, 0.2, out=out)
    out /= np.sqrt(np.einsum("nbk,nbk->nb", out, out) + _EPS**2)[..., None]
    return out
