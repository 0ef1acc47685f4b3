"""Eq. (1) of paper 000: polar returns to Cartesian points.

For beam angle theta, platform angle phi and range rho, with the optical centre offset
``c`` from the rotation axis and the scan-plane offset ``epsilon``::

    x = rho cos(theta) sin(phi - epsilon) + c sin(phi)
    y = rho cos(theta) cos(phi - epsilon) + c cos(phi)
    z = rho sin(theta)

The frame: z along the platform's rotation axis, phi measured from +y towards +x.
"""

from __future__ import annotations

import numpy as np

from models.scan.polar import PolarScan


def polar_to_cartesian(
    rho: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    c: float,
    epsilon: float,
    dtype=np.float32,
) -> np.ndarray:
    """Eq. (1) on a whole grid.

    Parameters
    ----------
    rho : ndarray of shape (n_rot, n_beam), metres
    theta : ndarray of shape (n_beam,), radians
    phi : ndarray of shape (n_rot,), radians
    c : float, metres; epsilon : float, radians

    Returns
    -------
    ndarray of shape (n_rot, n_beam, 3), metres, in ``dtype``. Invalid ranges give NaN.
    """
    rho = np.asarray(rho, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    rho_horizontal = rho * np.cos(theta)[None, :]
    shifted = phi - epsilon
    out = np.empty(rho.shape + (3,), dtype=dtype)
    out[..., 0] = rho_horizontal * np.sin(shifted)[:, None] + c * np.sin(phi)[:, None]
    out[..., 1] = rho_horizontal * np.cos(shifted)[:, None] + c * np.cos(phi)[:, None]
    out[..., 2] = rho * np.sin(theta)[None, :]
    return out


def organized_points(scan: PolarScan, dtype=np.float32) -> np.ndarray:
    """The scan as an organized grid in image layout, shape (n_beam, n_rot, 3), metres.

    Pixels without a valid return hold NaN, never a fabricated point.
    """
    rho = np.where(scan.valid, scan.range, np.nan)
    grid = polar_to_cartesian(rho, scan.theta, scan.phi, scan.c, scan.epsilon, dtype=dtype)
    return scan.to_image(grid)


def valid_points(scan: PolarScan, dtype=np.float32) -> np.ndarray:
    """The valid returns as an unorganized cloud, shape (N, 3), metres.

    Points come in image raster order (row-major over ``scan.image_shape``), so the
    k-th point belongs to the k-th True pixel of ``scan.to_image(scan.valid)``.
    """
    grid = organized_points(scan, dtype=dtype)
    return grid[scan.to_image(scan.valid)]
