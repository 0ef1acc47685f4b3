"""3DTK "uos" organized scans (``scanNNN.3d``) as polar scans.

The files come from a 2-D SICK scanner *pitched* by a servo (Kurt3D style): each scan
line is a horizontal 180 deg fan of beams (yaw), and the servo steps the fan's pitch.
A ``.3d`` file is ASCII ``x y z`` in centimetres, one point per line, scan line after
scan line, in 3DTK's left-handed frame (x right, y up, z forward).

Mapping onto the polar contract (Eq. 1 with c = 0, epsilon = 0): the platform's
rotation axis is the servo's pitch axis, so it becomes our z axis, and

    theta = -yaw   (beam angle in the scanning plane; +theta is to the left)
    phi   = pitch  (rotation angle; 0 = looking straight ahead, + = up)
    x = up, y = forward, z = left  (right-handed), i.e.
    (x, y, z)_scandet = (y, z, -x)_3dtk.

Eq. (1) then reproduces every 3DTK point exactly: x = rho cos(theta) sin(phi) is the
height, y = rho cos(theta) cos(phi) the forward distance, z = rho sin(theta) the
lateral offset. Images follow the image convention (rows = theta, highest at the top),
so the picture is the usual camera-like view rotated 90 deg clockwise: the scanner's
left is at the top, "up" is to the right; ``np.rot90(image)`` gives the upright view.

The grid angles are recovered from the data: the median over a column of the points'
yaw and the median over a row of their pitch (on the real scans the spread within a
column or row is below 0.001 deg, i.e. the grid is regular).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from models.scan.polar import PolarScan

#: 3DTK writes no-return readings near the LMS's 32.767 m ceiling (3276 cm).
DEFAULT_MAX_RANGE_M = 32.0
#: 3DTK's own viewer hides returns nearer than 48 cm (config.ini ``min=48``): on the
#: example scans they are the robot's own frame at the edges of the fan.
DEFAULT_MIN_RANGE_M = 0.48


def _beams_per_line(yaw: np.ndarray) -> int:
    """Length of one scan line: where the yaw sweep jumps back to its start."""
    jumps = np.nonzero(np.abs(np.diff(yaw)) > np.deg2rad(90))[0]
    if jumps.size == 0:
        return yaw.size
    return int(jumps[0]) + 1


def read_threedtk(
    path: str | Path,
    n_beam: int | None = None,
    min_range: float | None = DEFAULT_MIN_RANGE_M,
    max_range: float | None = DEFAULT_MAX_RANGE_M,
) -> PolarScan:
    """Read a 3DTK ``.3d`` organized scan.

    Parameters
    ----------
    path : the ``.3d`` file (x y z in cm per line, optionally followed by more columns)
    n_beam : beams per scan line; detected from the yaw sweep when omitted
    min_range, max_range : metres; returns outside are marked invalid

    Returns a :class:`PolarScan` with ``range`` (n_lines, n_beam), c = epsilon = 0.
    """
    path = Path(path)
    try:
        table = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: not a 3DTK .3d file (x y z per line): {exc}") from exc
    if table.shape[1] < 3 or table.shape[0] < 2:
        raise ValueError(f"{path}: expected at least two lines of 'x y z', got {table.shape}")
    x3, y3, z3 = (table[:, k] / 100.0 for k in range(3))
    ours = np.stack([y3, z3, -x3], axis=1)  # up, forward, left
    rho = np.linalg.norm(ours, axis=1)
    yaw = np.arctan2(x3, np.hypot(y3, z3))
    n_beam = n_beam or _beams_per_line(yaw)
    if table.shape[0] % n_beam:
        raise ValueError(
            f"{path}: {table.shape[0]} points do not split into scan lines of {n_beam} beams"
        )
    shape = (table.shape[0] // n_beam, n_beam)
    rho = rho.reshape(shape)
    theta_all = np.arcsin(np.clip(ours[:, 2] / np.where(rho.ravel() > 0, rho.ravel(), 1), -1, 1))
    phi_all = np.arctan2(ours[:, 0], ours[:, 1])
    usable = (rho > 0).ravel()
    if max_range is not None:
        usable &= (rho <= max_range).ravel()
    theta_grid = np.where(usable, theta_all, np.nan).reshape(shape)
    phi_grid = np.where(usable, phi_all, np.nan).reshape(shape)
    with np.errstate(all="ignore"):
        theta = np.nanmedian(theta_grid, axis=0)
        phi = np.nanmedian(phi_grid, axis=1)
    theta = _fill_missing_angles(theta, "beam")
    phi = _fill_missing_angles(phi, "scan line")
    return PolarScan(
        range=rho.astype(np.float32),
        theta=theta,
        phi=phi,
        c=0.0,
        epsilon=0.0,
        min_range=min_range,
        max_range=max_range,
    )


def _fill_missing_angles(angles: np.ndarray, what: str) -> np.ndarray:
    """Interpolate the angle of a column/row that had no usable return."""
    known = np.isfinite(angles)
    if known.sum() < 2:
        raise ValueError(f"cannot recover the {what} angles: fewer than two have returns")
    index = np.arange(angles.size)
    slope, intercept = np.polyfit(index[known], angles[known], 1)
    return np.where(known, angles, slope * index + intercept)
