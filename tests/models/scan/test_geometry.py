import numpy as np
import pytest

from models.scan.geometry import organized_points, polar_to_cartesian, valid_points
from models.scan.polar import PolarScan


@pytest.mark.parametrize(
    ("rho", "theta_deg", "phi_deg", "c", "eps_deg", "expected"),
    [
        # Straight ahead of a centred scanner: the point lies on +y.
        (2.0, 0.0, 0.0, 0.0, 0.0, (0.0, 2.0, 0.0)),
        # phi = 90 deg turns the scan plane onto +x; the offset c adds along +x too.
        (2.0, 0.0, 90.0, 0.01, 0.0, (2.01, 0.0, 0.0)),
        # Straight up: only z, plus the centre offset at phi = 0 on +y.
        (3.0, 90.0, 0.0, 0.01, 4.0, (0.0, 0.01, 3.0)),
        # By hand: cos30 = 0.8660254, sin(-4deg) = -0.0697565, cos4deg = 0.9975641:
        # x = 4 * 0.8660254 * -0.0697565, y = 4 * 0.8660254 * 0.9975641 + 0.01, z = 2.
        (4.0, 30.0, 0.0, 0.01, 4.0, (-0.2416435, 3.4656632, 2.0)),
    ],
)
def test_eq1_against_hand_worked_points(rho, theta_deg, phi_deg, c, eps_deg, expected):
    point = polar_to_cartesian(
        np.array([[rho]]),
        np.deg2rad([theta_deg]),
        np.deg2rad([phi_deg]),
        c=c,
        epsilon=np.deg2rad(eps_deg),
        dtype=np.float64,
    )[0, 0]
    np.testing.assert_allclose(point, expected, atol=1e-6)  # 7-digit hand values


def test_without_offsets_range_and_angles_are_spherical(rng):
    rho = rng.uniform(0.5, 30, size=(50, 40))
    theta = np.linspace(-1.5, 1.5, 40)
    phi = np.linspace(-3.0, 3.0, 50)
    points = polar_to_cartesian(rho, theta, phi, 0.0, 0.0, dtype=np.float64)
    np.testing.assert_allclose(np.linalg.norm(points, axis=-1), rho, rtol=1e-12)
    np.testing.assert_allclose(np.arcsin(points[..., 2] / rho), np.broadcast_to(theta, rho.shape))
    azimuth = np.arctan2(points[..., 0], points[..., 1])
    np.testing.assert_allclose(azimuth, np.broadcast_to(phi[:, None], rho.shape), atol=1e-12)


def test_organized_grid_is_in_image_layout_with_nan_holes():
    rho = np.array([[1.0, 2.0, 0.0], [4.0, np.nan, 6.0]], dtype=np.float32)
    scan = PolarScan(range=rho, theta=np.array([-0.1, 0.0, 0.1]), phi=np.array([0.0, 0.1]))
    grid = organized_points(scan)
    assert grid.shape == (3, 2, 3)
    # Row 0 is the highest theta (file beam 2), column 1 is phi[1].
    expected = polar_to_cartesian(rho, scan.theta, scan.phi, scan.c, scan.epsilon)
    np.testing.assert_allclose(grid[0, 1], expected[1, 2])
    assert np.isnan(grid[0, 0]).all()  # beam 2 of rotation 0 had range 0
    assert np.isnan(grid[1, 1]).all()
    cloud = valid_points(scan)
    assert cloud.shape == (4, 3)
    assert np.isfinite(cloud).all()
