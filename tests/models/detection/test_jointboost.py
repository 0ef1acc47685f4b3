"""JointBoost (Sec. III-B, Eqs. 2-5) against an independent brute-force refit."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.metrics import roc_auc_score

from models.detection.jointboost import (
    SEARCHES,
    JointBoostClassifier,
    _bin_indices,
    _RoundStats,
    _search,
    _SplitSums,
    threshold_grid,
)


def _problem(rng, n=80, n_features=4, n_classes=3, signal=0.8):
    Y = rng.integers(0, n_classes + 1, n)
    X = rng.normal(size=(n, n_features))
    X[:, : min(2, n_features)] += signal * Y[:, None]
    return X, Y


def _signs(Y, n_classes):
    return np.where(Y[:, None] == np.arange(1, n_classes + 1)[None, :], 1.0, -1.0)


def _lstsq_stump(gt, y, w, subset):
    """a, b of the shared stump of ``subset`` by weighted least squares on the stacked
    (example, class) rows, and k (C,) per class, both with np.linalg.lstsq."""
    rows = [(i, c) for c in subset for i in range(len(gt))]
    design = np.array([[gt[i], not gt[i]] for i, _ in rows], dtype=float)
    target = np.array([y[i, c] for i, c in rows])
    sw = np.sqrt(np.array([w[i, c] for i, c in rows]))
    keep = design.any(axis=0)
    coef = np.zeros(2)
    coef[keep] = np.linalg.lstsq(design[:, keep] * sw[:, None], target * sw, rcond=None)[0]
    k = np.array(
        [
            np.linalg.lstsq(np.sqrt(w[:, c])[:, None], y[:, c] * np.sqrt(w[:, c]), rcond=None)[0][0]
            for c in range(y.shape[1])
        ]
    )
    return coef[0], coef[1], k


def _stump_values(gt, a, b, subset, k):
    out = np.tile(k, (len(gt), 1))
    for c in subset:
        out[:, c] = np.where(gt, a, b)
    return out


def _brute_force_round(X, y, w, grid):
    """Every subset, feature and threshold: explicit J of Eq. (2) from a direct fit."""
    n_classes = y.shape[1]
    best = None
    for size in range(1, n_classes + 1):
        for subset in combinations(range(n_classes), size):
            for f in range(X.shape[1]):
                for t in range(grid.shape[1]):
                    gt = X[:, f] > grid[f, t]
                    a, b, k = _closed_form(gt, y, w, subset)
                    h = _stump_values(gt, a, b, subset, k)
                    err = float(np.sum(w * (y - h) ** 2))
                    if best is None or err < best[0] - 1e-12:
                        best = (err, subset, f, t, a, b, k)
    return best


def _closed_form(gt, y, w, subset):
    cols = list(subset)
    wy = (w * y)[:, cols]
    ws = w[:, cols]
    up, down = ws[gt].sum(), ws[~gt].sum()
    a = wy[gt].sum() / up if up > 0 else 0.0
    b = wy[~gt].sum() / down if down > 0 else 0.0
    return a, b, (w * y).sum(axis=0) / w.sum(axis=0)


@pytest.mark.parametrize("nu", [1.0, 0.3])
def test_exhaustive_equals_brute_force_refit(rng, nu):
    X, Y = _problem(rng, n=50, n_features=3, n_classes=3)
    n_thr, n_rounds = 9, 4
    model = JointBoostClassifier(n_rounds=n_rounds, n_thresholds=n_thr, learning_rate=nu)
    model.fit(X, Y)
    grid = threshold_grid(X, n_thr)
    y = _signs(Y, 3)
    w = np.ones_like(y)
    for r in range(n_rounds):
        err, subset, f, t, a, b, k = _brute_force_round(X, y, w, grid)
        assert model.errors_[r] == pytest.approx(err, rel=1e-10)
        assert model.features_[r] == f
        np.testing.assert_array_equal(np.flatnonzero(model.subsets_[r]), subset)
        np.testing.assert_array_equal(X[:, f] > model.thresholds_[r], X[:, f] > grid[f, t])
        # Shrinkage scales the stump that is added (and the weight update), not the fit.
        a, b, k = nu * a, nu * b, nu * k
        assert model.a_[r] == pytest.approx(a, rel=1e-10)
        assert model.b_[r] == pytest.approx(b, rel=1e-10)
        np.testing.assert_allclose(model.k_[r], k, rtol=1e-10)
        w = w * np.exp(-y * _stump_values(X[:, f] > grid[f, t], a, b, subset, k))
    np.testing.assert_allclose(model.weights_, w, rtol=1e-10)


def test_stump_is_the_weighted_least_squares_solution(rng):
    X, Y = _problem(rng, n=40, n_features=2, n_classes=3)
    model = JointBoostClassifier(n_rounds=3, n_thresholds=12).fit(X, Y)
    y = _signs(Y, 3)
    w = np.ones_like(y)
    for r in range(3):
        subset = np.flatnonzero(model.subsets_[r]).tolist()
        gt = X[:, model.features_[r]] > model.thresholds_[r]
        a, b, k = _lstsq_stump(gt, y, w, subset)
        assert model.a_[r] == pytest.approx(a, abs=1e-10)
        assert model.b_[r] == pytest.approx(b, abs=1e-10)
        np.testing.assert_allclose(model.k_[r], k, atol=1e-10)
        w = w * np.exp(-y * _stump_values(gt, a, b, subset, k))


def test_searches_order_and_subset_sizes(rng):
    n_classes = 5
    X, Y = _problem(rng, n=300, n_features=6, n_classes=n_classes, signal=0.4)
    grid = threshold_grid(X, 20)
    sums = _SplitSums(_bin_indices(X, grid), 20, 2 * n_classes)
    y = _signs(Y, n_classes)
    for _ in range(8):
        w = rng.exponential(size=y.shape)
        stats = _RoundStats(sums, w, y)
        picked = {s: _search(stats, n_classes, s) for s in SEARCHES}
        single = picked["none"][2]
        assert len(picked["none"][0]) == 1
        assert len(picked["pair_best_first"][0]) <= 2
        for method in ("best_first", "naive_best_first", "pair_best_first"):
            assert picked[method][2] <= single + 1e-9
            assert picked["exhaustive"][2] <= picked[method][2] + 1e-9


@pytest.mark.parametrize("search", SEARCHES)
def test_fit_subset_sizes_per_search(rng, search):
    X, Y = _problem(rng, n=200, n_features=5, n_classes=4)
    model = JointBoostClassifier(n_rounds=6, n_thresholds=16, search=search).fit(X, Y)
    sizes = model.subsets_.sum(axis=1)
    assert sizes.min() >= 1
    if search == "none":
        assert np.all(sizes == 1)
    if search == "pair_best_first":
        assert np.all(sizes <= 2)
    assert np.all(np.diff(model.errors_) < np.inf)


def test_one_round_weight_update_matches_eq5_by_hand():
    X = np.array([[0.0], [1.0], [2.0], [3.0]])
    Y = np.array([0, 1, 1, 2])
    model = JointBoostClassifier(n_rounds=1, n_thresholds=4).fit(X, Y)
    y = np.array([[-1, -1], [1, -1], [1, -1], [-1, 1.0]])
    gt = X[:, model.features_[0]] > model.thresholds_[0]
    h = np.where(
        model.subsets_[0][None, :],
        np.where(gt, model.a_[0], model.b_[0])[:, None],
        model.k_[0][None, :],
    )
    np.testing.assert_allclose(model.weights_, np.exp(-y * h), rtol=1e-12)
    # The best stump separates class 1 {1, 2} from the rest at threshold 0 (or 1 for
    # class 2 at 2): either way J is the exact Eq. (2) value.
    assert model.errors_[0] == pytest.approx(float(np.sum((y - h) ** 2)), rel=1e-12)


def test_decision_is_sum_of_staged_contributions(rng):
    X, Y = _problem(rng, n=150, n_features=5, n_classes=3)
    Xt, _ = _problem(rng, n=40, n_features=5, n_classes=3)
    model = JointBoostClassifier(n_rounds=12, n_thresholds=30, search="best_first").fit(X, Y)
    staged = list(model.staged_decision_function(Xt))
    assert len(staged) == 12
    total = np.zeros((len(Xt), 3))
    for r, F in enumerate(staged):
        gt = Xt[:, model.features_[r]] > model.thresholds_[r]
        sub = np.flatnonzero(model.subsets_[r]).tolist()
        total += _stump_values(gt, model.a_[r], model.b_[r], sub, model.k_[r])
        np.testing.assert_allclose(F, total, atol=1e-12)
    np.testing.assert_allclose(model.decision_function(Xt), total, atol=1e-12)
    chosen = model.selected_features_
    np.testing.assert_allclose(model.decision_function_selected(Xt[:, chosen]), total, atol=1e-12)
    assert [f for f, _ in model.shared_features_] == model.features_.tolist()
    assert all(set(c) <= {1, 2, 3} for _, c in model.shared_features_)
    assert len(set(chosen.tolist())) == len(chosen)


def test_predict_is_argmax_or_background(rng):
    X, Y = _problem(rng, n=150, n_features=5, n_classes=3)
    model = JointBoostClassifier(n_rounds=10, n_thresholds=30).fit(X, Y)
    F = model.decision_function(X)
    expected = np.where(np.all(F < 0, axis=1), 0, np.argmax(F, axis=1) + 1)
    np.testing.assert_array_equal(model.predict(X), expected)
    np.testing.assert_array_equal(model.classes_, [0, 1, 2, 3])


def test_arrays_round_trip_through_npz(rng, tmp_path):
    X, Y = _problem(rng, n=150, n_features=5, n_classes=3)
    model = JointBoostClassifier(n_rounds=10, n_thresholds=30, search="pair_best_first")
    model.fit(X, Y)
    np.savez(tmp_path / "m.npz", **model.to_arrays())
    with np.load(tmp_path / "m.npz", allow_pickle=False) as data:
        loaded = JointBoostClassifier.from_arrays(data)
    np.testing.assert_array_equal(loaded.decision_function(X), model.decision_function(X))
    assert loaded.get_params()["search"] == "pair_best_first"


def test_separable_toy_problem_reaches_high_auc(rng):
    n = 600
    X = rng.uniform(size=(n, 2))
    Y = np.zeros(n, dtype=int)
    Y[(X[:, 0] > 0.6) & (X[:, 1] > 0.6)] = 1
    Y[(X[:, 0] < 0.3) & (X[:, 1] < 0.4)] = 2
    model = JointBoostClassifier(n_rounds=20, n_thresholds=50, random_state=0).fit(X, Y)
    F = model.decision_function(X)
    for c in (1, 2):
        assert roc_auc_score(Y == c, F[:, c - 1]) > 0.99


def test_constant_feature_and_empty_sides(rng):
    X, Y = _problem(rng, n=60, n_features=3, n_classes=2)
    X[:, 2] = 5.0  # no example is ever above its thresholds
    model = JointBoostClassifier(n_rounds=5, n_thresholds=8).fit(X, Y)
    assert np.all(np.isfinite(model.decision_function(X)))
    assert np.all(np.isfinite(model.errors_))


def test_parameter_checks_and_sklearn_clone(rng):
    X, Y = _problem(rng, n=40, n_features=2, n_classes=2)
    with pytest.raises(ValueError, match="search must be one of"):
        JointBoostClassifier(search="greedy").fit(X, Y)
    Y9 = np.arange(40) % 10
    with pytest.raises(ValueError, match="exhaustive search over 9 classes"):
        JointBoostClassifier(n_rounds=1).fit(X, Y9)
    JointBoostClassifier(n_rounds=1, n_thresholds=4, search="best_first").fit(X, Y9)
    for nu in (0.0, 1.5):
        with pytest.raises(ValueError, match="learning_rate"):
            JointBoostClassifier(learning_rate=nu).fit(X, Y)
    # An archive from before the learning rate existed reads as nu = 1.
    shrunk = JointBoostClassifier(n_rounds=2, n_thresholds=4, learning_rate=0.5).fit(X, Y)
    arrays = shrunk.to_arrays()
    assert JointBoostClassifier.from_arrays(arrays).learning_rate == 0.5
    del arrays["learning_rate"]
    old = JointBoostClassifier.from_arrays(arrays)
    assert old.learning_rate == 1.0
    np.testing.assert_array_equal(old.decision_function(X), shrunk.decision_function(X))
    with pytest.raises(ValueError, match="no object class"):
        JointBoostClassifier().fit(X, np.zeros(40, dtype=int))
    with pytest.raises(ValueError, match="0..C"):
        JointBoostClassifier().fit(X, -np.ones(40, dtype=int))
    model = JointBoostClassifier(n_rounds=3, n_thresholds=5).fit(X, Y)
    with pytest.raises(ValueError, match="features"):
        model.decision_function(X[:, :1])
    assert clone(model).get_params() == model.get_params()
    assert not hasattr(clone(model), "features_")


def test_max_decision_is_the_highest_score_any_input_gets(rng):
    """Brute force: with every round on a feature of its own (a fitted model's stumps,
    moved to features 0..R-1), each feature just above or below its threshold covers
    every combination of stump outcomes."""
    X, Y = _problem(rng, n=200, n_features=6, n_classes=3)
    fitted = JointBoostClassifier(n_rounds=6, n_thresholds=30, search="exhaustive").fit(X, Y)
    assert np.all(fitted.decision_function(X) <= fitted.max_decision_ + 1e-12)
    arrays = fitted.to_arrays()
    arrays["features"] = np.arange(6)
    model = JointBoostClassifier.from_arrays(arrays)
    corners = np.zeros((2**6, 6))
    for i in range(len(corners)):
        for r in range(6):
            corners[i, r] = model.thresholds_[r] + (1.0 if (i >> r) & 1 else -1.0)
    np.testing.assert_allclose(model.max_decision_, model.decision_function(corners).max(axis=0))


def test_averaged_models_score_the_mean_on_their_features_end_to_end(rng):
    """An ensemble of two models fitted on different feature sets (and a third with
    shrinkage): on the features laid side by side it scores the mean of their scores,
    and its highest score is the mean of theirs."""
    X1, Y = _problem(rng, n=150, n_features=5, n_classes=3)
    X2 = X1[:, ::-1] + rng.normal(scale=0.3, size=X1.shape)
    X3 = rng.normal(size=(150, 2)) + 0.5 * Y[:, None]
    models = [
        JointBoostClassifier(n_rounds=8, n_thresholds=20, search="exhaustive").fit(X1, Y),
        JointBoostClassifier(n_rounds=5, n_thresholds=20, search="none").fit(X2, Y),
        JointBoostClassifier(n_rounds=6, n_thresholds=20, learning_rate=0.5).fit(X3, Y),
    ]
    ensemble = JointBoostClassifier.averaged(models)
    Xt = np.hstack([X1, X2, X3])
    mean = np.mean(
        [m.decision_function(X) for m, X in zip(models, (X1, X2, X3), strict=True)], axis=0
    )
    np.testing.assert_allclose(ensemble.decision_function(Xt), mean, atol=1e-12)
    np.testing.assert_allclose(
        ensemble.max_decision_, np.mean([m.max_decision_ for m in models], axis=0), atol=1e-12
    )
    assert ensemble.n_features_in_ == 12 and len(ensemble.features_) == ensemble.n_rounds == 19
    assert JointBoostClassifier.averaged(models[:1]).decision_function(X1) == pytest.approx(
        models[0].decision_function(X1)
    )
    two_labels = JointBoostClassifier(n_rounds=2, n_thresholds=10).fit(X1, np.minimum(Y, 2))
    with pytest.raises(ValueError, match="label counts"):
        JointBoostClassifier.averaged([models[0], two_labels])
    with pytest.raises(ValueError, match="at least one"):
        JointBoostClassifier.averaged([])
