"""Paper 001's measures of a classifier that may reject (Fig. 4), over its threshold t
on the top class probability:

- rejection ratio = rejected good classifications / good classifications: of the
  samples whose top class is right, the share with probability <= t (1 at t = 1);
- recognition ratio = accepted good classifications / accepted classifications: the
  precision of the decisions taken (undefined, None, when nothing is accepted; the
  rejection ratio is None when no classification is good).
"""

from __future__ import annotations

import numpy as np

#: Fig. 4's thresholds: 0 to 1 in steps of 0.05.
DEFAULT_THRESHOLDS = np.round(np.linspace(0.0, 1.0, 21), 2)


def rejection_curves(
    correct: np.ndarray, confidence: np.ndarray, thresholds: np.ndarray = DEFAULT_THRESHOLDS
) -> dict[str, list]:
    """``correct`` (n,) bool: the top class is the true one; ``confidence`` (n,): the top
    probability. Returns ``{"threshold", "rejection_ratio", "recognition_ratio",
    "accepted"}`` lists over ``thresholds`` (``accepted``: share of all samples);
    recognition ratios with nothing accepted are None."""
    correct = np.asarray(correct, bool)
    confidence = np.asarray(confidence, np.float64)
    if correct.shape != confidence.shape or correct.ndim != 1:
        raise ValueError(f"correct {correct.shape} and confidence {confidence.shape} must be (n,)")
    rejection, recognition, accepted_share = [], [], []
    for threshold in thresholds:
        accepted = confidence > threshold
        good = correct.sum()
        rejection.append(float((correct & ~accepted).sum() / good) if good else None)
        recognition.append(
            float((correct & accepted).sum() / accepted.sum()) if accepted.any() else None
        )
        accepted_share.append(float(accepted.mean()) if len(correct) else None)
    return {
        "threshold": [float(t) for t in thresholds],
        "rejection_ratio": rejection,
        "recognition_ratio": recognition,
        "accepted": accepted_share,
    }
