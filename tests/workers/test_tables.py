"""``table1`` / ``table2`` (paper 000, Tables I-II): the reduced run writes its report,
the split is stratified with every class in training, the classifiers beat chance with
enough training data and fall to chance with shuffled labels, and the AUC is per class."""

import json
import math
import os

import cv2
import numpy as np
import pytest

from app.cli import main
from models.detection.jointboost import JointBoostClassifier
from models.evaluation.classification_metrics import stratified_holdout
from workers.experiments import EXPERIMENTS, tables
from workers.experiments.datasets import ensure_preset

REDUCED = os.environ.get("SCANDET_CI_REDUCED") == "1"


@pytest.fixture(scope="module")
def examples():
    sizes = tables.REDUCED
    return tables.build_examples(
        ensure_preset("dut3d"), sizes["n_images"], sizes["n_fragments"], np.random.default_rng(7)
    )


def test_example_set_has_one_positive_per_image_and_30_negatives(examples):
    n = tables.REDUCED["n_images"]
    for c, name in enumerate(tables.CLASSES, start=1):
        assert np.sum(examples.y == c) == n, name
        assert np.all(examples.group[examples.y == c] == c)
        assert np.sum((examples.y == 0) & (examples.group == c)) == n * tables.N_NEGATIVES
        assert len(examples.images[name]) == n
    assert examples.X.shape == (len(examples.y), tables.REDUCED["n_fragments"])
    assert np.isfinite(examples.X).all()
    # The dictionary's images (train split) never provide examples (test split).
    used = {image for names in examples.images.values() for image in names}
    assert not used & set(examples.dictionary_images)


def test_class_aucs_score_each_class_against_its_own_negatives():
    y = np.array([1, 0, 0, 2, 0, 0])
    group = np.array([1, 1, 1, 2, 2, 2])
    F = np.zeros((6, 4))
    F[:, 0] = [3.0, 1.0, 2.0, 5.0, 0.0, 0.0]  # class 1 beats its own negatives, not class 2
    F[:, 1] = [9.0, 9.0, 9.0, 1.0, 2.0, 0.0]  # class 2 ranks between its own negatives
    scores = tables.class_aucs(F[:, :2], y, group, classes=("a", "b"))
    assert scores["a"]["auc"] == 1.0
    assert scores["a"]["auc_all"] == pytest.approx(4 / 5)
    assert scores["b"]["auc"] == 0.5
    assert scores["b"]["auc_all"] == pytest.approx(1 / 5)


def test_enough_training_data_beats_chance_and_shuffled_labels_do_not(examples):
    X, y, group = examples.X, examples.y, examples.group
    train, test = next(stratified_holdout(y, 0.5, 1, random_state=3))
    shuffled = np.random.default_rng(3).permutation(y[train])
    means = {}
    for kind, labels in (("true", y[train]), ("shuffled", shuffled)):
        model = JointBoostClassifier(n_rounds=30, n_thresholds=50, random_state=0)
        model.fit(X[train], labels)
        scores = tables.class_aucs(model.decision_function(X[test]), y[test], group[test])
        means[kind] = np.mean([s["auc"] for s in scores.values()])
    # Chance is 0.5: half the data must separate the classes clearly; shuffled labels must
    # not do better than chance (they tend to fall below it: the classifier then learns
    # "typical background", which an object centre is not).
    assert means["true"] > 0.7, means
    assert means["shuffled"] < 0.6, means
    assert means["true"] - means["shuffled"] > 0.15, means


def _check_report(report, name, reduced):
    setup = report["setup"]
    assert setup["n_rounds"] == tables.ROUNDS[name] and setup["n_thresholds"] == 200
    assert setup["searches"] == {"sharing": "exhaustive", "none": "none"}
    assert setup["reduced"] is reduced
    sizes = tables.REDUCED if reduced else tables.FULL
    n_repeats = sizes["n_repeats"]
    assert list(report["results"]) == ["5", "10", "15"]
    for key, result in report["results"].items():
        fraction = int(key) / 100
        counts = np.array(result["train_class_counts"])
        assert counts.shape == (n_repeats, 5)
        # Stratified: each class's share of the training part is the fraction (+-1 example).
        positives = sizes["n_images"]
        negatives = 4 * positives * tables.N_NEGATIVES
        assert np.all(np.abs(counts[:, 1:] - fraction * positives) <= 1), counts
        assert np.all(np.abs(counts[:, 0] - fraction * negatives) <= 1), counts
        assert np.all(counts >= 1)
        for name_c in tables.CLASSES:
            for mode in ("sharing", "none"):
                entry = result["classes"][name_c][mode]
                assert len(entry["repeats"]) == n_repeats
                for value in entry["repeats"] + [entry["mean"], entry["mean_all"]]:
                    assert math.isfinite(value) and 0.0 <= value <= 1.0
                assert entry["mean"] == pytest.approx(np.mean(entry["repeats"]), abs=1e-4)
    assert report["paper_values"] == tables.PAPER[name]


def test_reduced_table1_writes_report_and_plot(tmp_path):
    out = tmp_path / "t1"
    assert main(["experiment", "table1", "--out", str(out), "--reduced", "--quiet"]) == 0
    report = json.loads((out / "table1.json").read_text())
    _check_report(report, "table1", True)
    assert cv2.imread(str(out / "table1.png")) is not None
    assert "table2" in EXPERIMENTS


def test_paper_numbers_are_the_printed_ones():
    assert tables.PAPER["table1"]["5"]["monitor"] == {"none": 0.7427, "sharing": 0.6916}
    assert tables.PAPER["table1"]["15"]["desk"] == {"none": 0.8514, "sharing": 0.9227}
    assert tables.PAPER["table2"]["15"]["sofa"] == {"none": 0.9928, "sharing": 0.9963}
    assert "10" not in tables.PAPER["table2"]  # Table II prints no 10 % row


@pytest.mark.slow
@pytest.mark.parametrize("name", ["table1", "table2"])
def test_full_tables(tmp_path, name):
    args = ["experiment", name, "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    report = json.loads((tmp_path / f"{name}.json").read_text())
    _check_report(report, name, REDUCED)
    assert cv2.imread(str(tmp_path / f"{name}.png")) is not None
    if not REDUCED:
        # 15 % (about 10 positives per class) must separate every class clearly.
        for entry in report["results"]["15"]["classes"].values():
            assert entry["sharing"]["mean"] > 0.7 and entry["none"]["mean"] > 0.7
