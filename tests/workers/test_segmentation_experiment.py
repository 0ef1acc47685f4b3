"""The segmentation experiment at its reduced size (about 5 s)."""

import json

import cv2
import pytest

from workers.experiments.segmentation import run


@pytest.mark.realdata
def test_segmentation_experiment_reduced(tmp_path, real_data):
    report = run(tmp_path, reduced=True, real=real_data)
    assert json.loads((tmp_path / "segmentation.json").read_text()) == json.loads(
        json.dumps(report)
    )
    assert report["setup"] == {"simulated_frames": 6, "real_frames": 4, "reduced": True}
    assert report["simulated"]["median_best_iou"] > 0.85  # full run: 0.97
    assert report["simulated"]["median_floor_angle_deg"] < 0.5
    # The first four mOSD frames hold objects that stand apart: one hypothesis each.
    for frame in report["real"]["frames"]:
        assert frame["table_removed"] > 0.99 and min(frame["best_iou"]) > 0.85, frame["name"]
    assert cv2.imread(str(tmp_path / "segmentation.png")) is not None


def test_segmentation_experiment_without_real_data(tmp_path):
    report = run(tmp_path, reduced=True, real=tmp_path / "absent")
    assert report["setup"]["real_frames"] == 0 and report["real"]["frames"] == []
