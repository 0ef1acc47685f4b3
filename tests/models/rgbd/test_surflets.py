"""Surflet-pair histograms against closed-form geometry: a plane and a sphere."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from models.rgbd.surflets import surflet_features, surflet_histogram


def _cells(histogram, bins=5):
    return histogram.reshape(bins, bins, bins, bins)


def _sphere(n, radius, rng):
    points = rng.normal(size=(n, 3))
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    return radius * normals, normals


def test_plane_puts_every_pair_at_parallel_normals_and_right_angles():
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-1, 1, (500, 2)), np.zeros(500)])
    normals = np.tile([0.0, 0.0, 1.0], (500, 1))
    cells = _cells(surflet_histogram(points, normals, n_pairs=5000, rng=2))
    # Normals parallel: angle 0 -> bin 0; each normal at 90 deg to d -> bin 2 of 5.
    assert cells[0, 2, 2].sum() == pytest.approx(1.0)
    assert cells.sum() == pytest.approx(1.0)


def test_sphere_pairs_follow_the_central_angle():
    """On a sphere with outward normals a pair at central angle t has normals t apart and
    each normal at 90 deg -+ t/2 to d; |d| = 2 r sin(t/2). Checked per pair against t
    taken from the positions alone, and the marginal of t against its closed form
    P(t in [a, b]) = (cos a - cos b) / 2 for uniform points."""
    rng = np.random.default_rng(3)
    points, normals = _sphere(4000, 0.3, rng)
    pairs = np.stack([rng.integers(0, 4000, 200_000), rng.integers(0, 4000, 200_000)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    cos_normals, cos_first, cos_second, distance = surflet_features(points, normals, pairs)
    t = np.arccos(np.clip(np.sum(points[pairs[:, 0]] * points[pairs[:, 1]], axis=1) / 0.09, -1, 1))
    np.testing.assert_allclose(np.arccos(np.clip(cos_normals, -1, 1)), t, atol=1e-6)
    np.testing.assert_allclose(np.degrees(np.arccos(cos_first)), 90 + np.degrees(t) / 2, atol=1e-4)
    np.testing.assert_allclose(np.degrees(np.arccos(cos_second)), 90 - np.degrees(t) / 2, atol=1e-4)
    np.testing.assert_allclose(distance, 0.6 * np.sin(t / 2), atol=1e-9)

    histogram = _cells(surflet_histogram(points, normals, n_pairs=200_000, rng=4))
    edges = np.linspace(0, np.pi, 6)
    expected = (np.cos(edges[:-1]) - np.cos(edges[1:])) / 2
    np.testing.assert_allclose(histogram.sum(axis=(1, 2, 3)), expected, atol=0.005)


def test_rigid_motion_and_scale_leave_the_histogram_unchanged():
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.4, 0.4, (800, 3)) * [1.0, 0.5, 0.2]
    normals = rng.normal(size=(800, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rotation = Rotation.from_euler("xyz", [30, -50, 70], degrees=True).as_matrix()
    moved = 2.5 * points @ rotation.T + [1.0, -2.0, 3.0]
    before = surflet_histogram(points, normals, rng=6)
    after = surflet_histogram(moved, normals @ rotation.T, rng=6)
    # Bin edges may split a pair differently by rounding; nearly all pairs agree.
    assert np.abs(before - after).sum() < 1e-3


def test_two_points_fill_one_cell_by_hand():
    points = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    # Normals parallel (bin 0), each at 90 deg to d (bin 2 of 5), the longest pair (ratio
    # 1, bin 4): cell ((0 * 5 + 2) * 5 + 2) * 5 + 4 = 64, whichever point comes first.
    histogram = surflet_histogram(points, normals, n_pairs=50, rng=0)
    assert histogram[64] == 1.0


def test_degenerate_and_bad_clouds():
    assert surflet_histogram(np.zeros((1, 3)), np.array([[0.0, 0, 1]])).sum() == 0
    with pytest.raises(ValueError, match="both be \\(n, 3\\)"):
        surflet_histogram(np.zeros((5, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="must be finite"):
        surflet_histogram(np.zeros((5, 3)), np.full((5, 3), np.nan))
