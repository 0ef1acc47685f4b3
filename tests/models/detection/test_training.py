"""Training the fragment / JointBoost / Hough detector on a small simulated dut3d set."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from models.detection.fragments import OBJECT_WINDOW
from models.detection.training import (
    Detector,
    LabelledImage,
    fit_detector,
    fit_factors,
    load_dataset,
    pyramid_scales,
    truth_json,
)
from models.evaluation.detection_metrics import evaluate_detections
from models.sim.presets import generate

#: Override to check the end-to-end test's reliability on other datasets.
SEED = int(os.environ.get("SCANDET_TRAINING_TEST_SEED", "1"))
N_SCANS, N_TEST = 40, 8
CLASSES = ("chair", "monitor", "desk", "sofa")


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dut3d")
    generate("dut3d", folder, seed=SEED, n_scenes=N_SCANS, workers=1)
    return folder


@pytest.fixture(scope="module")
def trained(dataset_dir):
    dataset = load_dataset(dataset_dir, classes=CLASSES)
    train, test = dataset[:-N_TEST], dataset[-N_TEST:]
    detector = fit_detector(
        train,
        CLASSES,
        n_fragments=600,
        n_rounds=60,
        n_thresholds=64,
        search="best_first",
        n_negatives=20,
        rng=np.random.default_rng(SEED),
    )
    return detector, test


def test_load_dataset_images_and_boxes(dataset_dir):
    dataset = load_dataset(dataset_dir, names=["scan0000", "scan0001"])
    assert [item.name for item in dataset] == ["scan0000", "scan0001"]
    assert dataset.skipped == {}
    for item in dataset:
        assert isinstance(item, LabelledImage)
        assert item.image.dtype == np.float32 and item.image.ndim == 2
        assert np.isfinite(item.image).all()
        assert 0 <= item.image.min() and item.image.max() <= np.pi + 1e-6
        n = len(item.labels)
        assert item.boxes.shape == (n, 4) and item.views.shape == (n,)
        assert set(item.labels.tolist()) <= {1, 2, 3, 4}
        document = json.loads((dataset_dir / f"{item.name}.json").read_text())
        assert n == len(document["shapes"])
        assert (item.image.shape) == (document["imageHeight"], document["imageWidth"])


def _copy_scan(dataset_dir, folder, edit):
    shutil.copy(dataset_dir / "scan0000.npz", folder / "scan0000.npz")
    document = json.loads((dataset_dir / "scan0000.json").read_text())
    edit(document)
    (folder / "scan0000.json").write_text(json.dumps(document))
    return document


def test_load_dataset_reports_skipped_labels(dataset_dir, tmp_path):
    def edit(document):
        shape = dict(document["shapes"][0])
        document["shapes"] += [dict(shape, label="lamp"), dict(shape, label="lamp")]
        document["shapes"].append(dict(shape, label="plant"))

    document = _copy_scan(dataset_dir, tmp_path, edit)
    dataset = load_dataset(tmp_path)
    assert dataset.skipped == {"lamp": 2, "plant": 1}
    assert dataset[0].skipped == {"lamp": 2, "plant": 1}
    assert len(dataset[0].labels) == len(document["shapes"]) - 3
    # Restricting the classes skips the others too, counted per label.
    only_chairs = load_dataset(tmp_path, classes=("chair",))
    n_chairs = sum(s["label"] == "chair" for s in document["shapes"])
    assert len(only_chairs[0].labels) == n_chairs
    assert sum(only_chairs.skipped.values()) == len(document["shapes"]) - n_chairs


def test_load_dataset_rejects_box_outside_image(dataset_dir, tmp_path):
    def edit(document):
        width = document["imageWidth"]
        outside = {
            "label": "chair",
            "points": [[width - 5.0, 10.0], [width + 3.0, 40.0]],
            "shape_type": "rectangle",
            "description": "view=0",
        }
        document["shapes"].append(outside)

    document = _copy_scan(dataset_dir, tmp_path, edit)
    index = len(document["shapes"]) - 1
    with pytest.raises(
        ValueError, match=rf"scan0000\.json: shapes\[{index}\] \('chair'\).*outside"
    ):
        load_dataset(tmp_path)


def test_scales_and_box_sizes(trained):
    detector, _ = trained
    assert isinstance(detector, Detector)
    assert 1 <= len(detector.scales) <= 4
    assert list(detector.scales) == sorted(detector.scales, reverse=True)
    sizes = detector.box_sizes
    assert sizes.shape == (4, 2)
    # Each normalised box fits 28 x 56 with (for the median) a side close to touching.
    assert np.all(sizes[:, 0] <= OBJECT_WINDOW[0] + 1e-9)
    assert np.all(sizes[:, 1] <= OBJECT_WINDOW[1] + 1e-9)
    boxes = np.array([[0, 0, 10, 56], [0, 0, 112, 14], [0, 0, 20, 20]], dtype=float)
    np.testing.assert_allclose(fit_factors(boxes), [0.5, 0.5, 1.4])
    assert pyramid_scales(boxes, quantiles=(0.0, 0.5, 1.0)) == (1.4, 0.5)


def _random_boxes(detections, shape, rng):
    """The same detections (labels, scores, box sizes) at uniformly random centres."""
    n_rows, n_cols = shape
    out = []
    for d in detections:
        x0, y0, x1, y1 = d["box"]
        cx, cy = rng.uniform(0, n_cols), rng.uniform(0, n_rows)
        w, h = (x1 - x0) / 2, (y1 - y0) / 2
        out.append(dict(d, box=[cx - w, cy - h, cx + w, cy + h]))
    return out


def test_detector_finds_objects_better_than_random_boxes(trained):
    detector, test = trained
    rng = np.random.default_rng(SEED + 1000)
    found, control = [], []
    for item in test:
        detections = detector.detections_json(detector.detect(item.image, threshold=0.0))
        assert all(d["label"] in CLASSES and d["view"] is None for d in detections)
        truth = truth_json(item, CLASSES)
        found.append({"detections": detections, "truth": truth})
        control.append(
            {"detections": _random_boxes(detections, item.image.shape, rng), "truth": truth}
        )
    report = evaluate_detections(found, CLASSES)
    baseline = evaluate_detections(control, CLASSES)
    classes = report["classes"]
    n_truth = sum(c["n_truth"] for c in classes.values())
    n_tp = sum(c["n_tp"] for c in classes.values())
    n_tp_random = sum(c["n_tp"] for c in baseline["classes"].values())
    assert n_truth > 0
    # Recall at IoU 0.5 over all classes: seen 0.57-0.75 (seeds 1-8); random boxes of the
    # same number, sizes and scores find under 0.1. mAP seen 0.026-0.11, random <= 0.003.
    assert n_tp >= 0.4 * n_truth, (n_tp, n_truth)
    assert n_tp_random < 0.5 * n_tp, (n_tp_random, n_tp)
    # Ranking: the detector's scores put true objects well above random placements.
    assert report["map"] > max(0.01, 5 * baseline["map"]), (report["map"], baseline["map"])
