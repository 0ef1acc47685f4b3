"""Repeated stratified holdout, ROC, AUC (vs scikit-learn) and mean ROC."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score
from sklearn.metrics import roc_curve as sk_roc_curve

from models.evaluation.classification_metrics import (
    auc,
    interpolate_roc,
    mean_roc,
    roc_curve,
    stratified_holdout,
)


def _scored(rng, n_pos=70, n_neg=300, decimals=None):
    y = np.r_[np.ones(n_pos, int), np.zeros(n_neg, int)]
    s = rng.normal(size=y.size) + 1.2 * y
    if decimals is not None:
        s = np.round(s, decimals)  # ties
    perm = rng.permutation(y.size)
    return y[perm], s[perm]


@pytest.mark.parametrize("decimals", [None, 1, 0])
def test_auc_and_roc_match_sklearn(rng, decimals):
    y, s = _scored(rng, decimals=decimals)
    assert auc(y, s) == pytest.approx(roc_auc_score(y, s), abs=1e-12)
    fpr, tpr, thr = roc_curve(y, s)
    sk_fpr, sk_tpr, sk_thr = sk_roc_curve(y, s, drop_intermediate=False)
    np.testing.assert_allclose(fpr, sk_fpr)
    np.testing.assert_allclose(tpr, sk_tpr)
    np.testing.assert_allclose(thr[1:], sk_thr[1:])


def test_auc_hand_values_and_pos_label():
    assert auc([0, 0, 1, 1], [0.1, 0.2, 0.8, 0.9]) == 1.0
    assert auc([0, 0, 1, 1], [0.9, 0.8, 0.2, 0.1]) == 0.0
    assert auc([0, 1], [0.5, 0.5]) == 0.5  # a tie counts one half
    assert auc(["bg", "chair", "chair"], [0.2, 0.1, 0.9], pos_label="chair") == 0.5
    with pytest.raises(ValueError):
        auc([1, 1], [0.1, 0.2])
    with pytest.raises(ValueError):
        auc([0, 2], [0.1, 0.2])


def test_stratified_holdout_keeps_proportions_and_is_seeded():
    y = np.r_[np.ones(70, int), np.zeros(2100, int)]  # the paper's 70 + 2100 per class
    splits = list(stratified_holdout(y, 0.3, 10, random_state=7))
    assert len(splits) == 10
    for train, test in splits:
        assert np.intersect1d(train, test).size == 0
        np.testing.assert_array_equal(np.sort(np.r_[train, test]), np.arange(y.size))
        assert (y[train] == 1).sum() == 21 and (y[train] == 0).sum() == 630
        assert (y[test] == 1).sum() == 49 and (y[test] == 0).sum() == 1470
    again = list(stratified_holdout(y, 0.3, 10, random_state=7))
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(splits, again, strict=True))
    other = list(stratified_holdout(y, 0.3, 10, random_state=8))
    assert not all(np.array_equal(a[0], b[0]) for a, b in zip(splits, other, strict=True))
    assert len({tuple(tr[:20]) for tr, _ in splits}) == 10  # repeats differ
    with pytest.raises(ValueError):
        next(stratified_holdout(y, 1.5))


def test_stratified_holdout_multiclass_and_generator_seed():
    y = np.repeat(["chair", "desk", "sofa"], [40, 20, 100])
    for train, _ in stratified_holdout(y, 0.25, 3, random_state=np.random.default_rng(1)):
        labels, counts = np.unique(y[train], return_counts=True)
        assert dict(zip(labels.tolist(), counts.tolist(), strict=True)) == {
            "chair": 10,
            "desk": 5,
            "sofa": 25,
        }


def test_interpolate_roc_takes_upper_value_at_vertical_steps():
    fpr = np.array([0.0, 0.0, 0.5, 0.5, 1.0])
    tpr = np.array([0.0, 0.4, 0.6, 0.9, 1.0])
    np.testing.assert_allclose(
        interpolate_roc(fpr, tpr, [0.0, 0.25, 0.5, 0.75, 1.0]), [0.4, 0.5, 0.9, 0.95, 1.0]
    )


def test_mean_roc_of_identical_repeats_is_the_single_roc(rng):
    y, s = _scored(rng, n_pos=30, n_neg=50)
    fpr, tpr, _ = roc_curve(y, s)
    grid = np.linspace(0, 1, 2001)
    m = mean_roc([y] * 10, [s] * 10, grid)
    np.testing.assert_allclose(m.tpr, interpolate_roc(fpr, tpr, grid))
    np.testing.assert_allclose(m.tpr_std, 0.0, atol=1e-12)
    assert m.auc_mean == pytest.approx(auc(y, s))
    assert m.auc_std == pytest.approx(0.0, abs=1e-12)
    assert m.auc == pytest.approx(auc(y, s), abs=2e-3)  # grid approximation only
    assert m.n_repeats == 10


def test_mean_roc_averages_repeats():
    # repeat 1 perfect (AUC 1), repeat 2 inverted (AUC 0)
    m = mean_roc([[0, 1], [0, 1]], [[0.0, 1.0], [1.0, 0.0]], grid=[0.0, 0.5, 1.0])
    np.testing.assert_allclose(m.tpr, [0.5, 0.5, 1.0])
    assert m.auc_mean == pytest.approx(0.5)
    with pytest.raises(ValueError):
        mean_roc([], [])


def test_mean_roc_with_holdout_end_to_end(rng):
    y, s = _scored(rng, n_pos=70, n_neg=700)
    tests = [test for _, test in stratified_holdout(y, 0.3, 10, random_state=3)]
    m = mean_roc([y[t] for t in tests], [s[t] for t in tests])
    assert 0.7 < m.auc < 0.95
    assert abs(m.auc - m.auc_mean) < 0.01
    assert np.all(np.diff(m.tpr) >= -1e-12)
