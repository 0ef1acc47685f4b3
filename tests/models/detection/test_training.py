"""Training the fragment / JointBoost / Hough detector on a small simulated dut3d set."""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace

import numpy as np
import pytest

from models.detection.artifact import ArtifactError, read_artifact, sidecar_path, write_artifact
from models.detection.calibration import calibrate_detector
from models.detection.cropped import evaluate_cropped
from models.detection.detector import SCORE_SIGMA, DetectionSettings, Detector, view_group
from models.detection.fragments import (
    FRAGMENT,
    OBJECT_WINDOW,
    SPATIAL_FILTERS,
    FragmentDictionary,
)
from models.detection.images import height_image
from models.detection.training import (
    LabelledImage,
    active_levels,
    fit_detector,
    fit_factors,
    load_dataset,
    load_image,
    pyramid_scales,
    truth_json,
)
from models.evaluation.detection_metrics import evaluate_detections
from models.reclassify.cascade import fit_cascade
from models.reclassify.features import feature_size
from models.scan.formats.npz import read_npz, write_npz
from models.sim.ground_truth import view_index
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


def _trained_on(dataset_dir, image_kind: str = "bearing_angle", **options):
    """(a small detector on ``image_kind`` images, its held-out test images)."""
    dataset = load_dataset(dataset_dir, classes=CLASSES, image_kind=image_kind)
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
        image_kind=image_kind,
        **options,
    )
    return detector, test


@pytest.fixture(scope="module")
def trained(dataset_dir):
    return _trained_on(dataset_dir)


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


def test_a_mirrored_image_is_the_mirrored_scan_loaded(dataset_dir, tmp_path):
    """``LabelledImage.mirrored`` flips what is loaded; the reference is the mirror-image
    scan (``PolarScan.mirrored``) written with the mirrored annotation and loaded: the
    same BA, depth and height images, boxes, labels and views, and the floor it fits
    within a few mm (RANSAC's sample differs)."""
    original, mirror = tmp_path / "original", tmp_path / "mirror"
    original.mkdir(), mirror.mkdir()
    document = _copy_scan(
        dataset_dir, original, lambda d: d["shapes"][0].update(flags={"difficult": True})
    )
    write_npz(read_npz(dataset_dir / "scan0000.npz").mirrored(), mirror / "scan0000.npz")
    width = document["imageWidth"]
    for shape in document["shapes"]:
        shape["points"] = [[width - x, y] for x, y in shape["points"]]
        view = int(shape["description"].removeprefix("view="))
        shape["description"] = f"view={-view % 12}"
    (mirror / "scan0000.json").write_text(json.dumps(document))
    kind = "bearing_angle+depth+height"
    mirrored = load_image(original, "scan0000", CLASSES, kind).mirrored(12)
    loaded = load_image(mirror, "scan0000", CLASSES, kind)
    assert mirrored.name == "scan0000:mirrored" and len(loaded.labels) > 1
    assert loaded.difficult.tolist() == [True] + [False] * (len(loaded.labels) - 1)
    np.testing.assert_array_equal(mirrored.image[..., :2], loaded.image[..., :2])
    np.testing.assert_allclose(mirrored.image[..., 2], loaded.image[..., 2], atol=0.01)
    np.testing.assert_array_equal(mirrored.depth, loaded.depth)
    for key in ("boxes", "labels", "views", "difficult"):
        np.testing.assert_array_equal(getattr(mirrored, key), getattr(loaded, key), key)
    rows, cols = np.nonzero(np.isfinite(loaded.depth))
    heights = [
        f.heights(rows, cols, loaded.depth[rows, cols]) for f in (mirrored.floor, loaded.floor)
    ]
    np.testing.assert_allclose(*heights, atol=0.01)


def test_mirroring_turns_a_view_the_other_way(rng):
    """The simulator's view of an object (counter-clockwise from facing the sensor) in
    the mirror-image scene (``x -> -x``: a heading ``a`` becomes ``pi - a``) is ``-K mod
    V`` of its view ``K``: what ``LabelledImage.mirrored`` gives the annotated views."""
    for _ in range(200):
        yaw, obj, sensor = rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        view = view_index(yaw, obj, sensor, 12)
        flip = np.array([-1.0, 1.0])
        mirrored = view_index(np.pi - yaw, obj * flip, sensor * flip, 12)
        relative = np.degrees(yaw - np.arctan2(*(sensor - obj)[::-1])) % 30
        if abs(relative - 15) > 1e-6:  # not on a sector edge
            assert mirrored == -view % 12
    item = LabelledImage(
        "a", np.zeros((4, 10), np.float32), np.array([[1.0, 0, 4, 2]]), np.array([1]), np.array([3])
    )
    assert item.mirrored(12).views.tolist() == [9] and item.mirrored(4).views.tolist() == [1]
    assert item.mirrored(12).boxes.tolist() == [[6.0, 0.0, 9.0, 2.0]]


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
    _finds_objects_better_than_random_boxes(*trained)


def _finds_objects_better_than_random_boxes(detector, test):
    rng = np.random.default_rng(SEED + 1000)
    found, control = [], []
    for item in test:
        detections = detector.detections_json(detector.detect(item.image))
        assert all(d["label"] in CLASSES and d["view"] is None for d in detections)
        truth = truth_json(item, CLASSES)
        found.append({"detections": detections, "truth": truth})
        control.append(
            {"detections": _random_boxes(detections, item.image.shape[:2], rng), "truth": truth}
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


def _same_detections(a, b):
    assert [(d.label, d.score, d.scale, d.low_confidence) for d in a] == [
        (d.label, d.score, d.scale, d.low_confidence) for d in b
    ]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.box, y.box)


def test_detector_keeps_only_the_fragments_it_uses(trained):
    detector, _ = trained
    assert len(detector.dictionary) == len(np.unique(detector.model.features_))
    assert detector.model.n_features_in_ == len(detector.dictionary)
    assert detector.training["n_fragments"] == 600 and detector.training["images"] == 32


def test_artifact_round_trips_bit_for_bit(trained, tmp_path):
    detector, test = trained
    digest = detector.save(tmp_path / "model.npz")
    data = (tmp_path / "model.npz").read_bytes()
    sidecar = json.loads(sidecar_path(tmp_path / "model.npz").read_text())
    assert sidecar["npz_sha256"] == digest
    assert sidecar["classes"] == list(CLASSES) and sidecar["n_views"] is None
    # Height gates need format 4 (an older reader would ignore them) ...
    assert detector.height_gates is not None and sidecar["format_version"] == 4
    assert sidecar["calibration"] is None
    # ... and without them or a calibration the archive stays readable by format 2.
    replace(detector, height_gates=None).save(tmp_path / "plain.npz")
    assert json.loads(sidecar_path(tmp_path / "plain.npz").read_text())["format_version"] == 2
    loaded = Detector.load(tmp_path / "model.npz")
    # Saving the loaded detector reproduces the archive byte for byte.
    assert loaded.save(tmp_path / "again.npz") == digest
    assert (tmp_path / "again.npz").read_bytes() == data
    for key, value in detector.model.to_arrays().items():
        np.testing.assert_array_equal(loaded.model.to_arrays()[key], value)
    np.testing.assert_array_equal(loaded.dictionary.patches, detector.dictionary.patches)
    assert loaded.scales == detector.scales and loaded.training == detector.training
    _same_detections(loaded.detect(test[0].image), detector.detect(test[0].image))


def test_a_detector_saved_before_score_smoothing_loads_unsmoothed(trained, tmp_path):
    """Files written before ``score_sigma`` existed were scored on unsmoothed maps (and
    calibrated on them): they load with 0, and detect as before."""
    detector, test = trained
    assert detector.settings.score_sigma == SCORE_SIGMA > 0
    detector.save(tmp_path / "m.npz")
    arrays, metadata = read_artifact(tmp_path / "m.npz")
    del metadata["detection"]["score_sigma"], metadata["detection"]["mirror_average"]
    write_artifact(tmp_path / "old.npz", arrays, metadata, version=metadata["format_version"])
    old = Detector.load(tmp_path / "old.npz")
    assert old.settings.score_sigma == 0.0 and old.settings.mirror_average is False
    unsmoothed = replace(detector, settings=replace(detector.settings, score_sigma=0.0))
    _same_detections(old.detect(test[0].image), unsmoothed.detect(test[0].image))
    smoothed = [d.score for d in detector.detect(test[0].image)]
    assert smoothed != [d.score for d in old.detect(test[0].image)]
    # Its calibration and second stage were fitted at its sigma: not a run-time option.
    with pytest.raises(ValueError, match="score_sigma is fixed when a detector is trained"):
        detector.detect(test[0].image, score_sigma=0.0)


def test_artifact_refuses_a_changed_or_foreign_file(trained, tmp_path):
    detector, _ = trained
    path = tmp_path / "model.npz"
    detector.save(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match="SHA-256 .* does not match model.json"):
        Detector.load(path)
    sidecar_path(path).unlink()
    with pytest.raises(ArtifactError, match="model.npz: not a detector archive"):
        Detector.load(path)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ArtifactError, match="no metadata"):
        Detector.load(tmp_path / "other.npz")
    with pytest.raises(ArtifactError, match="cannot read detector"):
        Detector.load(tmp_path / "missing.npz")


def test_calibrated_detector_ranks_by_log_odds_and_round_trips(trained, tmp_path):
    detector, test = trained
    calibrated = replace(detector, calibration=calibrate_detector(detector, test))
    assert calibrated.calibration.examples.sum() > 0
    item = test[0]
    raw = detector.detect(item.image, item.depth)
    found = calibrated.detect(item.image, item.depth)
    # The same detections, each scored slope * F + intercept of its label and level.
    key = {(d.label, tuple(d.box)): d for d in raw}
    assert sorted(key) == sorted((d.label, tuple(d.box)) for d in found)
    slope, intercept = calibrated.calibration.slope, calibrated.calibration.intercept
    for d in found:
        original = key[(d.label, tuple(d.box))]
        assert d.vote_score == original.score
        level = detector.scales.index(d.scale)
        assert d.score == pytest.approx(
            slope[d.label - 1] * d.vote_score + intercept[d.label - 1, level]
        )
    assert any(d.score != d.vote_score for d in found)
    assert [d.score for d in found] == sorted((d.score for d in found), reverse=True)
    entries = calibrated.detections_json(found)
    assert [e["vote_score"] for e in entries] == [d.vote_score for d in found]
    # Other scales than the trained ones (the cropped protocol) and calibrated=False: raw.
    assert all(d.vote_score is None for d in calibrated.detect(item.image, scales=(1.0,)))
    _same_detections(calibrated.detect(item.image, item.depth, calibrated=False), raw)

    digest = calibrated.save(tmp_path / "calibrated.npz")
    sidecar = json.loads(sidecar_path(tmp_path / "calibrated.npz").read_text())
    assert sidecar["format_version"] == 4  # it has height gates too
    replace(calibrated, height_gates=None).save(tmp_path / "ungated.npz")
    assert json.loads(sidecar_path(tmp_path / "ungated.npz").read_text())["format_version"] == 3
    counts = sidecar["calibration"]["training_detections"]
    assert [[c["true"], c["false"]] for c in counts] == calibrated.calibration.examples.tolist()
    loaded = Detector.load(tmp_path / "calibrated.npz")
    assert loaded.save(tmp_path / "again.npz") == digest
    _same_detections(loaded.detect(item.image, item.depth), found)
    assert loaded.compacted().calibration is loaded.calibration


def test_pyramid_scales_must_be_distinct(trained):
    detector, _ = trained
    with pytest.raises(ValueError, match="distinct"):
        replace(detector, scales=(detector.scales[0],) * len(detector.scales))


def test_view_groups_are_the_papers_label_sets():
    views = np.arange(12)
    # Paper 000, Section III-D: (1,1,2,2,...,6,6), (1,1,1,2,2,2,...), two halves; 0-based.
    assert view_group(views, 12, 6).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    assert view_group(views, 12, 4).tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    assert view_group(views, 12, 2).tolist() == [0] * 6 + [1] * 6
    assert view_group(views, 12, 12).tolist() == views.tolist()
    assert view_group([-1, 5], 12, 4).tolist() == [-1, 1]
    with pytest.raises(ValueError, match="5 views must divide the 12"):
        view_group(views, 12, 5)
    with pytest.raises(ValueError, match="views must be -1 or in 0..11"):
        view_group([12], 12, 4)


@pytest.fixture(scope="module")
def multiview(dataset_dir):
    dataset = load_dataset(dataset_dir, classes=("chair",))
    train, test = dataset[:-N_TEST], dataset[-N_TEST:]
    detector = fit_detector(
        train,
        ("chair",),
        n_fragments=300,
        n_rounds=30,
        n_thresholds=64,
        search="best_first",
        n_negatives=20,
        rng=np.random.default_rng(SEED),
        n_views=4,
    )
    return detector, test


def test_multiview_trains_one_label_per_view(multiview, tmp_path):
    detector, test = multiview
    assert detector.model.n_classes_ == 4
    assert detector.label_classes.tolist() == [1, 1, 1, 1]
    assert detector.label_views.tolist() == [0, 1, 2, 3]
    assert detector.box_sizes.shape == (4, 2)
    detector.save(tmp_path / "mv.npz")
    loaded = Detector.load(tmp_path / "mv.npz")
    assert loaded.n_views == 4 and loaded.label_views.tolist() == [0, 1, 2, 3]
    _same_detections(loaded.detect(test[0].image), detector.detect(test[0].image))


def test_multiview_merges_views_and_keeps_the_best(multiview):
    detector, test = multiview
    from models.evaluation.boxes import iou_matrix

    for item in test[:3]:
        detections = detector.detect(item.image)
        items = detector.detections_json(detections)
        assert {d["view"] for d in items} <= {0, 1, 2, 3}
        assert all(d["label"] == "chair" for d in items)
        # One NMS over all views: no two kept chairs overlap by more than the NMS IoU.
        boxes = np.array([d["box"] for d in items]).reshape(-1, 4)
        overlap = iou_matrix(boxes, boxes)
        np.fill_diagonal(overlap, 0)
        assert overlap.max(initial=0) <= detector.settings.nms_iou
        # The view kept is the argmax over views of the score maps at the peak.
        per_view = detector.detect(item.image, groups=None)
        for d in detections[:5]:
            rivals = [
                r
                for r in per_view
                if iou_matrix(r.box[None], d.box[None])[0, 0] > detector.settings.nms_iou
            ]
            assert d.score >= max(r.score for r in rivals)


def test_multiview_needs_views(dataset_dir):
    dataset = load_dataset(dataset_dir, names=["scan0000"], classes=("chair",))
    item = dataset[0]
    item.views[:] = -1
    with pytest.raises(ValueError, match="scan0000: .* objects have no view=K annotation"):
        fit_detector([item], ("chair",), n_views=4)


def test_a_mirror_averaged_detector_finds_objects_and_keeps_the_setting(dataset_dir, tmp_path):
    """Trained with ``mirror_average``, a detector finds the held-out objects, scores
    otherwise than without it, saves and loads the setting, and refuses it as a
    run-time override."""
    detector, test = _trained_on(dataset_dir, settings=DetectionSettings(mirror_average=True))
    _finds_objects_better_than_random_boxes(detector, test)
    detector.save(tmp_path / "m.npz")
    assert Detector.load(tmp_path / "m.npz").settings.mirror_average is True
    assert detector.run_settings()["mirror_average"] is True
    plain = replace(detector, settings=replace(detector.settings, mirror_average=False))
    assert [d.score for d in plain.detect(test[0].image)] != [
        d.score for d in detector.detect(test[0].image)
    ]
    with pytest.raises(ValueError, match="mirror_average is fixed when a detector is trained"):
        detector.detect(test[0].image, mirror_average=False)
    with pytest.raises(ValueError, match="mirror_average must be true or false"):
        DetectionSettings(mirror_average="yes")


def test_mirror_averaging_refuses_views(dataset_dir):
    """A view's mirror is another view: refused."""
    dataset = load_dataset(dataset_dir, names=["scan0000"], classes=("chair",))
    with pytest.raises(ValueError, match="mirror_average needs a detector without views"):
        fit_detector(
            dataset, ("chair",), n_views=4, settings=DetectionSettings(mirror_average=True)
        )


def _boxes_with_factors(factors):
    """Boxes 56 wide whose fit factor (28 / h when h >= 14) is each of ``factors``."""
    return np.array([[0.0, 0.0, 28.0, 28.0 / f] for f in factors])


def test_geometric_pyramid_spans_the_objects():
    boxes = _boxes_with_factors([0.5, 0.7, 1.3, 2.0])
    assert pyramid_scales(boxes, quantiles=(0.0, 1.0), step=2.0) == (2.0, 1.0, 0.5)
    # No object is more than sqrt(step) from a level.
    levels = np.array(pyramid_scales(boxes, quantiles=(0.0, 1.0), step=1.19))
    factors = fit_factors(boxes)
    nearest = np.abs(np.log(factors[:, None]) - np.log(levels[None, :])).min(axis=1)
    assert nearest.max() <= np.log(1.19) / 2 + 1e-3
    with pytest.raises(ValueError, match="step must exceed 1"):
        pyramid_scales(boxes, step=1.0)


def test_active_levels_follow_each_labels_sizes():
    scales = (2.0, 1.0, 0.5)
    # Label 1 only near 2; label 2 from 0.5 to 0.9; label 3 everywhere.
    boxes = _boxes_with_factors([2.0, 1.9, 0.5, 0.6, 0.9, 0.4, 3.0])
    labels = np.array([1, 1, 2, 2, 2, 3, 3])
    active = active_levels(boxes, labels, 3, scales, quantiles=(0.0, 1.0))
    # Level shares on the log axis: 2 covers [1.41, 2.83], 1 [0.71, 1.41], 0.5 [0.35, 0.71].
    assert active.tolist() == [
        [True, False, False],
        [False, True, True],
        [True, True, True],
    ]


def test_detections_come_only_from_active_levels(trained):
    detector, test = trained
    assert detector.label_levels.shape == (4, len(detector.scales))
    assert detector.label_levels.any(axis=1).all()
    for item in test[:2]:
        for d in detector.detect(item.image, threshold=-np.inf):
            assert detector.label_levels[d.label - 1, detector.scales.index(d.scale)]


def test_bootstrapping_adds_the_false_peaks_as_background(dataset_dir, monkeypatch):
    from models.detection import hough
    from models.detection.training import hard_negatives

    dataset = load_dataset(dataset_dir, names=[f"scan{i:04d}" for i in range(6)])
    options = dict(n_fragments=150, n_rounds=15, n_thresholds=32, search="best_first")
    plain = fit_detector(dataset, CLASSES, rng=0, **options)
    boosted = fit_detector(
        dataset, CLASSES, rng=0, bootstrap_rounds=1, mined_per_image=20, **options
    )
    before, after = plain.training["examples"], boosted.training["examples"]
    assert after["positives"] == before["positives"]
    assert before["negatives"] < after["negatives"] <= before["negatives"] + 20 * len(dataset)
    # One row of all fragments' features per mined peak, at most per_image per scan.
    # Mined on the peaks the detector finds: of its smoothed score maps.
    sigmas, level_candidates = [], hough.level_candidates
    monkeypatch.setattr(
        hough,
        "level_candidates",
        lambda *args: sigmas.append(args[8:]) or level_candidates(*args),
    )
    mirrored = replace(plain, settings=replace(plain.settings, mirror_average=True))
    rows = hard_negatives(mirrored, dataset[:2], per_image=10)
    assert rows.shape[1] == len(plain.dictionary) and 0 < len(rows) <= 20
    # (score_sigma, mirror_average): the detector's.
    assert sigmas and set(sigmas) == {(SCORE_SIGMA, True)}


def test_an_ensemble_scores_the_mean_of_its_members(dataset_dir):
    """``n_members=2``: member 0 is the single detector of the same seed (the members draw
    from one generator in turn), its stumps halved; member 1 follows with its own
    fragments and negatives; one model, one dictionary."""
    dataset = load_dataset(dataset_dir, names=[f"scan{i:04d}" for i in range(6)])
    options = dict(n_fragments=150, n_rounds=15, n_thresholds=32, search="best_first")
    single = fit_detector(dataset, CLASSES, rng=0, **options)
    pair = fit_detector(dataset, CLASSES, rng=0, n_members=2, **options)
    assert pair.training["n_members"] == 2 and single.training["n_members"] == 1
    first, second = pair.model, single.model
    assert len(first.features_) == 30
    np.testing.assert_array_equal(first.thresholds_[:15], second.thresholds_)
    np.testing.assert_array_equal(first.subsets_[:15], second.subsets_)
    np.testing.assert_allclose(first.a_[:15], second.a_ / 2, rtol=1e-15)
    np.testing.assert_allclose(first.k_[:15], second.k_ / 2, rtol=1e-15)
    # The first member's rounds vote with the single detector's fragments.
    for j, k in zip(first.features_[:15], second.features_, strict=True):
        size = pair.dictionary.sizes[j]
        assert size == single.dictionary.sizes[k]
        np.testing.assert_array_equal(
            pair.dictionary.patches[j, :size, :size], single.dictionary.patches[k, :size, :size]
        )
    assert len(pair.dictionary) == len(np.unique(first.features_)) > len(single.dictionary)
    examples, one = pair.training["examples"], single.training["examples"]
    assert examples["positives"] == one["positives"] and examples["negatives"] > one["negatives"]
    for bad in (0, 2.0, None, True):
        with pytest.raises(ValueError, match="n_members must be a whole number >= 1"):
            fit_detector(dataset, CLASSES, n_members=bad, **options)
    with pytest.raises(ValueError, match="bootstrap_rounds needs n_members = 1"):
        fit_detector(dataset, CLASSES, n_members=2, bootstrap_rounds=1, **options)


def test_training_reports_its_progress_stage_by_stage(dataset_dir):
    names = [f"scan{i:04d}" for i in range(6)]
    reports = []
    dataset = load_dataset(dataset_dir, names=names, progress=lambda *r: reports.append(r))
    assert reports == [("loading scans", k, 6) for k in range(1, 7)]
    reports.clear()
    options = dict(n_fragments=150, n_rounds=15, n_thresholds=32, bootstrap_rounds=1)
    told = fit_detector(dataset, CLASSES, rng=0, progress=lambda *r: reports.append(r), **options)
    rounds = [("boosting", r, 15) for r in range(1, 16)]
    assert reports == [
        *[("training examples", k, 6) for k in range(1, 7)],
        *rounds,
        *[("mining hard negatives", k, 6) for k in range(1, 7)],
        *rounds,  # boosting again, with the mined negatives
    ]
    # Being told changes nothing.
    untold = fit_detector(dataset, CLASSES, rng=0, **options)
    for name, array in told.model.to_arrays().items():
        np.testing.assert_array_equal(array, untold.model.to_arrays()[name], err_msg=name)


def test_depth_must_match_the_image(trained):
    detector, test = trained
    with pytest.raises(ValueError, match=r"depth \(10, 10\) and image .* differ in shape"):
        detector.detect(test[0].image, np.ones((10, 10), dtype=np.float32))


# BA and depth as the two channels of one image (models.detection.images).


@pytest.fixture(scope="module")
def trained_on_both(dataset_dir):
    return _trained_on(dataset_dir, "bearing_angle+depth")


def test_two_channel_images_are_the_ba_and_depth_images(dataset_dir):
    names = ["scan0000", "scan0001"]
    both = load_dataset(dataset_dir, names=names, image_kind="bearing_angle+depth")
    ba = load_dataset(dataset_dir, names=names)
    depth = load_dataset(dataset_dir, names=names, image_kind="depth")
    for b, a, d in zip(both, ba, depth, strict=True):
        assert b.image.shape == a.image.shape + (2,) and b.image.dtype == np.float32
        np.testing.assert_array_equal(b.image[..., 0], a.image)
        np.testing.assert_array_equal(b.image[..., 1], d.image)
        np.testing.assert_array_equal(b.boxes, a.boxes)
    with pytest.raises(ValueError, match="unknown image kind 'rgb'"):
        load_dataset(dataset_dir, names=names, image_kind="rgb")


def test_two_channel_detector_uses_both_and_finds_objects(trained_on_both):
    detector, test = trained_on_both
    channels = detector.dictionary.filter_index // len(SPATIAL_FILTERS)
    assert detector.dictionary.n_channels == 2 and set(channels.tolist()) == {0, 1}
    _finds_objects_better_than_random_boxes(detector, test)


def test_two_channel_second_stage_describes_both_channels(dataset_dir, trained, trained_on_both):
    detector, test = trained_on_both
    both = load_dataset(dataset_dir, classes=CLASSES, image_kind="bearing_angle+depth")
    cascade = fit_cascade(detector, both[:12], n_rounds=5, rng=0)
    assert cascade.reclassifiers
    for reclassifier in cascade.reclassifiers.values():
        assert reclassifier.n_channels == 2
        assert reclassifier.model.n_features_in_ == feature_size(
            reclassifier.window, reclassifier.features, n_channels=2
        )
    two_stage = replace(detector, cascade=cascade)
    item = test[0]
    stages = {d.stage for d in two_stage.detect(item.image, item.depth, item.floor)}
    assert stages <= {"vote", "reclassified"}
    ba_cascade = fit_cascade(trained[0], trained[1][:3], n_rounds=5, rng=0)
    with pytest.raises(ValueError, match="describes 1-channel images; the fragments are cut"):
        replace(detector, cascade=ba_cascade)


def test_two_channel_artifact_round_trips_as_version_5(trained_on_both, tmp_path):
    detector, test = trained_on_both
    digest = detector.save(tmp_path / "model.npz")
    sidecar = json.loads(sidecar_path(tmp_path / "model.npz").read_text())
    # An older reader would misread the channel of a fragment: format 5.
    assert sidecar["format_version"] == 5 and sidecar["image_kind"] == "bearing_angle+depth"
    loaded = Detector.load(tmp_path / "model.npz")
    assert loaded.save(tmp_path / "again.npz") == digest
    item = test[0]
    _same_detections(loaded.detect(item.image, item.depth), detector.detect(item.image, item.depth))
    with pytest.raises(ValueError, match="bearing_angle images have 1 channel"):
        replace(detector, image_kind="bearing_angle")
    with pytest.raises(ValueError, match="cut from 2-channel images; got an image of shape"):
        detector.detect(item.image[..., 0], item.depth)


def test_version_5_needs_its_channels_and_channels_need_version_5(trained_on_both, tmp_path):
    """A reader of versions 1-4 would take a depth fragment's filter index for a
    missing filter, or a two-channel detector for a BA one: such files are refused."""
    detector, _ = trained_on_both
    detector.save(tmp_path / "m.npz")
    arrays, metadata = read_artifact(tmp_path / "m.npz")
    write_artifact(tmp_path / "old.npz", arrays, metadata, version=4)
    with pytest.raises(ArtifactError, match="format version 4 but members of version 5"):
        Detector.load(tmp_path / "old.npz")
    del arrays["fragments/n_channels"]
    write_artifact(tmp_path / "bare.npz", arrays, metadata, version=5)
    with pytest.raises(ArtifactError, match="format version 5 but members of version 4"):
        Detector.load(tmp_path / "bare.npz")


def test_images_and_detectors_must_have_the_same_channels(trained, trained_on_both):
    ba_detector, ba_test = trained
    both_detector, both_test = trained_on_both
    with pytest.raises(ValueError, match="cut from 1-channel images; got an image of shape"):
        ba_detector.detect(both_test[0].image, both_test[0].depth)
    with pytest.raises(ValueError, match="bearing_angle images have 1 channel.* training images"):
        fit_detector(both_test, CLASSES, n_fragments=10, image_kind="bearing_angle")
    with pytest.raises(ValueError, match="bearing_angle\\+depth images have 2 channel"):
        fit_detector(ba_test, CLASSES, n_fragments=10, image_kind="bearing_angle+depth")


def test_two_channel_detector_under_the_cropped_protocol(trained, trained_on_both):
    """The crops are cut around the same objects whatever the image; the two-channel
    crops are cut from both channels."""
    reports = [evaluate_cropped(detector, test) for detector, test in (trained, trained_on_both)]
    assert reports[1]["protocol"]["crops"] == reports[0]["protocol"]["crops"]
    assert sum(reports[1]["protocol"]["crops"].values()) > 0
    assert 0 < reports[1]["map"] <= 1


@pytest.fixture(scope="module")
def trained_with_probes(dataset_dir):
    return _trained_on(dataset_dir, "bearing_angle+depth+height", probes=True)


def test_height_channel_is_the_height_above_the_scans_floor(dataset_dir):
    names = ["scan0000", "scan0001"]
    three = load_dataset(dataset_dir, names=names, image_kind="bearing_angle+depth+height")
    both = load_dataset(dataset_dir, names=names, image_kind="bearing_angle+depth")
    for t, b in zip(three, both, strict=True):
        assert t.image.shape == b.image.shape[:2] + (3,)
        np.testing.assert_array_equal(t.image[..., :2], b.image)
        assert t.floor is not None
        np.testing.assert_array_equal(t.image[..., 2], height_image(t.depth, t.floor))


def test_detector_with_probes_uses_them_and_finds_objects(trained_with_probes):
    detector, test = trained_with_probes
    probe = detector.dictionary.kind != FRAGMENT
    assert probe.any() and (~probe).any()
    # Fragments come from the BA and depth channels only; the height is probed.
    channels = detector.dictionary.filter_index[~probe] // len(SPATIAL_FILTERS)
    assert set(channels.tolist()) <= {0, 1}
    assert detector.training["probes"] is True
    assert detector.metadata()["n_probes"] == int(probe.sum())
    _finds_objects_better_than_random_boxes(detector, test)


def test_probe_artifact_round_trips_as_version_6(trained_with_probes, tmp_path):
    detector, test = trained_with_probes
    digest = detector.save(tmp_path / "model.npz")
    assert json.loads(sidecar_path(tmp_path / "model.npz").read_text())["format_version"] == 6
    loaded = Detector.load(tmp_path / "model.npz")
    assert loaded.save(tmp_path / "again.npz") == digest
    np.testing.assert_array_equal(loaded.dictionary.kind, detector.dictionary.kind)
    item = test[0]
    _same_detections(
        loaded.detect(item.image, item.depth, item.floor),
        detector.detect(item.image, item.depth, item.floor),
    )
    # A probe must read the channel its kind is for.
    arrays = detector.dictionary.to_arrays()
    height = arrays["kind"] == 1
    arrays["filter_index"] = np.where(height, 1 * len(SPATIAL_FILTERS), arrays["filter_index"])
    with pytest.raises(ValueError, match="height probe .* must read the height channel"):
        replace(detector, dictionary=FragmentDictionary.from_arrays(arrays))
    # A reader of version 5 would correlate the probes as 1 x 1 fragments: refused.
    arrays, metadata = read_artifact(tmp_path / "model.npz")
    write_artifact(tmp_path / "old.npz", arrays, metadata, version=5)
    with pytest.raises(ArtifactError, match="format version 5 but members of version 6"):
        Detector.load(tmp_path / "old.npz")


def test_probes_need_metric_channels_and_the_height_channel_needs_probes(dataset_dir):
    three = load_dataset(dataset_dir, names=["scan0000"], image_kind="bearing_angle+depth+height")
    ba = load_dataset(dataset_dir, names=["scan0000"])
    with pytest.raises(ValueError, match="height channel .* is there for probes"):
        fit_detector(three, CLASSES, n_fragments=10, image_kind="bearing_angle+depth+height")
    with pytest.raises(ValueError, match="probes read depth or height channels"):
        fit_detector(ba, CLASSES, n_fragments=10, probes=True)
