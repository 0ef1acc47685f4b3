"""Scores that mean the same at every pyramid level (our addition to paper 000).

A whole-scan detector ranks peaks from all its pyramid levels in one list, but the
voting score ``F(x, c)`` of a peak means different things at different levels: an
enlarged level sees blurred, up-sampled BA noise and fires more, a shrunken one sees few
pixels per object. Ranked raw, the false peaks of the noisiest level crowd out the true
ones of the others. Calibration turns each score into the log-odds that the peak is a
true positive (the paper's rule, IoU > 0.5), per label ``k`` and level ``s``:

    log_odds = slope[k] * F + intercept[k, s]

one slope per label and one intercept per (label, level), fitted by L2-regularised
logistic regression (scikit-learn's ``LogisticRegression``, ``C = 1``) on the
voting-stage detections of the training scans. Sharing the slope keeps the fit stable
on levels with few detections and keeps a label's order *within* a level. A label
that cannot be fitted on its own (its training detections all true, all false or none,
or a slope that is not positive) gets the fit of all labels' detections pooled, so that
every score is a log-odds and they rank together; only when that fails too do scores
stay raw (slope 1, intercepts 0). The fit uses the scans the detector was trained on,
so its probabilities are optimistic; what matters for ranking is how the levels
compare.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.linear_model import LogisticRegression

from models.evaluation.detection_metrics import IGNORED, TP, match_detections

#: Inverse L2 strength of the logistic fit (scikit-learn's default).
REGULARISATION_C = 1.0


@dataclass(eq=False)
class ScoreCalibration:
    """``slope`` float64 ``(L,)`` and ``intercept`` float64 ``(L, S)`` of the module
    docstring, for ``L`` model labels and ``S`` pyramid levels; ``examples`` int64
    ``(L, 2)`` the (true, false) training detections each label was fitted on."""

    slope: np.ndarray
    intercept: np.ndarray
    examples: np.ndarray

    def __post_init__(self) -> None:
        self.slope = np.asarray(self.slope, dtype=np.float64).reshape(-1)
        self.intercept = np.asarray(self.intercept, dtype=np.float64)
        self.examples = np.asarray(self.examples, dtype=np.int64).reshape(-1, 2)
        n_labels = len(self.slope)
        if self.intercept.ndim != 2 or len(self.intercept) != n_labels:
            raise ValueError(f"intercept must be ({n_labels}, levels), got {self.intercept.shape}")
        if len(self.examples) != n_labels:
            raise ValueError(f"examples must be ({n_labels}, 2), got {self.examples.shape}")
        if not np.all(self.slope > 0):
            raise ValueError("calibration slopes must be positive (they keep a level's order)")

    def log_odds(self, labels, levels, scores) -> np.ndarray:
        """float64 log-odds of detections with model ``labels`` (``1..L``), level indices
        ``levels`` (``0..S-1``) and voting ``scores``."""
        labels = np.asarray(labels, dtype=np.int64) - 1
        levels = np.asarray(levels, dtype=np.int64)
        return (
            self.slope[labels] * np.asarray(scores, dtype=np.float64)
            + self.intercept[labels, levels]
        )

    def log_odds_range(self, lowest: float, highest) -> tuple[float, float]:
        """The least and the greatest log-odds of a detection whose voting score lies in
        ``[lowest, highest[k]]`` (``highest``: a number or one per label ``(L,)``), over
        every label ``k`` and level: with positive slopes the interval's ends give them."""
        highest = np.broadcast_to(np.asarray(highest, dtype=np.float64), self.slope.shape)
        least = self.slope[:, None] * float(lowest) + self.intercept
        greatest = (self.slope * highest)[:, None] + self.intercept
        return float(least.min()), float(greatest.max())

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"slope": self.slope, "intercept": self.intercept, "examples": self.examples}

    @classmethod
    def from_arrays(cls, arrays) -> ScoreCalibration:
        return cls(arrays["slope"], arrays["intercept"], arrays["examples"])


def judge(
    detections, truth_boxes: np.ndarray, truth_labels: np.ndarray, label_classes, difficult=None
):
    """The paper's verdict on one scan's detections (``hough.Detection``, model labels):
    int8 status per detection, TP / FP / IGNORED, matched against the annotated boxes of
    its class (``truth_labels`` are classes ``1..C``; objects under 10 x 10 px and those
    flagged in the optional bool ``difficult`` are ignore regions, as the evaluation has
    them)."""
    label_classes = np.asarray(label_classes, dtype=np.int64)
    truth_boxes = np.asarray(truth_boxes, dtype=np.float64).reshape(-1, 4)
    truth_labels = np.asarray(truth_labels, dtype=np.int64).reshape(-1)
    classes = np.array([label_classes[d.label - 1] for d in detections], dtype=np.int64)
    status = np.full(len(detections), IGNORED, dtype=np.int8)
    for c in np.unique(classes):
        mine = np.flatnonzero(classes == c)
        boxes = np.array([detections[i].box for i in mine], dtype=np.float64).reshape(-1, 4)
        scores = np.array([detections[i].score for i in mine], dtype=np.float64)
        of_class = truth_labels == c
        flags = None if difficult is None else np.asarray(difficult, dtype=bool)[of_class]
        status[mine] = match_detections(boxes, scores, truth_boxes[of_class], flags).status
    return status


def fit_score_calibration(
    labels: np.ndarray,
    levels: np.ndarray,
    scores: np.ndarray,
    status: np.ndarray,
    n_labels: int,
    n_levels: int,
) -> ScoreCalibration:
    """The calibration of the module docstring from training detections: model
    ``labels`` ``1..n_labels``, level indices, voting ``scores`` and :func:`judge`
    ``status`` (IGNORED ones are left out), all ``(n,)``."""
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    levels = np.asarray(levels, dtype=np.int64).reshape(-1)
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    status = np.asarray(status).reshape(-1)
    if not (len(labels) == len(levels) == len(scores) == len(status)):
        raise ValueError("labels, levels, scores and status differ in length")
    counted = status != IGNORED
    # Every label's detections together: the fallback for labels that cannot be fitted
    # alone, so that all scores stay in one unit (log-odds) and rank together.
    pooled = _logistic(scores[counted], levels[counted], status[counted] == TP, n_levels)
    slope = np.ones(n_labels)
    intercept = np.zeros((n_labels, n_levels))
    if pooled is not None:
        slope[:], intercept[:] = pooled
    examples = np.zeros((n_labels, 2), dtype=np.int64)
    for k in range(n_labels):
        mine = counted & (labels == k + 1)
        y = status[mine] == TP
        examples[k] = y.sum(), (~y).sum()
        fitted = _logistic(scores[mine], levels[mine], y, n_levels)
        if fitted is not None:
            slope[k], intercept[k] = fitted
    return ScoreCalibration(slope, intercept, examples)


def _logistic(scores, levels, is_true, n_levels) -> tuple[float, np.ndarray] | None:
    """(slope, intercept per level) of the L2-regularised logistic fit of ``is_true`` on
    the score and one indicator per level; None without both kinds of example or when
    the slope is not positive."""
    if is_true.all() or not is_true.any():
        return None
    X = np.zeros((len(scores), 1 + n_levels))
    X[:, 0] = scores
    X[np.arange(len(X)), 1 + levels] = 1.0
    fit = LogisticRegression(C=REGULARISATION_C, max_iter=1000).fit(X, is_true)
    if not fit.coef_[0, 0] > 0:
        return None
    return float(fit.coef_[0, 0]), fit.coef_[0, 1:] + fit.intercept_[0]


def calibrate_detector(
    detector, images: Sequence, voted: Sequence | None = None
) -> ScoreCalibration:
    """The :class:`ScoreCalibration` (:func:`fit_score_calibration`) of the voting stage of
    ``detector`` (its cascade and calibration ignored) over its training ``images``
    (``LabelledImage`` with depth), at its own pyramid levels and peak threshold;
    ``voted`` the voting detections per image when already computed
    (``detector.voting_detections(images)``)."""
    if voted is None:
        voted = detector.voting_detections(images)
    labels, levels, scores, status = [], [], [], []
    for item, found in zip(images, voted, strict=True):
        labels.extend(d.label for d in found)
        levels.extend(detector.level_indices(found))
        scores.extend(d.score for d in found)
        status.append(judge(found, item.boxes, item.labels, detector.label_classes, item.difficult))
    return fit_score_calibration(
        np.array(labels, dtype=np.int64),
        np.array(levels, dtype=np.int64),
        np.array(scores, dtype=np.float64),
        np.concatenate(status) if status else np.zeros(0, dtype=np.int8),
        len(detector.label_classes),
        len(detector.scales),
    )
