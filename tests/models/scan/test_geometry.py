import numpy as np
import pytest

from models.scan.geometry import organized_points, polar_to_cartesian, valid_points
from models.scan.images import render_scan_images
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


@pytest.mark.parametrize("descending", [False, True])
def test_a_mirrored_scan_is_the_mirror_image_scene(rng, descending):
    """``PolarScan.mirrored``: every return at ``(-x, y, z)`` of its original, in the
    mirrored image column; the BA and depth images (holes and their filling included)
    and the reflectance are the originals' with the columns reversed."""
    rho = rng.uniform(0.5, 8.0, size=(60, 30)).astype(np.float32)
    rho[rng.random(rho.shape) < 0.1] = np.nan  # holes
    theta = np.deg2rad(np.linspace(-30.0, 20.0, 30))
    theta = theta[::-1] if descending else theta
    phi = np.deg2rad(np.linspace(-50.0, 40.0, 60))
    scan = PolarScan(rho, theta, phi, rng.uniform(0, 1, rho.shape), c=0.02, epsilon=0.07)
    mirror = scan.mirrored()
    assert mirror.epsilon == -scan.epsilon and mirror.c == scan.c
    flipped = organized_points(scan, dtype=np.float64)[:, ::-1] * np.array([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(organized_points(mirror, dtype=np.float64), flipped, atol=1e-9)
    images, mirrored = render_scan_images(scan), render_scan_images(mirror)
    np.testing.assert_array_equal(mirrored.bearing_angle, images.bearing_angle[:, ::-1])
    np.testing.assert_array_equal(mirrored.depth.metres, images.depth.metres[:, ::-1])
    reflectance = scan.to_image(scan.reflectance)[:, ::-1]
    np.testing.assert_array_equal(mirror.to_image(mirror.reflectance), reflectance)
    assert mirror.mirrored().phi.tolist() == scan.phi.tolist()
