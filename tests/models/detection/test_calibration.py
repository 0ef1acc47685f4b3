"""Per-(label, level) score calibration: the fit against known log-odds, the paper's verdict."""

from __future__ import annotations

import numpy as np
import pytest

from models.detection.calibration import ScoreCalibration, fit_score_calibration, judge
from models.detection.hough import Detection
from models.evaluation.detection_metrics import FP, IGNORED, TP


def test_fit_recovers_known_log_odds(rng):
    # Two labels, three levels; the truth is a logistic model of exactly the fitted form.
    slope = np.array([2.0, 0.7])
    intercept = np.array([[-1.0, 0.5, -2.0], [0.0, -1.5, 1.0]])
    n = 40000
    labels = rng.integers(1, 3, n)
    levels = rng.integers(0, 3, n)
    scores = rng.normal(0.0, 1.5, n)
    log_odds = slope[labels - 1] * scores + intercept[labels - 1, levels]
    status = np.where(rng.random(n) < 1 / (1 + np.exp(-log_odds)), TP, FP).astype(np.int8)
    # Ignored detections must not count: give them scores that would wreck the fit.
    ignored = np.arange(500)
    scores[ignored], status[ignored] = 50.0, IGNORED
    fitted = fit_score_calibration(labels, levels, scores, status, n_labels=2, n_levels=3)
    np.testing.assert_allclose(fitted.slope, slope, atol=0.08)
    np.testing.assert_allclose(fitted.intercept, intercept, atol=0.12)
    kept = status != IGNORED
    for k in (1, 2):
        mine = kept & (labels == k)
        assert fitted.examples[k - 1].tolist() == [
            int(np.sum(status[mine] == TP)),
            int(np.sum(status[mine] == FP)),
        ]


def test_scores_stay_raw_when_nothing_can_be_fitted():
    labels = np.array([1, 1, 1, 2, 2])
    levels = np.array([0, 1, 0, 0, 1])
    scores = np.array([0.5, 1.0, -0.2, 3.0, 2.0])
    status = np.array([FP, FP, FP, FP, IGNORED], dtype=np.int8)
    fitted = fit_score_calibration(labels, levels, scores, status, n_labels=3, n_levels=2)
    # No true detection anywhere: identity for every label.
    np.testing.assert_array_equal(fitted.slope, 1.0)
    np.testing.assert_array_equal(fitted.intercept, 0.0)
    assert fitted.examples.tolist() == [[0, 3], [0, 1], [0, 0]]
    np.testing.assert_array_equal(fitted.log_odds([1, 2], [0, 1], [0.5, 1.0]), [0.5, 1.0])
    empty = fit_score_calibration([], [], [], [], n_labels=2, n_levels=1)
    np.testing.assert_array_equal(empty.slope, 1.0)


def test_labels_that_cannot_be_fitted_alone_get_the_pooled_fit(rng):
    # Label 1 follows a known logistic model; label 2 has only false detections, label 3
    # none. Both get (nearly) label 1's fit: the pooled one, dominated by label 1.
    n = 30000
    levels = rng.integers(0, 2, n)
    scores = rng.normal(0.0, 1.5, n)
    log_odds = 1.5 * scores + np.array([-1.0, 1.0])[levels]
    status = np.where(rng.random(n) < 1 / (1 + np.exp(-log_odds)), TP, FP).astype(np.int8)
    labels = np.ones(n, dtype=np.int64)
    labels[:20], status[:20] = 2, FP
    fitted = fit_score_calibration(labels, levels, scores, status, n_labels=3, n_levels=2)
    np.testing.assert_allclose(fitted.slope, 1.5, atol=0.08)
    np.testing.assert_allclose(fitted.intercept, [[-1.0, 1.0]] * 3, atol=0.12)
    assert fitted.examples.tolist()[1:] == [[0, 20], [0, 0]]


def test_calibration_keeps_the_order_within_a_level():
    calibration = ScoreCalibration([1.5], [[0.0, -3.0]], [[1, 1]])
    scores = np.array([-1.0, 0.2, 0.3, 2.0])
    for level in (0, 1):
        values = calibration.log_odds([1] * 4, [level] * 4, scores)
        assert np.all(np.diff(values) > 0)
    # Across levels it is the intercepts that decide.
    assert calibration.log_odds([1], [0], [0.0])[0] > calibration.log_odds([1], [1], [1.0])[0]
    with pytest.raises(ValueError, match="positive"):
        ScoreCalibration([-1.0], [[0.0]], [[1, 1]])
    with pytest.raises(ValueError, match="intercept"):
        ScoreCalibration([1.0, 1.0], [[0.0]], [[1, 1], [1, 1]])


def _detection(label, score, box):
    return Detection(label, score, np.asarray(box, dtype=np.float64), 1.0)


def test_judge_follows_the_papers_rule_per_class():
    # Labels 1 and 2 are two views of class 1, label 3 is class 2 (a multiview detector).
    label_classes = [1, 1, 2]
    truth_boxes = np.array([[0, 0, 20, 20], [40, 0, 60, 20], [100, 100, 105, 130]])
    truth_labels = np.array([1, 2, 1])
    detections = [
        _detection(1, 2.0, [0, 0, 20, 20]),  # class 1 truth 0: TP
        _detection(2, 1.0, [1, 1, 21, 21]),  # the same truth, already taken: FP
        _detection(3, 3.0, [0, 0, 20, 20]),  # class 2 has no truth here: FP
        _detection(3, 0.5, [41, 0, 61, 20]),  # IoU 0.9 with class 2's truth: TP
        _detection(2, 0.1, [100, 100, 105, 130]),  # on a 5 px wide truth: ignored
        _detection(1, 0.2, [200, 200, 205, 205]),  # a detection under 10 x 10 px: ignored
    ]
    status = judge(detections, truth_boxes, truth_labels, label_classes)
    assert status.tolist() == [TP, FP, FP, TP, IGNORED, IGNORED]


def test_log_odds_range_is_reached_at_the_ends_of_the_voting_range():
    calibration = ScoreCalibration(
        slope=[1.0, 2.0], intercept=[[0.0, -1.0], [0.5, 3.0]], examples=[[1, 1], [1, 1]]
    )
    # At F = 1: 1 + 0, 1 - 1, 2 + 0.5, 2 + 3; the least is label 1 at level 1, 0.
    # At F = 4 (label 1) and 2 (label 2): 4, 3, 4.5, 7; the greatest is label 2 at level 1.
    assert calibration.log_odds_range(1.0, [4.0, 2.0]) == (0.0, 7.0)
    assert calibration.log_odds_range(-2.0, 3.0) == (-3.5, 9.0)  # -4 + 0.5; 6 + 3
    labels, levels = np.meshgrid([1, 2], [0, 1], indexing="ij")
    low, high = calibration.log_odds_range(1.0, 3.0)
    for score in (1.0, 1.5, 3.0):  # every score in the range maps inside it
        odds = calibration.log_odds(labels.ravel(), levels.ravel(), [score] * 4)
        assert low <= odds.min() and odds.max() <= high
