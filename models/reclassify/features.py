"""HOG-LBP features of detection boxes (paper 000, Section IV): every uncertain box is cut
from the bearing-angle (BA) image, resampled to its class's normalised window (32 x 32
for chair, 28 x 56 rows x cols for sofa) and described by dense HOG concatenated with
per-cell uniform-LBP histograms.

Layout of one feature vector (``hog_lbp``, length ``hog_lbp_size(shape)``):

* ``[0, hog_size)``: HOG (``models.reclassify.hog.hog``): 9 orientations, 8 x 8 cells,
  3 x 3-cell blocks, L2-Hys, in (block row, block col, cell row, cell col, orientation)
  order, as ``skimage.feature.hog(feature_vector=True)``;
* ``[hog_size, hog_size + lbp_size)``: uniform-LBP (P = 8, R = 1) histograms
  (``models.reclassify.lbp.lbp_histograms``) of the 8 x 8 cells, in (cell row, cell col,
  code 0 .. 9) order, each cell summing to 1.

For 32 x 32: 4 x 4 cells, 2 x 2 blocks: 324 HOG + 160 LBP = 484 values. For 28 x 56:
3 x 7 cells (the last 4 rows are no whole cell and are left out, as scikit-image does),
1 x 5 blocks: 405 HOG + 210 LBP = 615 values.

Our addition, ``window_features(windows, "hog_lbp_means")``: the mean BA value of each
8 x 8 cell (radians, (cell row, cell col) order) after the HOG-LBP vector. HOG and LBP
see only the image's local contrast; the BA value itself says how a surface faces the
beam, which tells a seat or a screen from a wall. On Table V-shaped dut3d examples (30/70
holdout, RUS-SMOTEboost, 30 rounds) it raised the AUC from 0.84 to 0.88 (chair), 0.87 to
0.95 (monitor) and 0.90 to 0.94 (sofa); docs/RECLASSIFICATION.md. (A detector trained
on depth images passes depth windows: its cell means are metres.)

A detector on the two-channel ``bearing_angle+depth`` image (``models.detection.images``)
passes ``(n, rows, cols, 2)`` windows: the vector is the BA window's followed by the depth
window's, each laid out as above (twice the length).
"""

from __future__ import annotations

import math

import numpy as np

from models.reclassify.hog import hog, hog_size, window_batch
from models.reclassify.lbp import lbp_histograms, lbp_size

#: Normalised window (rows, cols) per class in the paper.
WINDOW_SHAPES = {"chair": (32, 32), "sofa": (28, 56)}

#: The feature sets of :func:`window_features`.
FEATURE_SETS = ("hog_lbp", "hog_lbp_means")


def hog_lbp_size(shape, orientations: int = 9, cell: int = 8, block=(3, 3)) -> int:
    """Length of the HOG-LBP vector of one ``shape`` = (rows, cols) window (484 for
    32 x 32, 615 for 28 x 56 with the defaults)."""
    return hog_size(shape, orientations, cell, block) + lbp_size(shape, cell)


def hog_lbp(windows, orientations: int = 9, cell: int = 8, block=(3, 3)) -> np.ndarray:
    """HOG-LBP features of ``windows`` ((n, rows, cols) or one (rows, cols); float32 BA
    windows are the fast path): float64 ``(n, hog_lbp_size((rows, cols)))`` (or one
    vector), HOG then LBP histograms, both on ``cell`` x ``cell`` cells (module doc)."""
    windows, single = window_batch(windows)
    out = np.concatenate(
        [hog(windows, orientations, cell, block), lbp_histograms(windows, cell)], axis=1
    )
    return out[0] if single else out


def feature_size(shape, kind: str = "hog_lbp", n_channels: int = 1) -> int:
    """Length of :func:`window_features` of one ``shape`` = (rows, cols) window of
    ``n_channels`` channels."""
    rows, cols = (int(v) for v in shape)
    means = (rows // 8) * (cols // 8) if kind == "hog_lbp_means" else 0
    return (hog_lbp_size((rows, cols)) + means) * int(n_channels)


def cell_means(windows, cell: int = 8) -> np.ndarray:
    """Mean value of each whole ``cell`` x ``cell`` cell of ``windows`` ``(n, rows, cols)``:
    float64 ``(n, (rows // cell) * (cols // cell))`` in (cell row, cell col) order."""
    windows = np.asarray(windows, dtype=np.float64)
    n, rows, cols = windows.shape
    r, c = rows // cell, cols // cell
    cells = windows[:, : r * cell, : c * cell].reshape(n, r, cell, c, cell)
    return cells.mean(axis=(2, 4)).reshape(n, r * c)


def window_features(windows, kind: str = "hog_lbp") -> np.ndarray:
    """The reclassifier's features of ``windows`` ``(n, rows, cols)``: ``"hog_lbp"`` (the
    paper's) or ``"hog_lbp_means"`` (with :func:`cell_means` appended, module doc). Of
    ``(n, rows, cols, C)`` windows (a multi-channel detection image): each channel's
    features, concatenated in channel order."""
    if kind not in FEATURE_SETS:
        raise ValueError(f"unknown feature set {kind!r}; expected one of {FEATURE_SETS}")
    windows = np.asarray(windows)
    if windows.ndim == 4:
        channels = [np.ascontiguousarray(windows[..., c]) for c in range(windows.shape[3])]
        return np.concatenate([window_features(w, kind) for w in channels], axis=1)
    features = hog_lbp(windows)
    if kind == "hog_lbp_means":
        features = np.concatenate([features, cell_means(windows)], axis=1)
    return features


def _area_resample_columns(crop: np.ndarray, start: float, stop: float, grid: np.ndarray):
    """Area averages of the float64 ``crop`` (r, c) over the ``len(grid) - 1`` equal
    column intervals of ``[start, stop)`` (in crop columns, inside ``[0, c]``; ``grid`` =
    ``arange(size + 1) / size``): (r, size).

    Through the running sum ``P`` of each row (``P[k]`` = sum of the first ``k`` pixels):
    the integral of the piecewise-constant row up to ``e`` is ``P[floor(e)] + frac(e) *
    row[floor(e)]``, and output ``j`` is the difference at its two edges divided by the
    interval's width. Whole-pixel edges take no fraction: a box of the output's size
    gives the crop itself (exact running sums of float32 values), twice its size exact
    pair means."""
    rows, cols = crop.shape
    running = np.zeros((rows, cols + 1))
    np.add.accumulate(crop, axis=1, out=running[:, 1:])
    edges = start + (stop - start) * grid
    whole = np.floor(edges).astype(np.int64)
    np.minimum(whole, cols, out=whole)
    integral = running[:, whole]
    integral += (edges - whole) * crop[:, np.minimum(whole, cols - 1)]
    out = integral[:, 1:] - integral[:, :-1]
    out *= (len(grid) - 1) / (stop - start)
    return out


def window_stack(image, boxes, shape) -> np.ndarray:
    """Each of ``boxes`` cut from ``image`` and resampled to ``shape``: float32
    ``(n, rows, cols)``, or ``(n, rows, cols, C)`` from an ``(H, W, C)`` image (each
    channel resampled alone).

    ``image``: (H, W) BA image (any real dtype; float32 radians in [0, pi] in scandet), or
    a multi-channel detection image (BA and depth).
    ``boxes``: (n, 4) ``[x0, y0, x1, y1]`` pixel edges (x = column, y = row, x1 / y1
    exclusive; fractional allowed): pixel (r, c) covers ``[c, c + 1) x [r, r + 1)``.
    A box reaching past the image is clipped to it (the part inside is stretched to the
    whole window); a box with no area inside the image raises ``ValueError`` naming it.
    ``shape``: (rows, cols) of the window.
    Non-finite pixels (NaN: no return) are taken as 0, as in the detection images
    (``models.detection.images.detection_images``).

    Resampling is exact area averaging (each window pixel is the mean of the image over
    its footprint, fractional pixels weighted by their overlap), separably in float64
    through running sums (``_area_resample_columns``). On an integer box that shrinks
    along both axes, or zooms along both, this is ``cv2.resize`` with ``INTER_AREA`` (to
    float32 rounding, tested); unlike it, it takes fractional box edges as they are
    (``cv2.resize`` needs the box rounded to whole pixels) and it keeps averaging when a
    box shrinks along one axis and zooms along the other (``cv2`` then switches to its
    zooming, near-nearest-neighbour path along both). An integer box of the window's
    size returns the crop exactly; a box twice the window's size averages 2 x 2 pixels."""
    image = np.asarray(image)
    if image.ndim == 3:
        planes = [window_stack(image[..., c], boxes, shape) for c in range(image.shape[2])]
        return np.stack(planes, axis=-1)
    if image.ndim != 2:
        raise ValueError(f"expected an (H, W) or (H, W, C) image, got shape {image.shape}")
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    rows, cols = (int(v) for v in shape)
    if rows < 1 or cols < 1:
        raise ValueError(f"window shape must be positive, got {shape}")
    height, width = image.shape
    x0 = np.clip(boxes[:, 0], 0, width)
    x1 = np.clip(boxes[:, 2], 0, width)
    y0 = np.clip(boxes[:, 1], 0, height)
    y1 = np.clip(boxes[:, 3], 0, height)
    empty = ~((x1 > x0) & (y1 > y0))  # also catches NaN coordinates
    if empty.any():
        i = int(np.flatnonzero(empty)[0])
        raise ValueError(
            f"box {i} {boxes[i].tolist()} has no pixel inside the {height} x {width} image"
        )
    out = np.empty((len(boxes), rows, cols), np.float32)
    if not len(boxes):
        return out
    # Float64 once for the whole image (the products are in float64), holes set to 0.
    source = image.astype(np.float64)
    if not np.isfinite(source).all():
        np.nan_to_num(source, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    row_grid, col_grid = np.arange(rows + 1) / rows, np.arange(cols + 1) / cols
    for i, (left, top, right, bottom) in enumerate(zip(x0, y0, x1, y1, strict=True)):
        first_row, first_col = math.floor(top), math.floor(left)
        crop = source[first_row : math.ceil(bottom), first_col : math.ceil(right)]
        columns = _area_resample_columns(crop, left - first_col, right - first_col, col_grid)
        out[i] = _area_resample_columns(columns.T, top - first_row, bottom - first_row, row_grid).T
    return out
