"""Statistics that compare simulated captures with real ones.

The same measurements run on a real scan or frame and on a simulated one, so their
figures can stand side by side:

- range noise on planar patches: in every ``window`` x ``window`` patch of an organized
  cloud whose points fit a plane (smallest PCA eigenvalue small against the others),
  the RMS distance of the points to that plane, against the patch's mean range;
- BA value histograms on walls and on floors: pixels are classed by the direction of
  their surface normal (from the organized cloud) as floor (normal within 15 deg of
  vertical, below the sensor) or wall (normal within 15 deg of horizontal);
- the fraction of invalid returns;
- depth noise against distance for RGB-D frames: the same planar-patch residuals along
  the camera ray, binned by depth.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

#: A patch is planar when its smallest PCA eigenvalue is below this fraction of the
#: middle one (noise is flat, structure is not).
PLANARITY = 0.05


def planar_patch_noise(
    points: np.ndarray, window: int = 7, stride: int = 4, max_rms_m: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """RMS plane-fit residuals of the planar patches of an organized cloud.

    Parameters
    ----------
    points : ndarray of shape (rows, cols, 3), metres, NaN where there is no point
    window, stride : patch size and step, pixels
    max_rms_m : patches with larger residuals are taken to be non-planar, metres

    Returns
    -------
    ranges : (n_patches,) mean distance of each planar patch from the origin, metres
    rms : (n_patches,) RMS distance of its points to the fitted plane, metres
    """
    windows = sliding_window_view(points, (window, window), axis=(0, 1))[::stride, ::stride]
    patches = windows.reshape(-1, 3, window * window).transpose(0, 2, 1)  # (n, k, 3)
    complete = np.isfinite(patches).all(axis=(1, 2))
    patches = patches[complete]
    if patches.shape[0] == 0:
        return np.empty(0), np.empty(0)
    centred = patches - patches.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", centred, centred) / patches.shape[1]
    eigenvalues = np.linalg.eigvalsh(covariance)  # ascending
    planar = eigenvalues[:, 0] < PLANARITY * eigenvalues[:, 1]
    rms = np.sqrt(np.maximum(eigenvalues[:, 0], 0))
    keep = planar & (rms < max_rms_m)
    ranges = np.linalg.norm(patches.mean(axis=1), axis=1)
    return ranges[keep], rms[keep]


def organized_normals(points: np.ndarray) -> np.ndarray:
    """Surface normals of an organized cloud (rows, cols, 3) from central differences,
    unit length, NaN where a neighbour is missing."""
    down = np.full_like(points, np.nan)
    right = np.full_like(points, np.nan)
    down[1:-1] = points[2:] - points[:-2]
    right[:, 1:-1] = points[:, 2:] - points[:, :-2]
    normal = np.cross(down, right)
    with np.errstate(invalid="ignore", divide="ignore"):
        return normal / np.linalg.norm(normal, axis=-1, keepdims=True)


def floor_and_wall_masks(
    points: np.ndarray, up: np.ndarray, tolerance_deg: float = 15.0
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels on floors (normal along ``up``, below the sensor) and on walls (normal
    perpendicular to ``up``) of an organized cloud in the sensor frame."""
    normal = organized_normals(points)
    up = np.asarray(up, float) / np.linalg.norm(up)
    with np.errstate(invalid="ignore"):
        along = np.abs(normal @ up)
        height = points @ up
        floor = (along > np.cos(np.deg2rad(tolerance_deg))) & (height < -0.2)
        wall = along < np.sin(np.deg2rad(tolerance_deg))
    return floor, wall


def histogram(values: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Normalised histogram (sums to 1) of the finite values; zeros when none."""
    values = values[np.isfinite(values)]
    counts, _ = np.histogram(values, bins=bins)
    total = counts.sum()
    return counts / total if total else counts.astype(float)


def binned_median(x: np.ndarray, y: np.ndarray, edges: np.ndarray, min_count: int = 5):
    """Median of ``y`` in bins of ``x``; NaN for bins with fewer than ``min_count``."""
    out = np.full(len(edges) - 1, np.nan)
    which = np.digitize(x, edges) - 1
    for index in range(len(out)):
        chosen = y[which == index]
        if chosen.size >= min_count:
            out[index] = np.median(chosen)
    return out
