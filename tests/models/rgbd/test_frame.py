"""Reading RGB-D frames: the simulator's files, float depth, and what is refused."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from models.rgbd.frame import FrameError, read_frame
from models.sim.rgbd_dataset import fusion_sample


@pytest.fixture(scope="module")
def frame_files(tmp_path_factory):
    """One simulated fusion frame written as the dataset writes it; returns its stem."""
    folder = tmp_path_factory.mktemp("frame")
    sample = fusion_sample(0, 3, frames_per_view=1)
    for name, data in sample.files.items():
        if "/" not in name:
            (folder / name).write_bytes(data)
    stem = next(n for n in sample.files if n.endswith(".depth.png"))[: -len(".depth.png")]
    return folder / stem


def test_a_simulated_frame_reads_back(frame_files):
    frame = read_frame(frame_files)
    depth_mm = cv2.imread(f"{frame_files}.depth.png", cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(frame.depth_m, depth_mm.astype(np.float32) / 1000.0)
    assert frame.color.shape == depth_mm.shape + (3,) and frame.color.dtype == np.uint8
    assert frame.pose == json.loads(
        frame_files.with_name(frame_files.name + ".pose.json").read_text()
    )
    points = frame.points()
    assert points.shape == depth_mm.shape + (3,)
    assert np.array_equal(np.isnan(points[..., 2]), depth_mm == 0)
    # Any of the frame's files names the frame.
    same = read_frame(f"{frame_files}.color.png")
    np.testing.assert_array_equal(same.depth_m, frame.depth_m)


def test_float_depth_in_metres(frame_files, tmp_path):
    stem = tmp_path / "f"
    depth = read_frame(frame_files).depth_m.copy()
    depth[0, 0] = np.nan
    np.save(f"{stem}.depth.npy", depth)
    intrinsics = frame_files.with_name(frame_files.name + ".intrinsics.json").read_text()
    (tmp_path / "f.intrinsics.json").write_text(intrinsics)
    frame = read_frame(stem)
    assert frame.depth_m[0, 0] == 0 and frame.color is None and frame.pose is None
    with pytest.raises(FrameError, match="no pose"):
        frame.floor_plane()


def test_bad_frames_name_the_problem(frame_files, tmp_path):
    with pytest.raises(FrameError, match="needs fx, fy, cx, cy, width, height"):
        read_frame(tmp_path / "missing")
    stem = tmp_path / "g"
    intrinsics = json.loads(
        frame_files.with_name(frame_files.name + ".intrinsics.json").read_text()
    )
    (tmp_path / "g.intrinsics.json").write_text(json.dumps({**intrinsics, "width": 10}))
    cv2.imwrite(f"{stem}.depth.png", np.zeros((4, 4), np.uint16))
    with pytest.raises(FrameError, match="depth is 4x4, intrinsics say 10x"):
        read_frame(stem)
    cv2.imwrite(f"{stem}.depth.png", np.zeros((4, 10), np.uint8))
    (tmp_path / "g.intrinsics.json").write_text(
        json.dumps({**intrinsics, "width": 10, "height": 4})
    )
    with pytest.raises(FrameError, match="not a 16-bit single-channel PNG"):
        read_frame(stem)
