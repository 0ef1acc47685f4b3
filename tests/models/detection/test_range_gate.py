"""The range gate: box ranges, per-label f / d spreads, and which peaks it keeps."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from models.detection.hough import LevelCandidates
from models.detection.range_gate import (
    _nan_percentile_rows,
    box_ranges,
    fit_gates,
    gate,
    pyramid_margin,
)


def test_box_range_is_the_near_quartile_of_valid_returns():
    depth = np.full((40, 40), np.nan, dtype=np.float32)
    depth[0:8, 0:8] = np.arange(64, dtype=np.float32).reshape(8, 8) / 10 + 1
    depth[0, 0] = 0.0  # no return
    depth[16:40, 16:40] = np.arange(24, dtype=np.float32)[None, :] + 1  # a ramp in x
    boxes = [[0, 0, 8, 8], [8, 8, 16, 16], [-5, -5, 2.5, 1.2], [16, 16, 40, 40]]
    ranges = box_ranges(boxes, depth)
    # A box of up to 8 x 8 pixels: every pixel counts.
    np.testing.assert_allclose(ranges[0], np.percentile(depth[0:8, 0:8].ravel()[1:], 25))
    assert np.isnan(ranges[1])
    # Fractional edges take the whole pixels the box touches, clipped to the image.
    np.testing.assert_allclose(ranges[2], np.percentile(depth[0:2, 0:3].ravel()[1:], 25))
    assert box_ranges(np.zeros((0, 4)), depth).shape == (0,)
    # A 24 x 24 box is sampled every 3 pixels from its middle: columns 1, 4, ..., 22.
    np.testing.assert_allclose(ranges[3], np.percentile(np.arange(1, 24, 3) + 1.0, 25))


def test_gates_are_quantiles_of_factor_over_range():
    factors = np.array([1.0, 2.0, 0.5, 0.6, 5.0])
    ranges = np.array([2.0, 4.0, 1.0, np.nan, 1.0])
    gates = fit_gates(factors, ranges, [1, 1, 1, 2, 3], 4)
    # Label 1: f/d = 0.5 for all three objects (the same physical size at 3 distances).
    np.testing.assert_allclose(gates[0], [0.5, 0.5])
    assert gates[1].tolist() == [0.0, np.inf]  # its only object has no range
    np.testing.assert_allclose(gates[2], [5.0, 5.0])
    assert gates[3].tolist() == [0.0, np.inf]  # no objects


def test_gate_keeps_sizes_that_fit_their_distance():
    depth = np.full((50, 100), 4.0, dtype=np.float32)
    depth[:, 50:] = 1.0
    boxes = np.array([[10, 10, 20, 20], [60, 10, 70, 20], [60, 30, 70, 40]], float)
    gates = np.array([[0.45, 0.55]])
    assert pyramid_margin([2.0, 1.0, 0.5]) == np.sqrt(2.0)
    keep = gate(gates, depth, margin=1.1)

    def at(scale):
        n = len(boxes)
        return LevelCandidates(
            scale, np.zeros((n, 2), int), np.ones(n, int), np.zeros(n), boxes, depth
        )

    # Level 2.0: s / d = 0.5 at 4 m (kept), 2.0 at 1 m (dropped).
    assert keep(at(2.0)).tolist() == [True, False, False]
    # Level 0.5: s / d = 0.125 at 4 m (dropped), 0.5 at 1 m (kept).
    assert keep(at(0.5)).tolist() == [False, True, True]
    # A box without any range is never dropped for it.
    depth[:, :] = np.nan
    assert keep(at(2.0)).tolist() == [True, True, True]


@pytest.mark.parametrize("q", [0.0, 10.0, 25.0, 50.0, 62.5, 90.0, 100.0])
def test_row_percentiles_equal_numpy_nanpercentile(q):
    rng = np.random.default_rng(0)
    values = rng.random((500, 64))
    values[rng.random(values.shape) < 0.6] = np.nan
    values[:3] = np.nan  # no valid value
    values[3, 1:] = np.nan  # one
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy warns on all-NaN rows
        expected = np.nanpercentile(values, q, axis=1)
    np.testing.assert_array_equal(_nan_percentile_rows(values, q), expected)
