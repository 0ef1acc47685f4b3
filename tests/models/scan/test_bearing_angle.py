"""BA against closed-form geometry: planes at known incidence, a wall-floor corner."""

import numpy as np
import pytest

from models.scan.bearing_angle import Direction, bearing_angle_image
from models.scan.polar import PolarScan


def wall_scan(distance=3.0, theta_deg=(-40, 40), phi_deg=(-30, 30), step_deg=0.5, c=0.0, eps=0.0):
    """Ranges of a wall y = distance seen by a scanner at the origin (exact, float64)."""
    theta = np.deg2rad(np.arange(theta_deg[0], theta_deg[1] + 1e-9, step_deg))
    phi = np.deg2rad(np.arange(phi_deg[0], phi_deg[1] + 1e-9, step_deg))
    # Solve Eq. (1) for rho with y = distance: rho cos(t) cos(p - e) + c cos(p) = distance.
    rho = (distance - c * np.cos(phi)[:, None]) / (
        np.cos(theta)[None, :] * np.cos(phi - eps)[:, None]
    )
    return PolarScan(range=rho, theta=theta, phi=phi, c=c, epsilon=eps)


def test_wall_along_scan_line_gives_right_angle_plus_elevation():
    scan = wall_scan()
    ba = bearing_angle_image(scan)
    theta_rows = scan.image_theta
    # Row 0 has no neighbour above; every other row: BA = pi/2 + theta. The tolerance is
    # the float32 storage of the ranges (contract), not the formula: a relative range
    # error of 6e-8 moves the angle by up to 2 * 6e-8 / (0.5 deg) = 1.4e-5 rad.
    assert np.isnan(ba[0]).all()
    expected = np.broadcast_to((np.pi / 2 + theta_rows)[1:, None], ba[1:].shape)
    np.testing.assert_allclose(ba[1:], expected, atol=1.5e-5)


def test_wall_horizontally_gives_right_angle_minus_azimuth():
    scan = wall_scan(theta_deg=(0, 0))
    ba = bearing_angle_image(scan, Direction.horizontal)
    assert np.isnan(ba[:, 0]).all()
    np.testing.assert_allclose(ba[0, 1:], np.pi / 2 - scan.phi[1:], atol=1.5e-5)


@pytest.mark.parametrize("direction", list(Direction))
def test_every_direction_on_a_plane_matches_float64_vector_angles(direction):
    """With Eq. (1)'s offsets the angle is checked against an independent float64
    computation: arccos of the normalised dot product of the two 3-D vectors."""
    scan = wall_scan(c=0.01, eps=np.deg2rad(4.0), step_deg=1.0)
    from models.scan.geometry import polar_to_cartesian

    points = scan.to_image(
        polar_to_cartesian(scan.range, scan.theta, scan.phi, scan.c, scan.epsilon, np.float64)
    )
    origins = np.stack([scan.c * np.sin(scan.phi), scan.c * np.cos(scan.phi), 0 * scan.phi], -1)
    d_row, d_col = direction.offset
    rows, cols = np.mgrid[1 : points.shape[0] - 1, 1 : points.shape[1] - 1]
    p = points[rows, cols]
    q = points[rows + d_row, cols + d_col]
    back = origins[cols] - p
    seg = q - p
    cosine = (back * seg).sum(-1) / np.linalg.norm(back, axis=-1) / np.linalg.norm(seg, axis=-1)
    truth = np.arccos(np.clip(cosine, -1, 1))
    ba = bearing_angle_image(scan, direction)
    np.testing.assert_allclose(ba[rows, cols], truth, atol=2e-5)


def test_corner_between_floor_and_wall_is_a_step():
    """Scan line at phi = 0 hitting a floor z = -h, then a wall y = d."""
    h, d = 1.0, 4.0
    theta = np.deg2rad(np.arange(-60.0, 40.0 + 1e-9, 0.5))
    to_floor = h / np.sin(-np.minimum(theta, -1e-9))
    to_wall = d / np.cos(theta)
    rho = np.where((theta < 0) & (to_floor < to_wall), to_floor, to_wall)
    scan = PolarScan(range=rho[None, :], theta=theta, phi=np.zeros(1), c=0.0, epsilon=0.0)
    ba = bearing_angle_image(scan)[:, 0]
    rows_theta = scan.image_theta
    on_floor = rows_theta < np.arctan2(-h, d) - 0.01
    on_wall = rows_theta > np.arctan2(-h, d) + 0.02
    on_wall[0] = False
    # On the floor the segment runs along +y: BA = pi + theta; on the wall pi/2 + theta.
    np.testing.assert_allclose(ba[on_floor], np.pi + rows_theta[on_floor], atol=1.5e-5)
    np.testing.assert_allclose(ba[on_wall], np.pi / 2 + rows_theta[on_wall], atol=1.5e-5)
    corner = np.arctan2(-h, d)
    assert np.pi / 2 + corner < 1.5 and np.pi + corner > 2.8  # a step of pi / 2


def test_missing_return_or_neighbour_gives_nan():
    scan_ranges = np.full((3, 5), 2.0)
    scan_ranges[1, 2] = 0.0
    scan = PolarScan(range=scan_ranges, theta=np.linspace(0, 0.4, 5), phi=np.linspace(0, 0.2, 3))
    ba = bearing_angle_image(scan)
    hole_row = 4 - 2  # file beam 2 lands in image row 2 (theta descending)
    assert np.isnan(ba[hole_row, 1])  # the hole itself
    assert np.isnan(ba[hole_row + 1, 1])  # its neighbour below uses it as Q
    assert np.isfinite(ba[hole_row + 2, 1])


def test_half_angle_form_is_float32_accurate_where_textbook_arccos_is_not():
    """0.1 deg beam spacing at 5-25 m: the float32 textbook formula loses ~1e-3 rad."""
    rng = np.random.default_rng(7)
    theta = np.deg2rad(np.arange(0, 30, 0.1))
    rho64 = 5 + 20 * rng.random((1, theta.size))
    scan = PolarScan(range=rho64, theta=theta, phi=np.zeros(1), c=0.0, epsilon=0.0)
    rho = scan.to_image(scan.range.astype(np.float64))[:, 0]  # exactly what BA sees
    p, q = rho[1:], rho[:-1]
    delta = np.deg2rad(0.1)
    truth = np.arccos((p - q * np.cos(delta)) / np.sqrt(p * p + q * q - 2 * p * q * np.cos(delta)))
    ours = bearing_angle_image(scan)[1:, 0].astype(np.float64)
    p32, q32, d32 = p.astype(np.float32), q.astype(np.float32), np.float32(delta)
    textbook = np.arccos(
        (p32 - q32 * np.cos(d32)) / np.sqrt(p32 * p32 + q32 * q32 - 2 * p32 * q32 * np.cos(d32))
    )
    assert np.abs(ours - truth).max() < 1e-6
    assert np.nanmax(np.abs(textbook - truth)) > 1e-4
