"""Experiment commands at their reduced size: they run, write their files, and their
headline holds."""

import json

import cv2
import pytest

from app.cli import main


@pytest.mark.realdata
def test_realism_compares_both_sensors(tmp_path, real_data, capsys):
    assert main(["experiment", "realism", "--out", str(tmp_path), "--reduced", "--quiet"]) == 0
    report = json.loads((tmp_path / "realism.json").read_text())
    for sensor in ("laser", "rgbd"):
        assert report[sensor]["real"]["patches"] > 100 and report[sensor]["sim"]["patches"] > 100
    assert cv2.imread(str(tmp_path / "realism.png")) is not None
    assert "| real: planar RMS (mm) |" in (tmp_path / "realism.md").read_text()


@pytest.mark.slow
def test_fig4b_sharing_needs_fewer_rounds(tmp_path):
    assert main(["experiment", "fig4b", "--out", str(tmp_path), "--reduced", "--quiet"]) == 0
    methods = json.loads((tmp_path / "fig4b.json").read_text())["methods"]
    for method in ("exhaustive", "best_first", "naive_best_first", "pair_best_first"):
        assert methods[method]["mean_rounds"] < methods["none"]["mean_rounds"], method
    assert cv2.imread(str(tmp_path / "fig4b.png")) is not None


def test_unknown_experiment_exits_2(tmp_path, capsys):
    assert main(["experiment", "table9", "--out", str(tmp_path)]) == 2
    assert "unknown experiment" in capsys.readouterr().err
