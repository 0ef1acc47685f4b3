"""Foreground segmentation of a box: clustering, cluster choice, RLE masks, 3-D boxes."""

import json

import numpy as np
import open3d as o3d
import pytest

from models.reclassify.foreground import (
    background_mask,
    estimate_floor_height,
    oriented_box,
    rle_decode,
    rle_encode,
    segment_box,
    segment_json,
)
from models.scan.formats.npz import read_npz_bytes
from models.scan.geometry import organized_points
from models.sim.laser_dataset import dut3d_sample

ROWS, COLS = 40, 60


def synthetic_scene():
    """An image-layout point grid: a wall 3 m ahead behind everything, a 'chair' blob
    (rows 10-30, cols 10-30) at 1.5 m and a smaller blob (rows 12-20, cols 40-50) at 2 m;
    returns points (ROWS, COLS, 3) and the chair's pixel mask."""
    rows, cols = np.mgrid[0:ROWS, 0:COLS].astype(float)
    spacing = 0.02
    points = np.stack(
        [(cols - COLS / 2) * spacing * 3, np.full_like(rows, 3.0), (ROWS / 2 - rows) * spacing * 3],
        axis=2,
    )
    chair = (rows >= 10) & (rows < 30) & (cols >= 10) & (cols < 30)
    small = (rows >= 12) & (rows < 20) & (cols >= 40) & (cols < 50)
    for mask, depth in ((chair, 1.5), (small, 2.0)):
        points[mask, 0] = (cols[mask] - COLS / 2) * spacing
        points[mask, 1] = depth
        points[mask, 2] = (ROWS / 2 - rows[mask]) * spacing
    points[0, 0] = np.nan  # a missing return
    return points, chair


@pytest.mark.parametrize("rule", ["largest", "central", "nearest"])
def test_the_object_cluster_is_picked_not_the_wall_or_the_neighbour(rule):
    points, chair = synthetic_scene()
    box = [8, 8, 32, 32]  # around the chair, with wall pixels on its rim
    segment = segment_box(points, box, background=None, distance_threshold_m=0.1, rule=rule)
    assert segment.n_clusters == 2  # chair, wall (the small blob is outside the box)
    np.testing.assert_array_equal(segment.mask, chair)
    assert segment.indices.dtype == np.int64
    np.testing.assert_array_equal(np.sort(segment.indices), np.flatnonzero(chair))
    np.testing.assert_allclose(segment.centroid, points[chair].mean(axis=0))


def test_wide_box_over_both_blobs_takes_the_biggest_and_the_wall_is_excluded():
    points, chair = synthetic_scene()
    wall = ~chair
    wall[12:20, 40:50] = False
    segment = segment_box(points, [0, 0, COLS, ROWS], background=wall, distance_threshold_m=0.1)
    np.testing.assert_array_equal(segment.mask, chair)


def test_subsampled_clustering_labels_every_point():
    points, chair = synthetic_scene()
    dense = segment_box(points, [8, 8, 32, 32], background=None, distance_threshold_m=0.1)
    sparse = segment_box(
        points, [8, 8, 32, 32], background=None, distance_threshold_m=0.1, max_points=100
    )
    np.testing.assert_array_equal(sparse.mask, dense.mask)


def test_nearest_rule_without_a_big_cluster_takes_the_largest():
    """Twelve separated 2 x 2-pixel blobs (none with 10 % of the points) plus a 3 x 3 one:
    no cluster qualifies as "nearest", so the largest is taken."""
    points = np.full((ROWS, COLS, 3), np.nan)
    for k in range(12):
        row, col = 2 + 3 * (k // 6), 2 + 3 * (k % 6)
        points[row : row + 2, col : col + 2] = [k * 1.0, 2.0 + 0.5 * k, 0.0]
    points[20:23, 20:23] = [0.0, 9.0, 0.0]  # far, but the biggest
    segment = segment_box(points, [0, 0, COLS, ROWS], background=None, rule="nearest")
    assert segment.n_clusters == 13 and segment.n_points == 9
    assert segment.mask[20:23, 20:23].all()


def test_empty_and_clipped_boxes():
    points, _ = synthetic_scene()
    assert segment_box(points, [100, 100, 120, 120], background=None).n_points == 0
    nothing = np.full((ROWS, COLS, 3), np.nan)
    segment = segment_box(nothing, [0, 0, 10, 10], background=None)
    assert segment.n_points == 0 and segment.box3d is None
    document = segment_json(segment, (ROWS, COLS))
    assert document["points"] == 0 and document["box3d"] is None
    assert document["mask"]["counts"] == [ROWS * COLS]
    with pytest.raises(ValueError, match="rule"):
        segment_box(points, [0, 0, 5, 5], rule="biggest")


def test_rle_of_a_hand_worked_mask():
    # 3 x 4; column-major order reads column 0 top-down, then column 1, ...
    mask = np.array(
        [
            [0, 1, 0, 0],
            [0, 1, 1, 0],
            [0, 0, 1, 1],
        ],
        dtype=bool,
    )
    # flat (F order): 0 0 0 | 1 1 0 | 0 1 1 | 0 0 1  -> runs 3 zeros, 2 ones, 2 zeros,
    # 2 ones, 2 zeros, 1 one
    assert rle_encode(mask) == {"size": [3, 4], "counts": [3, 2, 2, 2, 2, 1]}
    starts_with_one = np.array([[1, 0], [1, 1]], dtype=bool)
    assert rle_encode(starts_with_one)["counts"] == [0, 2, 1, 1]
    np.testing.assert_array_equal(rle_decode(rle_encode(mask)), mask)
    np.testing.assert_array_equal(rle_decode(rle_encode(starts_with_one)), starts_with_one)


def test_rle_round_trip_on_random_masks(rng):
    for shape in [(1, 1), (5, 7), (31, 17)]:
        mask = rng.random(shape) < 0.3
        assert rle_decode(json.loads(json.dumps(rle_encode(mask)))).tolist() == mask.tolist()
    with pytest.raises(ValueError):
        rle_decode({"size": [2, 2], "counts": [1, 2]})


def cuboid_surface(rng, center, extent, yaw, n=3000):
    """Points uniform on the faces of a gravity-aligned cuboid (rotated by yaw about z)."""
    local = rng.uniform(-0.5, 0.5, size=(n, 3))
    face = rng.integers(0, 3, n)
    local[np.arange(n), face] = rng.choice([-0.5, 0.5], n)
    local *= extent
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return local @ rotation.T + center


@pytest.mark.parametrize("yaw", [0.3, -1.2, 1.5])
def test_oriented_box_recovers_a_rotated_cuboid_and_beats_open3d(rng, yaw):
    center, extent = np.array([1.0, 2.5, -0.3]), np.array([1.2, 0.6, 0.8])
    points = cuboid_surface(rng, center, extent, yaw)
    box = oriented_box(points)
    np.testing.assert_allclose(box.center, center, atol=0.01)
    # yaw is defined modulo pi/2 with the sides swapped: compare the undirected frame.
    if abs(box.extent[0] - extent[0]) > 0.05:
        box_extent, box_yaw = box.extent[[1, 0, 2]], box.yaw + np.pi / 2
    else:
        box_extent, box_yaw = box.extent, box.yaw
    np.testing.assert_allclose(box_extent, extent, atol=0.02)
    assert abs(np.sin(box_yaw - yaw)) < 0.02
    assert -np.pi / 2 < box.yaw <= np.pi / 2
    assert box.contains(points).all()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    minimal = cloud.get_minimal_oriented_bounding_box()
    assert box.volume <= minimal.volume() * 1.02
    json_box = box.to_json()
    assert set(json_box) == {"center", "extent", "yaw"}


def test_oriented_box_contains_every_point_of_a_real_blob(rng):
    points = rng.normal(size=(500, 3)) * [0.4, 0.2, 0.3] + [2, 1, 0]
    box = oriented_box(points)
    assert box.contains(points).all()
    aabb = o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(points)
    ).get_axis_aligned_bounding_box()
    assert box.volume <= aabb.volume() * (1 + 1e-9)


@pytest.fixture(scope="module")
def simulated_sample():
    """One dut3d sample (0.1 s to simulate): organized points, truth objects, instance."""
    sample = dut3d_sample(seed=3, index=2)
    name = sample.name
    scan = read_npz_bytes(sample.files[f"{name}.npz"])
    truth = json.loads(sample.files[f"truth/{name}.json"])
    import io

    with np.load(io.BytesIO(sample.files[f"truth/{name}.npz"])) as masks:
        instance = masks["instance"]
    return scan, truth, instance


def test_truth_boxes_of_a_simulated_scan_recover_their_objects(simulated_sample):
    scan, truth, instance = simulated_sample
    points = organized_points(scan)
    floor = estimate_floor_height(points)
    assert floor == pytest.approx(-truth["sensor"]["position"][2], abs=0.02)
    background = background_mask(points, floor_height_m=floor)
    valid = scan.to_image(scan.valid)
    assert len(truth["objects"]) >= 3
    ious = []
    for obj in truth["objects"]:
        x0, y0, x1, y1 = obj["box"]
        target = (instance == obj["instance"]) & valid
        segment = segment_box(points, obj["box"], background=background)
        inter = (segment.mask & target)[y0:y1, x0:x1].sum()
        union = (segment.mask | target)[y0:y1, x0:x1].sum()
        ious.append(inter / union)
        document = segment_json(segment, scan.image_shape)
        np.testing.assert_array_equal(rle_decode(document["mask"]), segment.mask)
        assert document["points"] == segment.n_points
    # Over 100 dut3d test scans: mean IoU 0.79, median 0.92 (docs/EXPERIMENTS.md,
    # "foreground"); the misses are objects mostly cut off by the image border or hidden
    # behind a bigger occluder in their own box (the largest cluster is then the
    # occluder). This scan has three such (IoU 0): the bounds below are the full run's
    # level with room for one scan's spread.
    ious = np.array(ious)
    ordinary = np.array(
        [obj["truncation"] < 0.5 and obj["visible_fraction"] >= 0.7 for obj in truth["objects"]]
    )
    assert ordinary.sum() >= 4
    assert ious[ordinary].mean() >= 0.7, ious
    assert np.median(ious) >= 0.6, ious
