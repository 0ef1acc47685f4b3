"""Bearing-angle (BA) images (Scaramuzza, Harati and Siegwart, IROS 2007).

The bearing angle of a return P is the angle, at P, between the laser beam (from P back
to its optical centre) and the segment from P to a neighbouring return Q. Along a scan
line P and Q share the optical centre, and with beam separation ``d`` the triangle gives

    BA = arccos((rho_P - rho_Q cos d) / sqrt(rho_P^2 + rho_Q^2 - 2 rho_P rho_Q cos d))

which in float32 loses ~1e-3 rad when ``d`` is small (cancellation under the square
root and arccos's infinite slope near 0 and pi). We evaluate the same angle as

    BA = atan2(rho_Q sin d, (rho_P - rho_Q) + rho_Q (1 - cos d))

i.e. atan2(|a x b|, a . b) for a = beam reversed, b = Q - P, with 1 - cos d taken as
2 sin^2(d / 2) so that nothing cancels: no square root, no arccos, and within a few
float32 ulp everywhere. Off the scan line (horizontal and
diagonal neighbours) the two returns come from different optical centres (Eq. 1's
offset ``c``), so the angle is taken from the 3-D points in the same atan2 form.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from models.scan.polar import PolarScan


class Direction(StrEnum):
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
    """Closed form along the scan line; rho (n_beam, n_rot) in image layout.

    The denominator rho_P - rho_Q cos d cancels on smooth surfaces (rho_P ~ rho_Q), so
    it is evaluated as (rho_P - rho_Q) + rho_Q * 2 sin^2(d / 2): the range difference is
    exact in float32 and the small factor comes from float64 per row.
    """
    rho = rho.astype(np.float32, copy=False)
    rho_q = _shifted(rho, Direction.vertical.offset)
    separation = np.abs(np.diff(theta_rows, prepend=np.nan))
    sin_d = np.sin(separation).astype(np.float32)[:, None]
    versine = (2 * np.sin(separation / 2) ** 2).astype(np.float32)[:, None]  # 1 - cos d
    return np.arctan2(rho_q * sin_d, (rho - rho_q) + rho_q * versine)


def _shifted_vector(values: np.ndarray, step: int) -> np.ndarray:
    """``out[k] = values[k + step]``, NaN off the end (1-D, float64)."""
    return _shifted(values[:, None], (step, 0))[:, 0]


def _point_bearing_angle(rho: np.ndarray, scan: PolarScan, offset: tuple[int, int]) -> np.ndarray:
    """3-D form for neighbours on other scan lines; rho (n_beam, n_rot) image layout.

    Q - P is a small difference of large coordinates. Rather than forming both points
    (float64 needed, and slow), it is expanded as

        Q - P = (rho_Q - rho_P) d_Q + rho_P (d_Q - d_P) + (o_Q - o_P)

    where every term is already small: the range difference is exact in float32, and
    the direction and origin differences are separable in (row, column) and taken in
    float64 on the 1-D angle vectors. All full-image arithmetic is then float32.
    """
    f32 = np.float32
    d_row, d_col = offset
    theta, phi = scan.image_theta, scan.phi
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    sin_p, cos_p = np.sin(phi - scan.epsilon), np.cos(phi - scan.epsilon)
    cos_tq, sin_tq = _shifted_vector(cos_t, d_row), _shifted_vector(sin_t, d_row)
    sin_pq, cos_pq = _shifted_vector(sin_p, d_col), _shifted_vector(cos_p, d_col)

    def outer(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return rows.astype(f32)[:, None] * cols.astype(f32)[None, :]

    # Beam directions d = (cos t sin(p - e), cos t cos(p - e), sin t) at P and at Q.
    d_x, d_y, d_z = outer(cos_t, sin_p), outer(cos_t, cos_p), sin_t.astype(f32)[:, None]
    dq_x, dq_y, dq_z = outer(cos_tq, sin_pq), outer(cos_tq, cos_pq), sin_tq.astype(f32)[:, None]
    # d_Q - d_P = cos t_Q (s_Q - s_P) + (cos t_Q - cos t_P) s_P, per component.
    delta_x = outer(cos_tq, sin_pq - sin_p) + outer(cos_tq - cos_t, sin_p)
    delta_y = outer(cos_tq, cos_pq - cos_p) + outer(cos_tq - cos_t, cos_p)
    delta_z = (sin_tq - sin_t).astype(f32)[:, None]
    # Origins o = c (sin p, cos p, 0) depend on the column only.
    origin_x = (scan.c * (_shifted_vector(np.sin(phi), d_col) - np.sin(phi))).astype(f32)
    origin_y = (scan.c * (_shifted_vector(np.cos(phi), d_col) - np.cos(phi))).astype(f32)

    rho = rho.astype(f32, copy=False)
    rho_step = _shifted(rho, offset) - rho
    b_x = rho_step * dq_x + rho * delta_x + origin_x
    b_y = rho_step * dq_y + rho * delta_y + origin_y
    b_z = rho_step * dq_z + rho * delta_z
    # a = -d, so |a x b| = |d x b| and a . b = -(d . b).
    cross = np.sqrt(
        (d_y * b_z - d_z * b_y) ** 2 + (d_z * b_x - d_x * b_z) ** 2 + (d_x * b_y - d_y * b_x) ** 2
    )
    dot = -(d_x * b_x + d_y * b_y + d_z * b_z)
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
