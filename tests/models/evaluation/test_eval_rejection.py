"""Paper 001's rejection and recognition ratios on a hand-worked example."""

import numpy as np
import pytest

from models.evaluation.rejection import rejection_curves


def test_hand_worked_ratios():
    # Five samples: right at 0.9, 0.6, 0.4; wrong at 0.7, 0.3.
    correct = np.array([True, True, True, False, False])
    confidence = np.array([0.9, 0.6, 0.4, 0.7, 0.3])
    curves = rejection_curves(correct, confidence, np.array([0.0, 0.5, 0.65, 0.8, 1.0]))
    # t = 0: all accepted, 3 of 5 right; t = 0.5: 0.9, 0.6, 0.7 accepted, 2 right (0.4
    # rejected of 3 right); t = 0.65: 0.9, 0.7; t = 0.8: 0.9 only; t = 1: none.
    assert curves["rejection_ratio"] == pytest.approx([0, 1 / 3, 2 / 3, 2 / 3, 1])
    assert curves["recognition_ratio"][:4] == pytest.approx([3 / 5, 2 / 3, 1 / 2, 1])
    assert curves["recognition_ratio"][4] is None
    assert curves["accepted"] == pytest.approx([1, 0.6, 0.4, 0.2, 0])


def test_no_good_classification_and_bad_shapes():
    curves = rejection_curves(np.array([False]), np.array([0.9]), np.array([0.5]))
    assert curves["rejection_ratio"] == [None] and curves["recognition_ratio"] == [0.0]
    with pytest.raises(ValueError, match="must be \\(n,\\)"):
        rejection_curves(np.ones(3, bool), np.ones(2))
