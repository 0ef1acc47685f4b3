"""fig6 / fig10 / fig13 at their reduced size: they train, evaluate and write their
files; the numbers of a reduced run are not the paper's claims (see EXPERIMENTS.md)."""

from __future__ import annotations

import cv2
import pytest


def _valid(summary, classes):
    for protocol in (summary, summary["cropped"], summary["cropped_gated"]):
        assert set(protocol["ap"]) == set(classes)
        for ap in protocol["ap"].values():
            assert ap is None or 0.0 <= ap <= 1.0


@pytest.mark.slow
def test_fig6_compares_sharing_with_none(run_experiment, tmp_path):
    result = run_experiment("fig6")
    assert set(result["results"]) == {"sharing", "no sharing"}
    for summary in result["results"].values():
        _valid(summary, ("chair", "monitor", "desk", "sofa"))
        gated = summary["full_height_gate"]
        assert set(gated["ap"]) == set(summary["ap"])
        assert all(ap is None or 0.0 <= ap <= 1.0 for ap in gated["ap"].values())
    assert result["train_images"] == 18 and result["test_images"] == 8
    assert result["settings"]["use_height"] is True
    for name in ("fig6_height_gate.png", "fig6_cropped_gated.png"):
        assert cv2.imread(str(tmp_path / name)) is not None
    for reports in result["reports"].values():
        cropped, gated = reports["cropped"], reports["cropped_gated"]
        assert (cropped["protocol"]["name"], gated["protocol"]["name"]) == (
            "cropped",
            "cropped_gated",
        )
        assert gated["gates"] == ["range", "height"]
        # The same crops; the gates remove peaks.
        assert cropped["protocol"]["crops"] == gated["protocol"]["crops"]
        assert gated["detections_per_crop"] < cropped["detections_per_crop"]


@pytest.mark.slow
def test_fig13_compares_ba_with_depth(run_experiment):
    result = run_experiment("fig13")
    assert set(result["results"]) == {"BA", "depth", "BA + depth"}
    for summary in result["results"].values():
        _valid(summary, ("chair", "monitor"))
    for reports in result["reports"].values():
        assert reports["cropped_gated"]["gates"] == ["range"]  # trained without height


@pytest.mark.slow
def test_fig10_trains_each_view_count(run_experiment):
    result = run_experiment("fig10")
    assert set(result["results"]) == {"12 views", "6 views", "4 views", "2 views"}
    # Reduced: 4 training and 2 test scans of each of the 12 views.
    assert (result["train_images"], result["test_images"]) == (48, 24)
    for name, reports in result["reports"].items():
        n_views = int(name.split()[0])
        for protocol in ("full", "cropped"):
            views = reports[protocol]["classes"]["chair"]["views"]
            assert set(views) == {str(v) for v in range(n_views)}
        assert reports["cropped"]["protocol"]["crops"]["chair"] > 0
