import numpy as np

from models.sim.realism import (
    binned_median,
    floor_and_wall_masks,
    histogram,
    planar_patch_noise,
)
from models.sim.rgbd import back_project


def test_planar_patch_noise_recovers_the_noise_of_a_plane(rng):
    rows, cols = np.mgrid[0:70, 0:70] * 0.01
    points = np.stack([rows, cols, 2.0 + rng.normal(0, 0.003, rows.shape)], axis=-1)
    ranges, rms = planar_patch_noise(points, window=7, stride=7)
    assert ranges.size == 100
    # RMS of 49 residuals to a fitted plane: sigma * sqrt((49 - 3) / 49).
    np.testing.assert_allclose(np.median(rms), 0.003 * np.sqrt(46 / 49), rtol=0.1)


def test_curved_patches_are_not_planar():
    angle = np.linspace(0, np.pi, 70)
    rows, cols = np.meshgrid(angle, np.linspace(0, 0.7, 70), indexing="ij")
    points = np.stack([np.cos(rows), cols, np.sin(rows)], axis=-1)  # a half cylinder
    _, rms = planar_patch_noise(points, window=21, stride=21, max_rms_m=1.0)
    assert rms.size == 0


def test_floor_and_wall_of_an_analytic_corner():
    # A floor z = -1 (y from 1 to 3) meeting a wall y = 3 (z from -1 to 1).
    y = np.linspace(1, 3, 40)
    z = np.linspace(-1, 1, 40)
    floor = np.stack(np.broadcast_arrays(np.linspace(-1, 1, 40)[None, :], y[:, None], -1.0), -1)
    wall = np.stack(np.broadcast_arrays(np.linspace(-1, 1, 40)[None, :], 3.0, z[:, None]), -1)
    points = np.concatenate([floor, wall[1:]], axis=0)
    on_floor, on_wall = floor_and_wall_masks(points, up=(0, 0, 1))
    assert on_floor[2:38, 1:-1].all() and not on_floor[42:-2].any()
    assert on_wall[42:-2, 1:-1].all() and not on_wall[2:38].any()


def test_helpers():
    np.testing.assert_allclose(
        histogram(np.array([0.1, 0.2, np.nan, 0.9]), np.array([0, 0.5, 1])), [2 / 3, 1 / 3]
    )
    med = binned_median(
        np.array([0.2, 0.3, 1.5]), np.array([1.0, 3.0, 5.0]), np.array([0, 1, 2]), 1
    )
    np.testing.assert_allclose(med, [2.0, 5.0])
    depth = np.zeros((3, 4))
    depth[1, 2] = 2.0
    points = back_project(depth, {"fx": 1.0, "fy": 1.0, "cx": 1.0, "cy": 1.0})
    np.testing.assert_allclose(points[1, 2], [2.0, 0.0, 2.0])
    assert np.isnan(points[0, 0]).all()
