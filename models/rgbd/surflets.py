"""Surflet-pair histograms: the holistic 3-D shape descriptor of paper 001 (Sec. 2.2.3),
after Wahl, Hillenbrand and Hirzinger (3DIM 2003).

For ``n_pairs`` random pairs of distinct points ``(p_i, n_i), (p_j, n_j)`` of a cloud
with normals, with ``d = p_j - p_i``, four numbers: the angle between the normals, the
angles between each normal and ``d``, and ``|d|`` divided by the largest ``|d|`` among
the sampled pairs. Angles (0-180 deg) and the distance ratio (0-1) are each cut into
``bins`` equal bins (the paper: 5), and the pair counts in the ``bins ** 4`` cells (625)
normalised to sum 1. The paper's description is used as written: Wahl et al. express
the same pair in a Darboux frame, which makes the angles signed; the unsigned angles
here need no choice of which point of the pair comes first beyond the random order.
"""

from __future__ import annotations

import numpy as np

DEFAULT_PAIRS = 20_000
DEFAULT_BINS = 5


def _angle_bin(cosine: np.ndarray, bins: int) -> np.ndarray:
    angle = np.arccos(np.clip(cosine, -1.0, 1.0))
    return np.minimum((angle * (bins / np.pi)).astype(np.int64), bins - 1)


def surflet_features(
    points: np.ndarray, normals: np.ndarray, pairs: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The pair features of ``pairs`` (m, 2) indices into ``points`` / ``normals`` (n, 3)
    (unit normals, metres): cosines ``n_i . n_j``, ``n_i . d^``, ``n_j . d^`` and the
    distance ``|d|`` (m,) each; a zero-length ``d`` has cosines 0."""
    first, second = points[pairs[:, 0]], points[pairs[:, 1]]
    n_first, n_second = normals[pairs[:, 0]], normals[pairs[:, 1]]
    difference = second - first
    distance = np.linalg.norm(difference, axis=1)
    unit = difference / np.where(distance > 0, distance, 1.0)[:, None]
    return (
        np.sum(n_first * n_second, axis=1),
        np.sum(n_first * unit, axis=1),
        np.sum(n_second * unit, axis=1),
        distance,
    )


def surflet_histogram(
    points: np.ndarray,
    normals: np.ndarray,
    n_pairs: int = DEFAULT_PAIRS,
    bins: int = DEFAULT_BINS,
    rng: np.random.Generator | int = 0,
) -> np.ndarray:
    """The surflet-pair histogram (bins ** 4,) float64 of ``points`` (n, 3) metres with
    unit ``normals`` (n, 3), from ``n_pairs`` pairs drawn by ``rng``; sums to 1 (all
    zeros for fewer than two points). Cell index
    ``((a_normals * bins + a_i) * bins + a_j) * bins + distance``."""
    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    if points.shape != normals.shape or points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(
            f"points and normals must both be (n, 3), got {points.shape}, {normals.shape}"
        )
    if not (np.isfinite(points).all() and np.isfinite(normals).all()):
        raise ValueError("points and normals must be finite (drop points without a normal)")
    histogram = np.zeros(bins**4)
    if len(points) < 2:
        return histogram
    rng = np.random.default_rng(rng)
    first = rng.integers(0, len(points), n_pairs)
    # A second point different from the first: shift by 1..n-1 around the cloud.
    second = (first + rng.integers(1, len(points), n_pairs)) % len(points)
    cos_normals, cos_first, cos_second, distance = surflet_features(
        points, normals, np.stack([first, second], axis=1)
    )
    longest = distance.max()
    ratio = distance / longest if longest > 0 else distance
    cell = _angle_bin(cos_normals, bins)
    for part in (_angle_bin(cos_first, bins), _angle_bin(cos_second, bins)):
        cell = cell * bins + part
    cell = cell * bins + np.minimum((ratio * bins).astype(np.int64), bins - 1)
    histogram += np.bincount(cell, minlength=bins**4)
    return histogram / histogram.sum()
