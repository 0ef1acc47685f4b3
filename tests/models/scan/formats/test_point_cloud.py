import numpy as np
import open3d as o3d
import pytest

from models.scan.formats import read_scan
from models.scan.formats.point_cloud import (
    points_to_bytes,
    project_to_polar,
    read_points,
    scanner_frame_rotation,
    write_points,
)
from models.scan.geometry import polar_to_cartesian, valid_points


@pytest.mark.parametrize("suffix", [".ply", ".pcd"])
def test_points_round_trip_through_open3d(tmp_path, rng, suffix):
    points = rng.normal(size=(500, 3))
    path = write_points(points, tmp_path / f"cloud{suffix}")
    back, intensity = read_points(path)
    np.testing.assert_allclose(back, points, rtol=1e-6)  # PCD stores float32
    assert intensity is None
    reference = np.asarray(o3d.io.read_point_cloud(str(path)).points)
    np.testing.assert_allclose(reference, points)


def test_ply_bytes_parse_with_open3d(tmp_path, rng):
    points = rng.normal(size=(50, 3)).astype(np.float32)
    (tmp_path / "p.ply").write_bytes(points_to_bytes(points))
    cloud = o3d.io.read_point_cloud(str(tmp_path / "p.ply"))
    np.testing.assert_allclose(np.asarray(cloud.points), points, rtol=1e-6)


def test_projection_recovers_a_polar_grid(rng):
    theta = np.deg2rad(np.arange(-30, 30.01, 1.0))
    phi = np.deg2rad(np.arange(-60, 60.01, 1.0))
    rho = rng.uniform(1, 10, (phi.size, theta.size))
    rho[5, 5] = 0  # a missing return
    cloud = polar_to_cartesian(rho, theta, phi, 0.0, 0.0, np.float64).reshape(-1, 3)
    cloud = cloud[rho.ravel() > 0]
    scan = project_to_polar(cloud, resolution_deg=1.0)
    assert scan.range.shape == rho.shape
    np.testing.assert_allclose(scan.theta, theta, atol=1e-9)
    np.testing.assert_allclose(scan.phi, phi, atol=1e-9)
    np.testing.assert_allclose(scan.range, rho.astype(np.float32), rtol=1e-6)
    assert not scan.valid[5, 5] and scan.valid.sum() == rho.size - 1


def test_projection_keeps_the_nearest_return_per_cell():
    far, near = np.array([[0.0, 5.0, 0.0]]), np.array([[0.0, 2.0, 0.0]])
    scan = project_to_polar(np.vstack([far, near, [[1.0, 5.0, 0.5]]]), resolution_deg=1.0)
    assert np.nanmin(scan.range[scan.valid]) == pytest.approx(2.0)
    assert scan.valid.sum() == 2


def test_camera_frame_axes():
    rotation = scanner_frame_rotation(up_axis="-y", forward_axis="+z")
    # Camera: x right, y down, z forward -> scanner: x right, y forward, z up.
    np.testing.assert_allclose(rotation @ [0, 0, 1], [0, 1, 0])
    np.testing.assert_allclose(rotation @ [0, -1, 0], [0, 0, 1])
    np.testing.assert_allclose(rotation @ [1, 0, 0], [1, 0, 0])
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="must differ"):
        scanner_frame_rotation("+z", "-z")


def test_projected_points_stay_within_half_a_cell(rng):
    points = rng.uniform(-5, 5, size=(3000, 3))
    points[:, 1] = np.abs(points[:, 1]) + 1  # in front of the scanner
    scan = project_to_polar(points, resolution_deg=0.5)
    back = valid_points(scan)
    ranges = np.linalg.norm(back, axis=1)
    # Every projected point is some input point moved by at most rho * res / sqrt(2).
    nearest = np.min(np.linalg.norm(back[:, None, :] - points[None, :, :], axis=2), axis=1)
    assert np.all(nearest <= ranges * np.deg2rad(0.5) / np.sqrt(2) + 1e-9)


@pytest.mark.realdata
def test_real_room_scan_projects(real_data):
    """room_scan1 is a rotating vertical-fan laser (like paper 000's): beams 0.972 deg
    apart in elevation, fans about 1.21 deg apart in azimuth. On that native grid the
    projection is nearly dense; at a finer grid it would be mostly holes."""
    path = real_data / "pcl_data" / "room_scan1.pcd"
    points, _ = read_points(path)
    scan = read_scan(path, resolution_deg=(0.972, 1.21))
    assert scan.valid.sum() <= len(points)
    assert scan.n_beam == 181  # -88 .. +88 deg elevation
    assert scan.valid_fraction > 0.9
    assert np.rad2deg(scan.phi[-1] - scan.phi[0]) > 350


@pytest.mark.realdata
def test_real_organized_kinect_cloud_projects_in_camera_frame(real_data):
    path = real_data / "pcl_data" / "region_growing_rgb_tutorial.pcd"
    scan = read_scan(path, resolution_deg=0.2, up_axis="-y", forward_axis="+z")
    # A Kinect sees about 57 x 43 degrees.
    assert 40 < np.rad2deg(np.ptp(scan.phi)) < 70
    assert 30 < np.rad2deg(np.ptp(scan.theta)) < 55
    assert scan.reflectance is not None
