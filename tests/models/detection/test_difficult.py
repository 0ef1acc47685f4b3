"""Objects flagged ``difficult`` in a LabelMe annotation (PASCAL VOC's flag): ignore
regions for evaluation, nothing learnt from them in training, in every stage."""

from __future__ import annotations

import json
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from models.detection import calibration, training
from models.detection.calibration import IGNORED, TP, calibrate_detector, judge
from models.detection.cropped import cropped_tests
from models.detection.detector import DetectionSettings
from models.detection.fragments import sample_fragments, training_examples
from models.detection.hough import Detection
from models.detection.training import (
    LabelledImage,
    evaluate_on,
    fit_detector,
    load_dataset,
    truth_json,
    view_labelled,
)
from models.reclassify import cascade
from models.reclassify.cascade import background_boxes, fit_cascade
from models.sim.presets import generate

CLASSES = ("chair", "monitor", "desk", "sofa")
N_SCANS = 12


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dut3d")
    generate("dut3d", folder, seed=2, n_scenes=N_SCANS, workers=1)
    return folder


def _largest_chair(dataset_dir) -> tuple[str, int]:
    """(scan, shape index) of the largest chair of the dataset."""
    best = ("", -1, 0.0)
    for path in sorted(dataset_dir.glob("scan*.json")):
        for index, shape in enumerate(json.loads(path.read_text())["shapes"]):
            (x0, y0), (x1, y1) = shape["points"]
            if shape["label"] == "chair" and (x1 - x0) * (y1 - y0) > best[2]:
                best = (path.stem, index, (x1 - x0) * (y1 - y0))
    assert best[1] >= 0, "the dataset has no chair"
    return best[0], best[1]


def _copy(dataset_dir, folder, name, edit):
    """The dataset copied to ``folder`` with scan ``name``'s shapes edited."""
    folder.mkdir()
    for path in dataset_dir.glob("scan*"):
        shutil.copy(path, folder / path.name)
    document = json.loads((folder / f"{name}.json").read_text())
    edit(document["shapes"])
    (folder / f"{name}.json").write_text(json.dumps(document))
    return folder


@pytest.fixture(scope="module")
def flagged(dataset_dir, tmp_path_factory):
    """(the dataset with its largest chair flagged difficult, with it deleted, the scan
    and shape index)."""
    name, index = _largest_chair(dataset_dir)
    root = tmp_path_factory.mktemp("edited")

    def flag(shapes):
        shapes[index]["flags"] = {"difficult": True}

    def delete(shapes):
        del shapes[index]

    return (
        _copy(dataset_dir, root / "flagged", name, flag),
        _copy(dataset_dir, root / "deleted", name, delete),
        name,
        index,
    )


def test_a_flagged_object_is_loaded_difficult_and_judged_an_ignore_region(flagged):
    folder, _, name, index = flagged
    item = load_dataset(folder, [name], CLASSES)[0]
    expected = np.zeros(len(item.labels), dtype=bool)
    expected[index] = True
    np.testing.assert_array_equal(item.difficult, expected)
    assert [t["difficult"] for t in truth_json(item, CLASSES)] == expected.tolist()
    plain = item.without_difficult()
    assert len(plain.labels) == len(item.labels) - 1 and not plain.difficult.any()
    np.testing.assert_array_equal(plain.boxes, np.delete(item.boxes, index, axis=0))
    # Unflagged images are their own training set.
    assert plain.without_difficult() is plain
    with pytest.raises(ValueError, match="2 objects but 1 difficult flags"):
        LabelledImage("x", item.image, item.boxes[:2], item.labels[:2], item.views[:2],
                      difficult=[True])  # fmt: skip


def test_a_difficult_object_gives_no_examples_and_shapes_the_others(rng):
    image = rng.random((120, 160)).astype(np.float32)
    boxes = np.array([[20.0, 30.0, 60.0, 90.0], [90.0, 20.0, 140.0, 100.0]])
    labels = np.array([1, 2])
    dictionary = sample_fragments(
        [image[30:90, 20:60], image[20:100, 90:140]], labels, 40, np.random.default_rng(0)
    )

    def examples(difficult):
        return training_examples(
            [image], [boxes], [labels], dictionary, n_negatives=12, jitter=1,
            part_negatives=6, rng=np.random.default_rng(5), difficult_per_image=[difficult],
        )  # fmt: skip

    X_all, y_all = examples([False, False])
    X, y = examples([False, True])
    # The second object gives nothing; the first gets exactly the rows it gets when the
    # second is an ordinary object: its box still keeps the negatives off it.
    assert 2 not in y and np.sum(y == 1) == 9
    n = len(y)
    np.testing.assert_array_equal(X, X_all[:n])
    np.testing.assert_array_equal(y, y_all[:n])
    assert np.sum(y_all == 2) == 9


def test_training_learns_from_a_difficult_object_what_it_learns_without_it(flagged):
    flagged_dir, deleted_dir, _, _ = flagged
    options = dict(n_fragments=150, n_rounds=12, n_thresholds=32, search="best_first", rng=0)
    with_flag = fit_detector(load_dataset(flagged_dir, classes=CLASSES), CLASSES, **options)
    without = fit_detector(load_dataset(deleted_dir, classes=CLASSES), CLASSES, **options)
    assert with_flag.training["examples"] == without.training["examples"]
    np.testing.assert_array_equal(with_flag.box_sizes, without.box_sizes)
    assert with_flag.scales == without.scales
    np.testing.assert_array_equal(with_flag.label_levels, without.label_levels)
    np.testing.assert_array_equal(with_flag.range_gates, without.range_gates)
    np.testing.assert_array_equal(with_flag.height_gates, without.height_gates)


def test_a_multiview_detector_needs_no_view_of_a_difficult_object(flagged):
    folder, _, name, index = flagged
    item = load_dataset(folder, [name], CLASSES)[0]
    item.views[index] = -1
    (relabelled,), _, _ = view_labelled([item], len(CLASSES), 4, 12)
    assert relabelled.labels[index] == (item.labels[index] - 1) * 4 + 1
    item.difficult[index] = False
    with pytest.raises(ValueError, match=f"{name}: 1 objects have no view=K"):
        view_labelled([item], len(CLASSES), 4, 12)


def test_every_stage_of_training_is_told_which_objects_are_difficult(flagged, monkeypatch):
    """The wiring the count checks above cannot see: the examples keep clear of the
    difficult boxes, the calibration and the second stage judge detections on them as
    ignored."""
    folder, _, name, index = flagged
    images = load_dataset(folder, classes=CLASSES)
    seen = {}

    def spy(key, function):
        def wrapped(*args, **kwargs):
            seen.setdefault(key, []).append((args, kwargs))
            return function(*args, **kwargs)

        return wrapped

    monkeypatch.setattr(training, "training_examples", spy("examples", training_examples))
    detector = fit_detector(
        images, CLASSES, n_fragments=150, n_rounds=12, n_thresholds=32, search="best_first",
        rng=0,
    )  # fmt: skip
    ((args, kwargs),) = seen["examples"]
    assert [len(b) for b in args[1]] == [len(item.labels) for item in images]  # every box
    flags = kwargs["difficult_per_image"]
    assert [list(f) for f in flags] == [list(item.difficult) for item in images]

    monkeypatch.setattr(calibration, "judge", spy("judge", calibration.judge))
    voted = detector.voting_detections(images)
    calibrate_detector(detector, images, voted)
    judged = {id(args[1]): args[4] for args, _ in seen["judge"]}
    item = next(item for item in images if item.name == name)
    np.testing.assert_array_equal(judged[id(item.boxes)], item.difficult)

    monkeypatch.setattr(cascade, "_judged_detections", spy("cascade", cascade._judged_detections))
    fit_cascade(detector, images, classes=[1], n_rounds=3, rng=0, voted=voted)
    chair_flags = [args[3] for args, _ in seen["cascade"]]
    i = [item.name for item in images].index(name)
    np.testing.assert_array_equal(chair_flags[i], item.difficult[item.labels == 1])
    assert chair_flags[i].sum() == 1 and item.labels[index] == 1


def test_evaluation_does_not_count_a_difficult_object(dataset_dir, flagged):
    flagged_dir, _, name, _ = flagged
    original = load_dataset(dataset_dir, classes=CLASSES)
    detector = fit_detector(
        original, CLASSES, n_fragments=150, n_rounds=12, n_thresholds=32, search="best_first",
        rng=0, use_height=False, settings=DetectionSettings(score_sigma=0.0),
    )  # fmt: skip
    # The scan with the flagged chair, every peak of the unsmoothed maps a detection.
    scan = [item for item in original if item.name == name]
    every_peak = {"threshold": -np.inf, "max_detections": None}
    plain = evaluate_on(detector, scan, **every_peak)["classes"]["chair"]
    marked = evaluate_on(detector, load_dataset(flagged_dir, [name], CLASSES), **every_peak)
    marked = marked["classes"]["chair"]
    assert marked["n_truth"] == plain["n_truth"] - 1
    assert marked["n_ignored_truth"] == plain["n_ignored_truth"] + 1
    # The same detections, each now TP, FP or ignored; some lay on the flagged chair.
    total = ("n_tp", "n_fp", "n_ignored")
    assert sum(marked[k] for k in total) == sum(plain[k] for k in total)
    assert marked["n_ignored"] > plain["n_ignored"]
    assert marked["n_tp"] <= plain["n_tp"] and marked["n_fp"] <= plain["n_fp"]


def _two_chairs(difficult) -> LabelledImage:
    image = np.random.default_rng(3).random((200, 300)).astype(np.float32)
    # 40 x 60 and 44 x 64: one scale for the cropped protocol, two sizes.
    boxes = np.array([[100.0, 60.0, 140.0, 120.0], [145.0, 58.0, 189.0, 122.0]])
    return LabelledImage(
        "two", image, boxes, np.array([1, 1]), np.array([-1, -1]), difficult=difficult
    )


def test_a_difficult_object_gets_no_crop_and_is_ignored_in_the_others():
    both = cropped_tests([_two_chairs([False, False])], CLASSES, rng=0)
    assert len(both) == 2
    assert [[t["difficult"] for t in test.truth] for test in both] == [[False, False]] * 2
    one = cropped_tests([_two_chairs([False, True])], CLASSES, rng=0)
    assert len(one) == 1
    assert [t["difficult"] for t in one[0].truth] == [False, True]


def test_a_detection_on_a_difficult_object_is_neither_true_nor_false():
    chairs = _two_chairs([False, True])
    detections = [
        Detection(label=1, score=s, box=box, scale=1.0)
        for s, box in zip((2.0, 1.0), chairs.boxes, strict=True)
    ]
    status = judge(detections, chairs.boxes, chairs.labels, [1], chairs.difficult)
    assert status.tolist() == [TP, IGNORED]


def test_the_second_stage_takes_no_positive_or_background_window_on_a_difficult_object(
    monkeypatch,
):
    avoided, drawn = [], []

    def recording(image_shape, object_boxes, sizes, n, rng):
        avoided.append(np.asarray(object_boxes))
        drawn.append(np.asarray(sizes))
        return background_boxes(image_shape, object_boxes, sizes, n, rng)

    monkeypatch.setattr(cascade, "background_boxes", recording)
    chairs = _two_chairs([False, True])
    windows, y = cascade.class_windows([chairs], 1, (16, 12), 20, np.random.default_rng(0))
    assert int(np.sum(y == 1)) == 1 and len(windows) > 1
    # Background windows keep clear of both chairs, and their sizes are the positive's.
    np.testing.assert_array_equal(avoided[-1], chairs.boxes)
    np.testing.assert_array_equal(drawn[-1], [[60.0, 40.0]])
    # Unflagged, both chairs are positives.
    plain = SimpleNamespace(
        image=chairs.image,
        boxes=chairs.boxes,
        labels=chairs.labels,
        difficult=np.zeros(len(chairs.labels), dtype=bool),
    )
    _, y_plain = cascade.class_windows([plain], 1, (16, 12), 20, np.random.default_rng(0))
    assert int(np.sum(y_plain == 1)) == 2
