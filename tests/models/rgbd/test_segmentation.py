"""Paper 001's depth segmentation: closed-form geometry, the simulator's ground truth,
and real labelled Kinect frames (mOSD)."""

from __future__ import annotations

import io
import json

import cv2
import numpy as np
import pytest

from models.rgbd.frame import floor_plane_from_pose
from models.rgbd.segmentation import (
    Segmentation,
    SegmentationSettings,
    fit_plane,
    organized_normals,
    segment_frame,
)
from models.sim.rgbd import CameraPose, back_project
from models.sim.rgbd_dataset import fusion_sample

INTRINSICS = {"fx": 525.0, "fy": 525.0, "cx": 159.5, "cy": 119.5, "width": 320, "height": 240}


def plane_depth(normal, offset, intrinsics=INTRINSICS) -> np.ndarray:
    """Depth (z) of the plane ``normal . p + offset = 0`` along every pixel's ray."""
    rows, cols = np.indices((intrinsics["height"], intrinsics["width"]))
    rays = np.stack(
        [(cols - intrinsics["cx"]) / intrinsics["fx"], (rows - intrinsics["cy"]) / intrinsics["fy"]]
        + [np.ones(rows.shape)],
        axis=-1,
    )
    return -offset / (rays @ np.asarray(normal))


def test_normals_of_a_plane_are_its_normal_facing_the_camera():
    normal = np.array([0.1, -0.9, -0.3])
    normal /= np.linalg.norm(normal)
    points = back_project(plane_depth(normal, 1.5), INTRINSICS)
    normals = organized_normals(points, window_px=5).reshape(-1, 3)  # border included
    np.testing.assert_allclose(normals, np.tile(normal, (len(normals), 1)), atol=1e-9)
    assert np.isnan(organized_normals(np.full((4, 4, 3), np.nan))).all()


def test_plane_fit_and_the_pose_floor_agree_with_the_pose_itself(rng):
    pose = {"height_m": 1.1, "pitch_deg": -20.0, "roll_deg": 3.0}
    camera = CameraPose((0.0, 0.0, 1.1), 0.0, np.deg2rad(-20.0), np.deg2rad(3.0))
    world = np.column_stack([rng.uniform(-2, 2, 500), rng.uniform(1, 4, 500), np.zeros(500)])
    floor = camera.to_camera(world)
    plane = floor_plane_from_pose(pose)
    np.testing.assert_allclose(floor @ plane[:3] + plane[3], 0.0, atol=1e-12)
    above = camera.to_camera(world + [0.0, 0.0, 0.5])
    np.testing.assert_allclose(above @ plane[:3] + plane[3], 0.5, atol=1e-12)
    noisy = floor + rng.normal(0, 0.003, floor.shape)
    fitted = fit_plane(noisy, plane[:3])
    assert np.degrees(np.arccos(fitted[:3] @ plane[:3])) < 0.5 and abs(fitted[3] - 1.1) < 0.005


def _simulated(index: int):
    sample = fusion_sample(0, index, frames_per_view=1)
    stem = next(n for n in sample.files if n.endswith(".depth.png"))[: -len(".depth.png")]
    depth = cv2.imdecode(np.frombuffer(sample.files[f"{stem}.depth.png"], np.uint8), -1) / 1e3
    intrinsics = json.loads(sample.files[f"{stem}.intrinsics.json"])
    pose = json.loads(sample.files[f"{stem}.pose.json"])
    masks = next(
        v for n, v in sample.files.items() if n.startswith("truth/") and n.endswith(".npz")
    )
    target = np.load(io.BytesIO(masks))["object"].astype(bool) & (depth > 0)
    return back_project(depth, intrinsics), pose, target


@pytest.mark.parametrize("index", [0, 7, 100])
def test_the_simulated_object_is_one_hypothesis(index):
    points, pose, target = _simulated(index)
    segmentation = segment_frame(points, floor_plane_from_pose(pose))
    ious = [(h.mask & target).sum() / (h.mask | target).sum() for h in segmentation.hypotheses]
    assert max(ious) > 0.9
    # The fitted floor is the true one (the simulated pose is exact; depth is noisy).
    true = floor_plane_from_pose(pose)
    assert np.degrees(np.arccos(segmentation.floor_plane[:3] @ true[:3])) < 1.0
    assert abs(segmentation.floor_plane[3] - true[3]) < 0.01
    labels = segmentation.labels
    assert set(np.unique(labels)) <= {0, 1, 2, *range(3, 3 + len(segmentation.hypotheses))}
    for k, hypothesis in enumerate(segmentation.hypotheses):
        assert np.array_equal(labels == Segmentation.FIRST_OBJECT + k, hypothesis.mask)
        assert hypothesis.n_points == hypothesis.mask.sum()


@pytest.mark.parametrize(
    ("pitch_error_deg", "height_error_m"), [(3.0, 0.0), (0.0, 0.04), (-3.0, 0.04)]
)
def test_a_pose_a_few_degrees_or_centimetres_off_still_finds_the_floor(
    pitch_error_deg, height_error_m
):
    points, pose, target = _simulated(7)
    wrong = {
        **pose,
        "pitch_deg": pose["pitch_deg"] + pitch_error_deg,
        "height_m": pose["height_m"] + height_error_m,
    }
    segmentation = segment_frame(points, floor_plane_from_pose(wrong))
    true = floor_plane_from_pose(pose)
    assert np.degrees(np.arccos(segmentation.floor_plane[:3] @ true[:3])) < 1.0
    ious = [(h.mask & target).sum() / (h.mask | target).sum() for h in segmentation.hypotheses]
    assert max(ious) > 0.9


def test_settings_are_checked():
    with pytest.raises(ValueError, match="cell_m must be at least 0.001 m"):
        SegmentationSettings(cell_m=1e-7)
    with pytest.raises(ValueError, match="normal_window_px must be odd"):
        SegmentationSettings(normal_window_px=4)
    # 1 mm cells over 100 m: a grid of 4e10 cells is refused before any frame.
    with pytest.raises(ValueError, match="has more than 64000000 cells"):
        SegmentationSettings(cell_m=0.001, max_range_m=100.0)


def test_a_camera_looking_straight_down_segments_the_floor_frame():
    """Pitch -90 deg: the optical axis is the floor's normal; the floor frame's forward
    comes from the image's up instead (it was NaN)."""
    from models.rgbd.segmentation import floor_frame

    plane = floor_plane_from_pose({"height_m": 1.5, "pitch_deg": -90.0, "roll_deg": 0.0})
    transform = floor_frame(plane)
    assert np.isfinite(transform).all()
    np.testing.assert_allclose(transform[:3, :3] @ transform[:3, :3].T, np.eye(3), atol=1e-9)
    depth = plane_depth(plane[:3], plane[3])
    box = np.zeros_like(depth, bool)
    box[100:140, 140:180] = True
    depth[box] -= 0.4  # a 40 cm block on the floor, seen from above
    segmentation = segment_frame(back_project(depth, INTRINSICS), plane)
    assert len(segmentation.hypotheses) == 1
    # Only its top is seen: 0.4 m up, 40 px at 1.1 m = 8.4 cm a side.
    box3d = segmentation.hypotheses[0].box3d
    assert box3d.center[2] == pytest.approx(0.4, abs=0.01)
    np.testing.assert_allclose(box3d.extent[:2], 40 * 1.1 / 525, atol=0.01)


MOSD_SEPARATED = ("test0", "test5", "test10", "test15")


def _mosd(real_data, name):
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(
        str(real_data / "pcl_data" / "mosd" / f"{name}.pcd"), remove_nan_points=False
    )
    points = cloud.point["positions"].numpy().reshape(480, 640, 3).astype(np.float64)
    labels = cloud.point["label"].numpy().reshape(480, 640)
    return points, labels


@pytest.mark.realdata
@pytest.mark.parametrize(
    "name", ["test0", "test5", "test10", "test15", "test20", "test40", "test55", "test62"]
)
def test_real_tabletop_frames_against_their_labels(real_data, name):
    """mOSD: the supporting table (labels 1-9) plays the floor, its plane fitted from the
    labels as a known mounting would give it; objects are labels 20+ (object = label // 10)."""
    points, labels = _mosd(real_data, name)
    table = (labels >= 1) & (labels <= 9)
    segmentation = segment_frame(points, fit_plane(points[table], np.array([0.0, -1.0, 0.0])))
    assert (segmentation.labels[table] == Segmentation.FLOOR).mean() > 0.99
    objects = labels >= 20
    # Every object is kept in some hypothesis, bar its lowest 2 cm and stray points ...
    assert (segmentation.labels[objects] >= Segmentation.FIRST_OBJECT).mean() > 0.78
    if name in MOSD_SEPARATED:
        # ... and objects that stand apart are one hypothesis each.
        for obj in np.unique(labels[objects] // 10):
            mask = objects & (labels // 10 == obj)
            best = max(
                (h.mask & mask).sum() / (h.mask | mask).sum() for h in segmentation.hypotheses
            )
            assert best > 0.85, (name, obj, best)


def test_a_grid_too_large_for_memory_is_refused():
    points = np.array([[[900.0, 0.5, 1.0], [0.0, 0.5, 900.0]]])  # 900 m right, 900 m ahead
    floor = np.array([0.0, -1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="use coarser cells or a shorter max range"):
        segment_frame(points, floor, SegmentationSettings(max_range_m=1000.0, min_points=1))
