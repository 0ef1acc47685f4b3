"""Scale from range: a pyramid level only keeps boxes whose size fits their distance.

A laser scan knows how far every pixel is. An object of physical size ``H`` at range
``d`` spans ``H / (d * alpha)`` pixels (``alpha`` rad per pixel), so the factor that
scales it to the 28 x 56 window is ``f = 28 * d * alpha / H``: ``f / d`` depends only
on the object's physical size. Training records the spread of ``f / d`` per label;
at detection a peak found at level ``s`` with range ``d`` under its box is kept only
when ``s / d`` lies in that spread (widened by the pyramid's own step). This is the
"scale coordination" of the paper's reference [30] (Zhuang et al. 2015) in its
simplest form; it removes the peaks of an object size the scene cannot contain there.

The range of a box is the 25th percentile of the valid ranges inside it: objects stand
in front of what they occlude, and chairs and desks let much of the background through
their legs. Training and detection use the same statistic, so its bias cancels.
"""

from __future__ import annotations

import numpy as np

#: Percentile of the box's ranges taken as the object's distance.
RANGE_PERCENTILE = 25.0

#: Quantiles of the training objects' ``f / d`` spanned by a label's gate.
GATE_QUANTILES = (0.02, 0.98)


#: Each box's range is taken over a grid of at most this many x this many pixels.
SAMPLES_PER_SIDE = 8


def box_ranges(boxes, depth: np.ndarray) -> np.ndarray:
    """:data:`RANGE_PERCENTILE` of the finite, positive ranges (m) inside each box
    (``[x0, y0, x1, y1]`` pixel edges, clipped to the image); NaN for a box with none.

    The box is sampled on a grid of up to :data:`SAMPLES_PER_SIDE` x
    :data:`SAMPLES_PER_SIDE` pixel centres evenly spread over it (every pixel of a box
    that small), vectorised over all boxes: detection asks this of thousands of peaks.

    boxes : ``(n, 4)``; depth : ``(H, W)`` metres (NaN or 0 = no return)
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if len(boxes) == 0:
        return np.zeros(0)
    n_rows, n_cols = depth.shape
    c0 = np.clip(np.floor(boxes[:, 0]), 0, n_cols - 1)
    c1 = np.clip(np.ceil(boxes[:, 2]), c0 + 1, n_cols)
    r0 = np.clip(np.floor(boxes[:, 1]), 0, n_rows - 1)
    r1 = np.clip(np.ceil(boxes[:, 3]), r0 + 1, n_rows)
    k = SAMPLES_PER_SIDE
    steps = (np.arange(k) + 0.5) / k
    # Grid rows / cols per box: (n, k) pixel indices (repeats when the box is smaller).
    rows = np.floor(r0[:, None] + steps[None, :] * (r1 - r0)[:, None]).astype(np.int64)
    cols = np.floor(c0[:, None] + steps[None, :] * (c1 - c0)[:, None]).astype(np.int64)
    values = depth[rows[:, :, None], cols[:, None, :]].reshape(len(boxes), -1).astype(float)
    values[~(np.isfinite(values) & (values > 0))] = np.nan
    return _nan_percentile_rows(values, RANGE_PERCENTILE)


def _nan_percentile_rows(values: np.ndarray, q: float) -> np.ndarray:
    """``np.nanpercentile(values, q, axis=1)`` (linear interpolation) for a 2-D array,
    NaN for an all-NaN row, without its per-row Python loop: sort once (NaN last) and
    interpolate at ``q / 100 * (count - 1)``, from the nearer neighbour as numpy does
    (so the result is numpy's to the bit)."""
    ordered = np.sort(values, axis=1)
    count = np.sum(~np.isnan(values), axis=1)
    position = q / 100.0 * np.maximum(count - 1, 0)
    below = np.floor(position).astype(np.int64)
    above = np.minimum(below + 1, np.maximum(count - 1, 0))
    rows = np.arange(len(values))
    low, high = ordered[rows, below], ordered[rows, above]
    fraction = position - below
    out = np.where(
        fraction >= 0.5, high - (high - low) * (1 - fraction), low + (high - low) * fraction
    )
    out[count == 0] = np.nan
    return out


def fit_gates(factors, ranges, labels, n_labels: int) -> np.ndarray:
    """``(n_labels, 2)`` low/high ``f / d`` (1/m) per label from the training objects'
    fit factors ``f``, ranges ``d`` and labels; a label without a usable object gets
    ``[0, inf]`` (no gate)."""
    factors, ranges = np.asarray(factors, float), np.asarray(ranges, float)
    labels = np.asarray(labels).reshape(-1)
    gates = np.tile([0.0, np.inf], (n_labels, 1))
    ratio = factors / ranges
    for k in range(1, n_labels + 1):
        mine = ratio[(labels == k) & np.isfinite(ratio)]
        if len(mine):
            gates[k - 1] = np.quantile(mine, GATE_QUANTILES)
    return gates


def pyramid_margin(scales) -> float:
    """Half the largest ratio between neighbouring levels, as a factor (>= 1): a level
    stands for the sizes within that factor of it."""
    scales = np.sort(np.asarray(scales, dtype=np.float64))
    if len(scales) < 2:
        return 1.0
    return float(np.sqrt(np.max(scales[1:] / scales[:-1])))


def gate(gates: np.ndarray, depth: np.ndarray, margin: float):
    """The ``keep`` callable of :func:`models.detection.hough.detect`: a candidate of
    label ``k`` at level ``s`` whose box has range ``d`` is kept when ``s / d`` lies in
    ``gates[k - 1]`` widened by ``margin``; boxes without any range are kept. The
    callable takes the boxes' :func:`box_ranges` as ``ranges`` when they are known."""

    def keep(candidates, ranges=None) -> np.ndarray:
        if len(candidates.scores) == 0:
            return np.zeros(0, dtype=bool)
        d = box_ranges(candidates.boxes, depth) if ranges is None else ranges
        ratio = candidates.scale / d
        lo = gates[candidates.labels - 1, 0] / margin
        hi = gates[candidates.labels - 1, 1] * margin
        return ~np.isfinite(ratio) | ((ratio >= lo) & (ratio <= hi))

    return keep
