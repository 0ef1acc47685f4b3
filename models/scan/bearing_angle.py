"""Bearing-angle (BA) images (Scaramuzza, Harati and Siegwart, IROS 2007).

The bearing angle of a return P is the angle, at P, between the laser beam (from P back
to its optical centre) and the segment from P to a neighbouring return Q. Along a scan
line P and Q share the optical centre, and with beam separation ``d`` the triangle gives

    BA = arccos((rho_P - rho_Q cos d) / sqrt(rho_P^2 + rho_Q^2 - 2 rho_P rho_Q cos d))

which in float32 loses ~1e-3 rad when ``d`` is small (cancellation under the square
root and arccos's infinite slope near 0 and pi). We evaluate the same angle as

    BA = atan2(rho_Q sin d, rho_P - rho_Q cos d)

i.e. atan2(|a x b|, a . b) for a = beam reversed, b = Q - P: no square root, no
arccos, and accurate to float32 rounding everywhere. Off the scan line (horizontal and
diagonal neighbours) the two returns come from different optical centres (Eq. 1's
offset ``c``), so the angle is taken from the 3-D points in the same atan2 form.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from models.scan.geometry import beam_directions, beam_origins
from models.scan.polar import PolarScan


class Direction(str, Enum):
    """Which neighbour Q of each pixel defines the segment, in image layout."""

    vertical = "vertical"  # the next beam up the same scan line (row - 1): the paper's BA
    horizontal = "horizontal"  # the previous platform angle (column - 1)
    diagonal = "diagonal"  # up and left (row - 1, column - 1)
    antidiagonal = "antidiagonal"  # up and right (row - 1, column + 1)

    @property
    def offset(self) -> tuple[int, int]:
        """(row, column) step from a pixel to its neighbour Q."""
        return _OFFSETS[self]


_OFFSETS = {
    Direction.vertical: (-1, 0),
    Direction.horizontal: (0, -1),
    Direction.diagonal: (-1, -1),
    Direction.antidiagonal: (-1, 1),
}


def _shifted(image: np.ndarray, offset: tuple[int, int]) -> np.ndarray:
    """``out[r, c] = image[r + dr, c + dc]``, NaN where that falls off the image."""
    d_row, d_col = offset
    out = np.full_like(image, np.nan)
    n_rows, n_cols = image.shape[:2]
    dst_r = slice(max(0, -d_row), n_rows - max(0, d_row))
    src_r = slice(max(0, d_row), n_rows - max(0, -d_row))
    dst_c = slice(max(0, -d_col), n_cols - max(0, d_col))
    src_c = slice(max(0, d_col), n_cols - max(0, -d_col))
    out[dst_r, dst_c] = image[src_r, src_c]
    return out


def _scan_line_bearing_angle(rho: np.ndarray, theta_rows: np.ndarray) -> np.ndarray:
    """Closed form along the scan line; rho (n_beam, n_rot) in image layout."""
    rho = rho.astype(np.float32, copy=False)
    rho_q = _shifted(rho, Direction.vertical.offset)
    separation = np.abs(np.diff(theta_rows, prepend=np.nan)).astype(np.float32)[:, None]
    return np.arctan2(rho_q * np.sin(separation), rho - rho_q * np.cos(separation))


def _point_bearing_angle(
    rho: np.ndarray, scan: PolarScan, offset: tuple[int, int]
) -> np.ndarray:
    """3-D form for neighbours on other scan lines; rho (n_beam, n_rot) image layout."""
    directions = scan.to_image(beam_directions(scan.theta, scan.phi, scan.epsilon))
    origins = beam_origins(scan.phi, scan.c)[None, :, :]
    # Points relative to the optical centre of their column.
    points = (origins + rho[..., None] * directions).astype(np.float32)
    to_q = _shifted(points, offset) - points
    back = -directions.astype(np.float32)
    ax, ay, az = back[..., 0], back[..., 1], back[..., 2]
    bx, by, bz = to_q[..., 0], to_q[..., 1], to_q[..., 2]
    cross = np.sqrt((ay * bz - az * by) ** 2 + (az * bx - ax * bz) ** 2 + (ax * by - ay * bx) ** 2)
    dot = ax * bx + ay * by + az * bz
    return np.arctan2(cross, dot)


def bearing_angle_image(
    scan: PolarScan,
    direction: Direction | str = Direction.vertical,
    range_image: np.ndarray | None = None,
) -> np.ndarray:
    """BA image of a scan.

    Parameters
    ----------
    scan : PolarScan
    direction : Direction or its name
        The neighbour that defines the segment; ``vertical`` (along the scan line) is
        the paper's BA image.
    range_image : ndarray of shape (n_beam, n_rot), optional
        Ranges in image layout to use instead of the scan's raw returns, e.g. the
        hole-filled depth image. NaN marks a missing return.

    Returns
    -------
    ndarray of shape (n_beam, n_rot), float32, radians in [0, pi]. NaN where the pixel
    or its neighbour has no return, or the neighbour lies outside the image.
    """
    direction = Direction(direction)
    if range_image is None:
        range_image = scan.to_image(np.where(scan.valid, scan.range, np.nan))
    elif range_image.shape != scan.image_shape:
        raise ValueError(f"range_image must have shape {scan.image_shape}, got {range_image.shape}")
    with np.errstate(invalid="ignore"):
        if direction is Direction.vertical:
            ba = _scan_line_bearing_angle(range_image, scan.image_theta)
        else:
            ba = _point_bearing_angle(range_image, scan, direction.offset)
    return ba.astype(np.float32, copy=False)
