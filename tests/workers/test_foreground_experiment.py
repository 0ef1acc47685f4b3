"""The foreground experiment at its reduced size (about 10 s): it runs, writes its
files, and segments most truth boxes well."""

import json

import cv2

from workers.experiments.foreground import CLASSES, run


def test_foreground_experiment_reduced(tmp_path):
    report = run(tmp_path, reduced=True)
    written = json.loads((tmp_path / "foreground.json").read_text())
    assert written == json.loads(json.dumps(report))
    assert report["setup"]["scans"] == 10
    assert set(report["per_class"]) == set(CLASSES)
    assert report["all"]["iou"]["n"] >= 10
    assert report["all"]["iou"]["median"] >= 0.7  # full run: 0.92
    assert (
        report["alternatives_mean_iou"]["default"]
        > report["alternatives_mean_iou"]["no background removal"]
    )
    assert cv2.imread(str(tmp_path / "foreground.png")) is not None
