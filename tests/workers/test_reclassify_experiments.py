"""table6 / fig14 / fig15 / fig16 at their reduced size: they fit, evaluate and write their
files; the numbers of a reduced run are not the paper's claims (see EXPERIMENTS.md)."""

from __future__ import annotations

import numpy as np
import pytest

from workers.experiments.reclassify import precision_gain

CLASSES = ("chair", "monitor", "desk", "sofa")


def _aucs(results, better_than=0.5):
    """The runs learned something: even the reduced sets (a dozen scans per class, ~20
    positives, two repeats) separate objects from background windows on average."""
    means = [entry["mean"] for entry in results.values()]
    assert all(0.0 <= m <= 1.0 for m in means) and np.mean(means) > better_than
    assert all(entry["fit_seconds"] >= 0 for entry in results.values())


@pytest.mark.slow
def test_table6_compares_the_three_samplings(run_experiment):
    result = run_experiment("table6")
    assert set(result["results"]) == set(CLASSES)
    for name in CLASSES:
        runs = result["results"][name]
        paper = {f"{s} {m}" for s in ("RUS", "SMOTE", "RUS-SMOTE") for m in (75, 80, 90)}
        assert set(runs) == paper | {"RUS-SMOTE 80 + cell means"}
        _aucs(runs)
        # Table V's shape: 20 background windows per scan, one positive per object.
        shape = result["setup"]["classes"][name]
        assert shape["negatives"] >= 19 * shape["scans"] and shape["positives"] >= shape["scans"]
        wins = sum(runs[f"RUS-SMOTE {m}"]["mean"] >= runs[f"RUS {m}"]["mean"] for m in (75, 80, 90))
        assert result["rus_smote_beats_rus"][name] == wins
    every = [e["mean"] for runs in result["results"].values() for e in runs.values()]
    assert np.mean(every) > 0.6


@pytest.mark.slow
def test_fig14_and_fig15(run_experiment):
    fig14 = run_experiment("fig14")
    assert set(fig14["results"]) == {"10 rounds", "20 rounds"}
    _aucs(fig14["results"])
    fig15 = run_experiment("fig15")
    for runs in fig15["results"].values():
        assert set(runs) == {"logistic regression", "linear SVM", "tree"}
        _aucs(runs)


@pytest.mark.slow
def test_fig16_compares_voting_with_the_cascade(run_experiment):
    result = run_experiment("fig16")
    runs = result["results"]
    stages = [f"sharing + reclassification ({v})" for v in ("paper", "ours")]
    kept = f"{stages[1]}, rejected kept"
    assert set(runs) == {"sharing", *stages, kept}
    for run in stages:
        # The cascade only removes boxes, and some.
        assert runs[run]["detections_per_image"] < runs["sharing"]["detections_per_image"]
        assert set(result["cascades"][run]["classes"]) <= set(CLASSES)
    for run in (*stages, kept):
        for gain in result["precision_gain"][run].values():
            n = len(gain["recall"])
            assert len(gain["precision_with"]) == len(gain["precision_without"]) == n
    # Keeping the rejected boxes, ranked last: every vote again, and no AP lower.
    assert runs[kept]["detections_per_image"] == runs["sharing"]["detections_per_image"]
    for name, ap in runs[stages[1]]["ap"].items():
        assert ap is None or runs[kept]["ap"][name] >= ap - 1e-12
    assert result["settings"][stages[0]]["features"] == "hog_lbp"
    assert result["settings"][stages[1]]["features"] == "hog_lbp_means"


def test_precision_gain_hand_worked():
    with_stage = {"precision": [1.0, 1.0, 0.8], "recall": [0.2, 0.4, 0.6]}
    without = {"precision": [1.0, 0.5, 0.5, 0.4], "recall": [0.2, 0.4, 0.6, 0.8]}
    gain = precision_gain(with_stage, without, grid=np.array([0.2, 0.4, 0.6, 0.8]))
    # Compared up to 0.6, the recall both reach; interpolated precision = best at >= r.
    assert gain["recall"] == [0.2, 0.4, 0.6]
    assert gain["precision_with"] == [1.0, 1.0, 0.8]
    assert gain["precision_without"] == [1.0, 0.5, 0.5]
    assert gain["mean_gain"] == pytest.approx((0 + 0.5 + 0.3) / 3)
    assert gain["max_common_recall"] == 0.6
