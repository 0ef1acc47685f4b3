"""The voting-then-reclassification cascade: band, examples, the artifact and the rule that
boxes outside the band are never touched."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from models.detection.artifact import read_artifact, write_artifact
from models.detection.calibration import calibrate_detector
from models.detection.detector import Detector
from models.detection.hough import Detection
from models.detection.training import fit_detector, load_dataset, truth_json
from models.evaluation.boxes import iou_matrix
from models.evaluation.detection_metrics import FP, IGNORED, TP, evaluate_detections
from models.reclassify.boosting import RUSSMOTEBoostClassifier
from models.reclassify.cascade import (
    BACKGROUND_MAX_IOU,
    Cascade,
    Reclassifier,
    _judged_detections,
    background_boxes,
    class_windows,
    fit_cascade,
    precise_score,
    rank_rejected_last,
    window_shape,
)
from models.reclassify.features import feature_size, hog_lbp, window_features, window_stack
from models.sim.presets import generate

CLASSES = ("chair", "monitor", "desk", "sofa")


def test_window_shape_follows_the_mean_aspect_ratio():
    square = np.array([[0, 0, 40, 40], [10, 10, 30, 32]], dtype=float)
    assert window_shape(square) == (32, 32)  # the paper's chair window
    wide = np.array([[0, 0, 100, 50], [0, 0, 60, 30]], dtype=float)
    assert window_shape(wide) == (28, 56)  # the paper's sofa window
    assert window_shape([[0, 0, 10, 40]]) == (32, 32)  # narrow: never below square
    with pytest.raises(ValueError, match="at least one box"):
        window_shape(np.zeros((0, 4)))


def test_background_boxes_stay_inside_and_off_the_objects():
    rng = np.random.default_rng(0)
    objects = np.array([[10, 10, 60, 50], [100, 20, 140, 90]], dtype=float)
    sizes = np.array([[40, 50], [30, 30]], dtype=float)  # (height, width)
    boxes = background_boxes((120, 200), objects, sizes, 20, rng)
    assert boxes.shape == (20, 4)
    assert np.all(boxes[:, :2] >= 0) and np.all(boxes[:, 2] <= 200) and np.all(boxes[:, 3] <= 120)
    assert iou_matrix(boxes, objects).max() <= BACKGROUND_MAX_IOU
    drawn = np.stack([boxes[:, 3] - boxes[:, 1], boxes[:, 2] - boxes[:, 0]], axis=1)
    assert all(np.any(np.all(np.isclose(d, sizes), axis=1)) for d in drawn)
    # No size fits: nothing, not an endless loop.
    assert background_boxes((20, 20), objects, sizes, 5, rng).shape == (0, 4)


def test_precise_score_hand_worked():
    scores = np.array([5.0, 4.0, 3.0, 2.0, 1.0])
    true = np.array([1, 1, 0, 1, 0], dtype=bool)
    # Precision of the top 1..5: 1, 1, 2/3, 3/4, 3/5.
    assert precise_score(scores, true, 0.75) == 4.0  # the top 3 fall to 2/3
    assert precise_score(scores, true, 0.6) == 1.0  # every prefix is precise enough
    assert precise_score(scores, true, 1.0) == 4.0
    # A false positive on top: no score is precise.
    assert precise_score(scores, ~true, 0.5) == np.inf
    # Ties count together: at 3.0 both tied boxes are in (precision 1/2).
    assert precise_score([3.0, 3.0, 2.0], [True, False, True], 0.9) == np.inf
    assert precise_score([], [], 0.9) == np.inf


def _bright_square_images(rng, n=12, shape=(80, 120)):
    """Images with bright squares (objects, class 1) on noise, and their boxes."""
    images, boxes = [], []
    for _ in range(n):
        image = rng.random(shape).astype(np.float32) * 0.3
        row, col = rng.integers(5, 40), rng.integers(5, 80)
        image[row : row + 30, col : col + 30] += 1.0
        image[row + 10 : row + 20, col + 10 : col + 20] -= 0.8  # a ring: structure for HOG
        images.append(image)
        boxes.append(np.array([[col, row, col + 30, row + 30]], dtype=float))
    return images, boxes


class _Item:
    def __init__(self, image, boxes):
        self.image, self.boxes, self.labels = image, boxes, np.ones(len(boxes), dtype=np.int64)
        self.difficult = np.zeros(len(boxes), dtype=bool)


@pytest.fixture(scope="module")
def square_reclassifier():
    rng = np.random.default_rng(3)
    images, boxes = _bright_square_images(rng)
    items = [_Item(i, b) for i, b in zip(images, boxes, strict=True)]
    windows, y = class_windows(items, 1, (32, 32), 20, rng)
    assert windows.shape == (len(items) * 21, 32, 32) and windows.dtype == np.float32
    X = hog_lbp(windows)
    assert X.shape == (len(items) * 21, hog_lbp(np.zeros((1, 32, 32))).shape[1])
    assert int(y.sum()) == len(items)
    model = RUSSMOTEBoostClassifier(n_rounds=10, random_state=0).fit(X, y)
    return Reclassifier((32, 32), model, precise_above=2.0, features="hog_lbp"), items


def test_cascade_changes_nothing_outside_the_band(square_reclassifier):
    reclassifier, items = square_reclassifier
    item = items[0]
    on_object = item.boxes[0]
    off_object = np.array([0.0, 0.0, 30.0, 30.0]) if on_object[0] > 35 else np.r_[85, 45, 115, 75.0]
    assert iou_matrix(off_object[None], on_object[None])[0, 0] == 0
    accepted = reclassifier.accepts(item.image, np.stack([on_object, off_object]))
    assert accepted.tolist() == [True, False]

    detections = [
        Detection(1, 3.0, off_object, 1.0),  # above the band: kept although it is wrong
        Detection(1, 1.0, on_object, 1.0),  # in the band, accepted
        Detection(1, 0.5, off_object, 1.0),  # in the band, rejected
        Detection(2, 0.1, off_object, 1.0, low_confidence=True),  # class 2: no reclassifier
    ]
    cascade = Cascade({1: reclassifier})
    out = cascade.apply(item.image, detections, label_classes=[1, 2])
    assert [(d.label, d.score, d.stage, d.low_confidence) for d in out] == [
        (1, 3.0, "vote", False),
        (1, 1.0, "reclassified", True),
        (2, 0.1, "vote", True),  # untouched, its voting-stage flag too
    ]
    assert out[2] is detections[3]
    assert np.array_equal(out[0].box, detections[0].box) and out[0].scale == detections[0].scale
    # Multiview: labels 1..2 are views of class 1, label 3 is class 2.
    out = cascade.apply(item.image, [Detection(2, 0.5, off_object, 1.0)], label_classes=[1, 1, 2])
    assert out == []


def test_a_two_channel_image_is_described_channel_by_channel(square_reclassifier):
    """BA and depth as models.detection.images stacks them: the windows and features of
    each channel are those of that channel alone, concatenated in channel order."""
    reclassifier, items = square_reclassifier
    item = items[0]
    depth = np.random.default_rng(4).random(item.image.shape).astype(np.float32) * 5
    both = np.stack([item.image, depth], axis=-1)
    boxes = np.stack([item.boxes[0], [0.0, 0.0, 30.0, 30.0], [40.5, 20.25, 90.0, 50.0]])
    windows = window_stack(both, boxes, (32, 32))
    assert windows.shape == (3, 32, 32, 2)
    np.testing.assert_array_equal(windows[..., 0], window_stack(item.image, boxes, (32, 32)))
    np.testing.assert_array_equal(windows[..., 1], window_stack(depth, boxes, (32, 32)))
    for kind in ("hog_lbp", "hog_lbp_means"):
        features = window_features(windows, kind)
        expected = [window_features(windows[..., c].copy(), kind) for c in (0, 1)]
        np.testing.assert_array_equal(features, np.concatenate(expected, axis=1))
        assert features.shape[1] == feature_size((32, 32), kind, n_channels=2)
    # The training windows of a two-channel scan, from the same draws.
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    two_channel_items = [_Item(np.stack([i.image, depth], axis=-1), i.boxes) for i in items]
    windows, y = class_windows(two_channel_items, 1, (32, 32), 20, rng_a)
    expected_windows, expected_y = class_windows(items, 1, (32, 32), 20, rng_b)
    np.testing.assert_array_equal(windows[..., 0], expected_windows)
    np.testing.assert_array_equal(y, expected_y)
    depth_items = [_Item(depth, i.boxes) for i in items]
    depth_windows, _ = class_windows(depth_items, 1, (32, 32), 20, np.random.default_rng(5))
    np.testing.assert_array_equal(windows[..., 1], depth_windows)
    # A two-channel reclassifier judges by both channels' features.
    model = RUSSMOTEBoostClassifier(n_rounds=5, random_state=0).fit(window_features(windows), y)
    two_channel = replace(reclassifier, model=model, n_channels=2)
    expected = window_features(window_stack(both, boxes, (32, 32)), reclassifier.features)
    np.testing.assert_array_equal(two_channel.describe(both, boxes), expected)
    assert two_channel.accepts(both, boxes).tolist() == (model.predict(expected) == 1).tolist()
    # A one-channel reclassifier refuses a two-channel image, and the other way round.
    with pytest.raises(ValueError, match="describes 1-channel images; got an image of shape"):
        reclassifier.describe(both, boxes)
    two = replace(reclassifier, n_channels=2)
    with pytest.raises(ValueError, match="describes 2-channel images"):
        two.describe(item.image, boxes)
    arrays = Cascade({1: reclassifier}).to_arrays()
    with pytest.raises(ValueError, match="window of 2 channel"):
        Cascade.from_arrays(arrays, n_channels=2)


def test_training_boxes_of_the_voting_stage_are_labelled_by_the_papers_rule():
    truth = np.array([[0, 0, 40, 40], [100, 0, 104, 4]], dtype=float)  # the second is tiny
    detections = [
        Detection(1, 3.0, np.array([0, 0, 40, 40.0]), 1.0),  # true positive
        Detection(1, 2.0, np.array([2, 0, 42, 40.0]), 1.0),  # duplicate of the same object
        Detection(1, 1.5, np.array([10, 10, 50, 50.0]), 1.0),  # IoU 0.39: ambiguous
        Detection(1, 1.0, np.array([200, 0, 240, 40.0]), 1.0),  # clear false positive
        Detection(1, 0.5, np.array([100, 0, 105, 5.0]), 1.0),  # on the ignored tiny truth
        Detection(2, 0.5, np.array([200, 0, 240, 40.0]), 1.0),  # another class
    ]
    mine = np.array([d.label == 1 for d in detections])
    judged = _judged_detections(detections, mine, truth)
    assert judged.status.tolist() == [TP, FP, FP, FP, IGNORED]
    boxes, y = judged.examples(threshold=np.inf)
    # The true positive and the clear false one; duplicate, ambiguous and ignored left out.
    np.testing.assert_array_equal(boxes, [[0, 0, 40, 40], [200, 0, 240, 40]])
    assert y.tolist() == [1.0, 0.0]
    boxes, y = judged.examples(threshold=2.5)  # the true positive is above the band
    assert y.tolist() == [0.0]


def test_cascade_round_trips_through_arrays(square_reclassifier):
    reclassifier, items = square_reclassifier
    rng = np.random.default_rng(0)
    y = np.r_[np.ones(10, int), np.zeros(50, int)]
    X = rng.random((60, 636)) + y[:, None] * 0.3  # 636: hog_lbp_means of 28 x 56
    sofa_model = RUSSMOTEBoostClassifier(n_rounds=3, random_state=0).fit(X, y)
    other = Reclassifier((28, 56), sofa_model, np.inf, "hog_lbp_means")
    cascade = Cascade({1: reclassifier, 3: other})
    loaded = Cascade.from_arrays(cascade.to_arrays())
    assert sorted(loaded.reclassifiers) == [1, 3]
    assert loaded.reclassifiers[3].window == (28, 56)
    assert loaded.reclassifiers[3].precise_above == np.inf
    assert [r.features for r in loaded.reclassifiers.values()] == ["hog_lbp", "hog_lbp_means"]
    boxes = np.array([[0, 0, 40, 40], [20, 10, 70, 50]], dtype=float)
    windows = window_stack(items[1].image, boxes, (32, 32))
    np.testing.assert_array_equal(
        loaded.reclassifiers[1].model.decision_function(hog_lbp(windows)),
        reclassifier.model.decision_function(hog_lbp(windows)),
    )
    meta = cascade.metadata(CLASSES)
    arrays = cascade.to_arrays()
    with pytest.raises(ValueError, match="reclassifier 3: its model takes 636 features"):
        Cascade.from_arrays({**arrays, "3/window": np.array([28, 64])})
    with pytest.raises(ValueError, match="reclassifier 1: window must be"):
        Cascade.from_arrays({**arrays, "1/window": np.array([16, 32])})
    with pytest.raises(ValueError, match="reclassifier 1: unknown feature set 'sift'"):
        Cascade.from_arrays({**arrays, "1/features": np.array("sift")})
    with pytest.raises(ValueError, match="reclassifier 3: missing"):
        Cascade.from_arrays({k: v for k, v in arrays.items() if k != "3/precise_above"})
    rounds = sofa_model.n_rounds_
    assert meta["classes"]["desk"] == {
        "window": [28, 56],
        "features": "hog_lbp_means",
        "precise_above": None,
        "n_rounds": rounds,
    }


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dut3d")
    generate("dut3d", folder, seed=2, n_scenes=24, workers=1)
    dataset = load_dataset(folder, classes=CLASSES)
    return dataset[:-4], dataset[-4:]


@pytest.fixture(scope="module")
def two_stage(small_dataset):
    train, _ = small_dataset
    detector = fit_detector(
        train, CLASSES, n_fragments=300, n_rounds=30, n_thresholds=64, search="best_first", rng=0
    )
    detector.cascade = fit_cascade(detector, train, n_rounds=15, rng=0)
    return detector


def test_fit_cascade_trains_a_reclassifier_per_class(two_stage, small_dataset):
    train, _ = small_dataset
    cascade = two_stage.cascade
    present = sorted({int(c) for item in train for c in item.labels})
    assert sorted(cascade.reclassifiers) == present
    for c, reclassifier in cascade.reclassifiers.items():
        assert 1 <= reclassifier.model.n_rounds_ <= 15
        examples = cascade.config["examples"][CLASSES[c - 1]]
        objects = sum(int(np.sum(item.labels == c)) for item in train)
        # Every object and 20 background windows per scan, plus the voting stage's boxes.
        assert examples["positives"] >= objects
        assert examples["negatives"] >= 20 * len(train) - 5


def test_fit_cascade_on_given_voting_results_equals_its_own_pass(two_stage, small_dataset):
    """``voted=`` (the voting pass shared with calibration) changes nothing."""
    train, _ = small_dataset
    own = fit_cascade(two_stage, train, n_rounds=15, rng=0)
    given = fit_cascade(
        two_stage, train, n_rounds=15, rng=0, voted=two_stage.voting_detections(train)
    )
    own_arrays, given_arrays = own.to_arrays(), given.to_arrays()
    assert sorted(own_arrays) == sorted(given_arrays)
    for name, array in own_arrays.items():
        np.testing.assert_array_equal(given_arrays[name], array, err_msg=name)
    assert given.config == own.config
    with pytest.raises(ValueError, match="voting results for"):
        fit_cascade(two_stage, train, n_rounds=15, rng=0, voted=[[]])


def test_two_stage_detector_marks_stages_and_round_trips(two_stage, small_dataset, tmp_path):
    _, test = small_dataset
    item = test[0]
    votes = two_stage.detect(item.image, item.depth, reclassify=False)
    final = two_stage.detect(item.image, item.depth)
    assert all(d.stage == "vote" for d in votes)
    # The band holds boxes, and the reclassifiers keep some and reject others.
    assert 0 < len(final) < len(votes)
    assert any(d.stage == "reclassified" for d in final)
    # The cascade only removes boxes: the kept ones are voting boxes, unchanged.
    key = [(d.label, d.score, tuple(d.box)) for d in votes]
    assert [(d.label, d.score, tuple(d.box)) for d in final] == [
        k for k in key if k in {(d.label, d.score, tuple(d.box)) for d in final}
    ]
    bands = {c: r.precise_above for c, r in two_stage.cascade.reclassifiers.items()}
    for d in final:
        c = int(two_stage.label_classes[d.label - 1])
        assert (d.stage == "reclassified") == (c in bands and d.score < bands[c])
    items = two_stage.detections_json(final)
    assert {i["stage"] for i in items} == {d.stage for d in final}

    two_stage.save(tmp_path / "two.npz")
    loaded = Detector.load(tmp_path / "two.npz")
    assert sorted(loaded.cascade.reclassifiers) == sorted(two_stage.cascade.reclassifiers)
    again = loaded.detect(item.image, item.depth)
    assert [(d.label, d.score, d.stage) for d in again] == [
        (d.label, d.score, d.stage) for d in final
    ]
    loaded.save(tmp_path / "again.npz")
    assert (tmp_path / "again.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    assert loaded.metadata()["reclassification"] == two_stage.metadata()["reclassification"]


def test_a_detector_file_without_a_second_stage_loads_voting_only(
    two_stage, small_dataset, tmp_path
):
    """Files written before the second stage existed have no "reclassification" entry."""
    _, test = small_dataset
    voting = Detector(**{**vars(two_stage), "cascade": None})
    voting.save(tmp_path / "new.npz")
    arrays, meta = read_artifact(tmp_path / "new.npz")
    assert meta.pop("reclassification") is None
    arrays.pop("metadata", None)
    write_artifact(tmp_path / "old.npz", arrays, meta, version=meta["format_version"])
    loaded = Detector.load(tmp_path / "old.npz")
    assert loaded.cascade is None
    item = test[1]
    votes = two_stage.detect(item.image, item.depth, reclassify=False)
    assert [d.score for d in loaded.detect(item.image, item.depth)] == [d.score for d in votes]


def test_rank_rejected_last_hand_worked():
    box = np.array([0.0, 0.0, 20.0, 20.0])
    detections = [
        Detection(1, 4.0, box, 1.0, stage="vote"),
        Detection(1, 5.0, box, 1.0, True, "rejected"),
        Detection(2, 0.5, box, 1.0, True, "reclassified"),
        Detection(2, 0.0, box, 1.0, True, "rejected"),
        Detection(1, 2.0, box, 1.0, True, "rejected", vote_score=9.0),  # calibrated
    ]
    # Scores in [0, 6]: the rejected drop by 6 - 0 + 1, in their order, gaps kept.
    ranked = rank_rejected_last(detections, floor=0.0, ceiling=6.0)
    assert [(d.stage, d.score) for d in ranked] == [
        ("vote", 4.0),
        ("reclassified", 0.5),
        ("rejected", -2.0),
        ("rejected", -5.0),
        ("rejected", -7.0),
    ]
    assert [d.vote_score for d in ranked] == [None, None, 5.0, 9.0, 0.0]
    # Gaps survive far from 0 (a squash into [floor - 1, floor) would tie them).
    far = [Detection(1, -50.0 + s, box, 1.0, True, "rejected") for s in (90.0, 60.0, 30.0)]
    assert [d.score for d in rank_rejected_last(far, floor=-50.0, ceiling=40.0)] == [
        -51.0,
        -81.0,
        -111.0,
    ]
    with pytest.raises(ValueError, match="finite floor and ceiling"):
        rank_rejected_last(detections, floor=-np.inf, ceiling=6.0)


def test_kept_rejected_boxes_rank_below_every_kept_box(two_stage, small_dataset):
    """``keep_rejected``: the filtered list, then the boxes it removed in voting order,
    all below the threshold; on the held-out scans no class's AP is lower for it, since
    every added box ranks after every kept one."""
    _, test = small_dataset
    threshold = two_stage.settings.threshold
    per_scan = {False: [], True: []}
    for item in test:
        votes = two_stage.detect(item.image, item.depth, reclassify=False)
        final = two_stage.detect(item.image, item.depth)
        kept = two_stage.detect(item.image, item.depth, keep_rejected=True)
        n = len(final)
        assert [(d.label, d.score, d.stage) for d in kept[:n]] == [
            (d.label, d.score, d.stage) for d in final
        ]
        rejected = kept[n:]
        assert all(d.stage == "rejected" and d.low_confidence for d in rejected)
        assert all(d.score <= threshold - 1 for d in rejected)
        kept_keys = {(d.label, tuple(d.box)) for d in final}
        assert [(d.label, d.vote_score) for d in rejected] == [
            (d.label, d.score) for d in votes if (d.label, tuple(d.box)) not in kept_keys
        ]
        truth = truth_json(item, two_stage.classes)
        per_scan[False].append({"detections": two_stage.detections_json(final), "truth": truth})
        per_scan[True].append({"detections": two_stage.detections_json(kept), "truth": truth})
    assert any(d["stage"] == "rejected" for e in per_scan[True] for d in e["detections"])
    dropped, ranked = (evaluate_detections(per_scan[k], two_stage.classes) for k in per_scan)
    for name, entry in dropped["classes"].items():
        if entry["ap"] is not None:
            assert ranked["classes"][name]["ap"] >= entry["ap"] - 1e-12, name
    # Without the second stage there is nothing to keep; it needs a finite threshold.
    item = test[0]
    plain = two_stage.detect(item.image, item.depth, reclassify=False, keep_rejected=True)
    assert [(d.label, d.score) for d in plain] == [
        (d.label, d.score) for d in two_stage.detect(item.image, item.depth, reclassify=False)
    ]
    assert two_stage.run_settings(reclassify=False, keep_rejected=True)["keep_rejected"] is False
    assert two_stage.run_settings(keep_rejected=True)["keep_rejected"] is True
    with pytest.raises(ValueError, match="needs a finite threshold"):
        two_stage.detect(item.image, item.depth, keep_rejected=True, threshold=-np.inf)


def test_a_calibrated_detector_keeps_rejected_boxes_below_its_kept_ones(two_stage, small_dataset):
    """Calibrated log-odds, at the default threshold and far below it: the filtered list
    first, then the rejected boxes, each its calibrated log-odds less one constant."""
    train, test = small_dataset
    calibrated = Detector(
        **{**vars(two_stage), "calibration": calibrate_detector(two_stage, train)}
    )
    default = calibrated.settings.threshold
    for item, threshold in ((test[0], default), (test[1], default), (test[0], -50.0)):
        final = calibrated.detect(item.image, item.depth, threshold=threshold)
        kept = calibrated.detect(item.image, item.depth, threshold=threshold, keep_rejected=True)
        n = len(final)
        assert [(d.label, d.score, d.stage) for d in kept[:n]] == [
            (d.label, d.score, d.stage) for d in final
        ]
        rejected = kept[n:]
        assert rejected and {d.stage for d in rejected} == {"rejected"}
        assert max(d.score for d in rejected) <= min(d.score for d in final) - 1
        odds = calibrated.calibration.log_odds(
            [d.label for d in rejected],
            calibrated.level_indices(rejected),
            [d.vote_score for d in rejected],
        )
        drop = odds - np.array([d.score for d in rejected])
        np.testing.assert_allclose(drop, drop[0], rtol=0, atol=1e-9)
        assert drop[0] >= 1.0
