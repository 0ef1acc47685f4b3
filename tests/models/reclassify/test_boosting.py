"""RUS-SMOTEboost (Algorithm 1), RUSBoost and SMOTEBoost in one framework."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator, clone
from sklearn.datasets import load_breast_cancer
from sklearn.metrics import roc_auc_score
from sklearn.model_selection import train_test_split

from models.reclassify import boosting
from models.reclassify.boosting import (
    RUSSMOTEBoostClassifier,
    linear_votes,
    resample,
    smote,
    smote_neighbours,
    tree_votes,
)


def _imbalanced(rng, n_pos=30, n_neg=300, d=4, shift=1.2):
    X = np.concatenate([rng.normal(shift, 1.0, (n_pos, d)), rng.normal(0.0, 1.0, (n_neg, d))])
    y = np.concatenate([np.ones(n_pos, int), np.zeros(n_neg, int)])
    return X, y


@pytest.mark.parametrize("share", [0.75, 0.8, 0.9])
def test_each_round_samples_the_requested_shares(rng, share):
    X, y = _imbalanced(rng)
    signs = np.where(y == 1, 1.0, -1.0)
    w = rng.random(len(y))
    w /= w.sum()
    n_neg = round(30 * share / (1 - share))  # 90, 120, 270 negatives for 30 positives
    X_r, y_r, _ = resample(X, signs, w, "rus", share, 5, rng)
    assert np.sum(y_r < 0) == n_neg and np.sum(y_r > 0) == 30
    assert np.sum(y_r < 0) / len(y_r) == pytest.approx(share)
    # RUS-SMOTEboost then SMOTEs the positives up to the kept negatives (Algorithm 1).
    X_r, y_r, _ = resample(X, signs, w, "rus_smote", share, 5, rng)
    assert np.sum(y_r < 0) == n_neg and np.sum(y_r > 0) == n_neg
    # The kept negatives are original negatives, each at most once.
    negatives = X_r[y_r < 0]
    assert len(np.unique(negatives, axis=0)) == n_neg
    assert all((X[y == 0] == row).all(axis=1).any() for row in negatives)
    # SMOTEBoost keeps every negative and adds positives up to the 1 - M share.
    X_r, y_r, _ = resample(X, signs, w, "smote", share, 5, rng)
    assert np.sum(y_r < 0) == 300
    assert np.sum(y_r > 0) == max(30, round(300 / (share / (1 - share))))


def test_undersampling_follows_the_weights(rng):
    X, y = _imbalanced(rng, n_pos=10, n_neg=100)
    signs = np.where(y == 1, 1.0, -1.0)
    w = np.full(len(y), 1e-9)
    heavy = np.flatnonzero(y == 0)[:30]
    w[heavy] = 1.0
    X_r, y_r, _ = resample(X, signs, w / w.sum(), "rus", 0.75, 5, rng)
    # 30 negatives kept, and with all the weight on 30 of them, those are the ones.
    kept = X_r[y_r < 0]
    assert len(kept) == 30
    assert {tuple(r) for r in kept} == {tuple(r) for r in X[heavy]}


def test_smote_points_lie_between_minority_neighbours(rng):
    minority = rng.normal(size=(12, 3))
    k = 4
    points = smote(minority, 200, k, rng)
    distances = np.linalg.norm(minority[:, None] - minority[None], axis=-1)
    neighbours = np.argsort(distances, axis=1)[:, 1 : k + 1]
    for p in points:
        found = False
        for i in range(len(minority)):
            for j in neighbours[i]:
                d = minority[j] - minority[i]
                t = float(np.dot(p - minority[i], d) / np.dot(d, d))
                if -1e-9 <= t <= 1 + 1e-9 and np.allclose(minority[i] + t * d, p, atol=1e-9):
                    found = True
        assert found


def test_weights_beta_and_alpha_follow_algorithm_1(rng):
    """Replay the bookkeeping from the fitted rounds' own predictions."""
    X, y = _imbalanced(rng, shift=0.8)
    model = RUSSMOTEBoostClassifier(
        n_rounds=5, majority_share=0.8, random_state=3, chance_rounds="stop"
    )
    model.fit(X, y)
    assert model.n_rounds_ >= 2
    signs = np.where(y == 1, 1.0, -1.0)
    w = np.full(len(y), 1 / len(y))
    for m in range(model.n_rounds_):
        correct = model.estimators_[m].predict(X) == signs
        eps = w[~correct].sum()
        assert model.errors_[m] == pytest.approx(eps)
        beta = eps / (1 - eps)
        assert model.alphas_[m] == pytest.approx(0.5 * np.log(1 / beta))
        w = np.where(correct, w * beta, w)
        w /= w.sum()
    # The decision is the alpha-weighted vote of the rounds.
    votes = sum(a * e.predict(X) for a, e in zip(model.alphas_, model.estimators_, strict=True))
    np.testing.assert_allclose(model.decision_function(X), votes)


class _Thresholds(BaseEstimator):
    """A base learner whose m-th fit, whatever its data, votes +1 where x >= THRESHOLDS[m]
    (a linear model: coef 1, intercept 0.5 - t, so that the booster's fast path applies)."""

    THRESHOLDS: list[float] = []

    def fit(self, X, y, sample_weight=None):
        t = type(self).THRESHOLDS.pop(0)
        self.classes_ = np.array([-1.0, 1.0])
        self.coef_, self.intercept_ = np.array([[1.0]]), np.array([0.5 - t])
        return self

    def predict(self, X):
        return np.where(X @ self.coef_.T + self.intercept_ > 0, 1.0, -1.0)[:, 0]


def test_algorithm_1_bookkeeping_hand_worked(monkeypatch):
    """x = 0..4, y = -,-,-,+,+; round 1 votes + for x >= 2 (wrong on x = 2), round 2 for
    x >= 4 (wrong on x = 3), round 3 for everything (wrong on the three negatives).
    By hand: eps1 = 1/5, beta1 = 1/4, alpha1 = ln(4) / 2; weights (1, 1, 4, 1, 1) / 8;
    eps2 = 1/8, beta2 = 1/7, alpha2 = ln(7) / 2; weights (1, 1, 4, 7, 1) / 14;
    eps3 = 6/14 = 3/7, beta3 = 3/4, alpha3 = ln(4/3) / 2."""
    _Thresholds.THRESHOLDS = [2.0, 4.0, 0.0]
    monkeypatch.setattr(boosting, "base_learner", lambda name, random_state=None: _Thresholds())
    X = np.arange(5.0)[:, None]
    y = np.array([0, 0, 0, 1, 1])
    model = RUSSMOTEBoostClassifier(n_rounds=3, random_state=0, chance_rounds="stop").fit(X, y)
    np.testing.assert_allclose(model.errors_, [1 / 5, 1 / 8, 3 / 7])
    np.testing.assert_allclose(model.alphas_, 0.5 * np.log([4.0, 7.0, 4.0 / 3.0]))
    a1, a2, a3 = model.alphas_
    np.testing.assert_allclose(
        model.decision_function(X),
        [-a1 - a2 + a3, -a1 - a2 + a3, a1 - a2 + a3, a1 - a2 + a3, a1 + a2 + a3],
    )


def test_a_perfect_round_stops_with_a_finite_alpha(rng):
    X = np.concatenate([rng.normal(10, 0.1, (10, 2)), rng.normal(0, 0.1, (100, 2))])
    y = np.r_[np.ones(10, int), np.zeros(100, int)]
    model = RUSSMOTEBoostClassifier(n_rounds=10, random_state=0).fit(X, y)
    assert model.n_rounds_ == 1 and np.isfinite(model.alphas_[0]) and model.alphas_[0] > 5
    assert (model.predict(X) == y).all()


@pytest.mark.parametrize("sampling", ["rus_smote", "rus", "smote"])
@pytest.mark.parametrize("base", ["logistic", "linear_svm", "tree"])
def test_real_imbalanced_data(sampling, base):
    # Breast cancer with the malignant class (label 0) subsampled to 5 % of the data.
    X, y = load_breast_cancer(return_X_y=True)
    rng = np.random.default_rng(0)
    malignant = rng.permutation(np.flatnonzero(y == 0))[:19]
    keep = np.concatenate([malignant, np.flatnonzero(y == 1)])
    X, y = X[keep], y[keep]
    X = (X - X.mean(axis=0)) / X.std(axis=0)
    X_tr, X_te, y_tr, y_te = train_test_split(X, y, test_size=0.5, stratify=y, random_state=0)
    model = RUSSMOTEBoostClassifier(n_rounds=10, sampling=sampling, base=base, random_state=0)
    model.fit(X_tr, y_tr)
    assert model.minority_ == 0
    proba = model.predict_proba(X_te)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    # Chance is 0.5. A tree or SVM that separates the training set stops after one
    # perfect round, whose two-valued score ranks coarsely: a lower bar for those.
    bar = 0.9 if base == "logistic" else 0.8
    assert roc_auc_score(y_te, model.decision_function(X_te)) > bar
    assert roc_auc_score(y_te, proba[:, 1]) > bar
    assert set(model.predict(X_te)) <= {0, 1}


def test_parameters_are_checked_and_cloned(rng):
    X, y = _imbalanced(rng)
    assert clone(RUSSMOTEBoostClassifier(n_rounds=7)).get_params()["n_rounds"] == 7
    for bad, message in (
        ({"sampling": "both"}, "sampling must be one of"),
        ({"majority_share": 1.0}, "majority_share must be in"),
        ({"base": "forest"}, "unknown base learner"),
    ):
        with pytest.raises(ValueError, match=message):
            RUSSMOTEBoostClassifier(**bad).fit(X, y)
    with pytest.raises(ValueError, match="needs 2 classes"):
        RUSSMOTEBoostClassifier().fit(X, np.r_[y[:-1], 2])


def test_rusboost_matches_imbalanced_learn():
    """Our RUSBoost mode against imbalanced-learn's RUSBoostClassifier: same base tree,
    rounds and post-sampling ratio (M = 0.8 <-> minority / majority = 0.25), digits
    '3' against the rest (10 % positives), three splits."""
    from imblearn.ensemble import RUSBoostClassifier
    from sklearn.datasets import load_digits
    from sklearn.tree import DecisionTreeClassifier

    X, y = load_digits(return_X_y=True)
    y = (y == 3).astype(int)
    ours, theirs = [], []
    for seed in range(3):
        X_tr, X_te, y_tr, y_te = train_test_split(
            X, y, test_size=0.5, stratify=y, random_state=seed
        )
        model = RUSSMOTEBoostClassifier(
            n_rounds=30, sampling="rus", base="tree", majority_share=0.8, random_state=seed
        ).fit(X_tr, y_tr)
        peer = RUSBoostClassifier(
            estimator=DecisionTreeClassifier(max_depth=3),
            n_estimators=30,
            sampling_strategy=0.25,
            random_state=seed,
        ).fit(X_tr, y_tr)
        ours.append(roc_auc_score(y_te, model.decision_function(X_te)))
        theirs.append(roc_auc_score(y_te, peer.decision_function(X_te)))
    # Seen: 0.997 / 0.994 / 0.999 against 0.994 / 0.993 / 0.999.
    assert abs(np.mean(ours) - np.mean(theirs)) < 0.01, (ours, theirs)


def test_precomputed_neighbours_give_the_same_smote(rng):
    minority = rng.normal(size=(15, 4))
    once = smote_neighbours(minority, 5)
    a = smote(minority, 50, 5, np.random.default_rng(1))
    b = smote(minority, 50, 5, np.random.default_rng(1), neighbours=once)
    np.testing.assert_array_equal(a, b)
    assert smote_neighbours(minority[:1], 5) is None
    assert smote_neighbours(minority[:3], 5).shape == (3, 3)  # k capped at m - 1


@pytest.mark.parametrize("base", ["logistic", "linear_svm", "tree"])
def test_array_rounds_vote_as_the_sklearn_learners(rng, base):
    X, y = _imbalanced(rng, d=6, shift=0.7)
    model = RUSSMOTEBoostClassifier(n_rounds=8, base=base, sampling="rus", random_state=1)
    model.fit(X, y)
    X_new = rng.normal(0.4, 1.2, (500, 6))
    votes = np.stack([e.predict(X_new) for e in model.estimators_], axis=1)
    if base == "tree":
        np.testing.assert_array_equal(tree_votes(X_new, model.to_arrays()), votes)
    else:
        arrays = model.to_arrays()
        np.testing.assert_array_equal(
            linear_votes(X_new, arrays["coef"], arrays["intercept"]), votes
        )
    np.testing.assert_allclose(model.decision_function(X_new), votes @ model.alphas_)


def _fitted(base, labels=(0, 1)):
    X, y = load_breast_cancer(return_X_y=True)
    X = (X - X.mean(axis=0)) / X.std(axis=0)
    y = np.asarray(labels)[y]
    sampling = {"logistic": "rus_smote", "linear_svm": "smote", "tree": "rus"}[base]
    model = RUSSMOTEBoostClassifier(n_rounds=12, base=base, sampling=sampling, random_state=0)
    return model.fit(X[::2], y[::2]), X[1::2]


@pytest.mark.parametrize(
    "base, labels",
    [("logistic", (0, 1)), ("linear_svm", (-3, 7)), ("tree", ("bad", "good"))],
)
def test_arrays_round_trip_bit_for_bit(tmp_path, base, labels):
    model, X_test = _fitted(base, labels)
    assert model.n_rounds_ >= 1
    path = tmp_path / "model.npz"
    np.savez(path, **model.to_arrays())
    with np.load(path, allow_pickle=False) as stored:
        loaded = RUSSMOTEBoostClassifier.from_arrays(stored)
    assert loaded.get_params() == model.get_params()
    assert loaded.n_rounds_ == model.n_rounds_ and loaded.n_features_in_ == X_test.shape[1]
    for method in ("decision_function", "predict", "predict_proba"):
        ours, theirs = getattr(model, method)(X_test), getattr(loaded, method)(X_test)
        assert ours.dtype == theirs.dtype
        np.testing.assert_array_equal(ours, theirs)
    for a, b in zip(model.estimators_, loaded.estimators_, strict=True):
        np.testing.assert_array_equal(a.predict(X_test), b.predict(X_test))
    again = loaded.to_arrays()
    assert again.keys() == model.to_arrays().keys()
    for key, value in model.to_arrays().items():
        np.testing.assert_array_equal(again[key], value)
    with pytest.raises(ValueError, match="features"):
        loaded.predict(X_test[:, :5])


def test_arrays_keys():
    model, _ = _fitted("tree")
    arrays = model.to_arrays()
    T, L = model.n_rounds_, arrays["tree_children_left"].shape[1]
    assert arrays["alphas_"].shape == arrays["errors_"].shape == (T,)
    assert {arrays[k].shape for k in arrays if k.startswith("tree_")} == {(T, L)}
    assert all(v.dtype != object for v in arrays.values())
    assert "coef" not in arrays
    linear = _fitted("logistic")[0].to_arrays()
    assert linear["coef"].shape == (linear["alphas_"].size, 30)
    assert not any(k.startswith("tree_") for k in linear)


@pytest.mark.parametrize("base", ["logistic", "tree"])
def test_from_arrays_names_missing_keys(base):
    arrays = _fitted(base)[0].to_arrays()
    for key in arrays:
        broken = {k: v for k, v in arrays.items() if k != key}
        with pytest.raises(ValueError, match=f"missing key '{key}'"):
            RUSSMOTEBoostClassifier.from_arrays(broken)


def test_from_arrays_names_misshaped_keys():
    linear = _fitted("logistic")[0].to_arrays()
    tree = _fitted("tree")[0].to_arrays()
    bad_child = tree["tree_children_left"].copy()
    bad_child[0, 0] = 0  # the root its own child: a walk that never ends
    bad_feature = tree["tree_feature"].copy()
    bad_feature[0, 0] = 99
    bad_sign = tree["tree_leaf_sign"].copy()
    bad_sign[0, np.flatnonzero(tree["tree_children_left"][0] == -1)[0]] = 0.0
    cases = [
        (linear, "coef", linear["coef"][:, :-1]),
        (linear, "intercept", linear["intercept"][:-1]),
        (linear, "errors_", linear["errors_"][:-1]),
        (linear, "classes_", np.array([0, 1, 2])),
        (linear, "minority_", np.array(5)),
        (linear, "alphas_", linear["alphas_"].reshape(1, -1)),
        (linear, "base", np.array("forest")),
        (linear, "n_rounds", np.array([30])),
        (linear, "format", np.array(2)),
        (tree, "tree_threshold", tree["tree_threshold"][:, :-1]),
        (tree, "tree_children_left", bad_child),
        (tree, "tree_feature", bad_feature),
        (tree, "tree_leaf_sign", bad_sign),
    ]
    for arrays, key, value in cases:
        with pytest.raises(ValueError, match=key):
            RUSSMOTEBoostClassifier.from_arrays({**arrays, key: value})


def test_chance_rounds_stop_reset_keep(rng):
    """eps >= 0.5: "stop" ends boosting, "keep" (Algorithm 1 as printed) runs all T
    rounds with alpha <= 0 for those, "reset" discards them and restarts the weights."""
    X, y = _imbalanced(rng, shift=0.3)
    stop = RUSSMOTEBoostClassifier(n_rounds=40, random_state=0, chance_rounds="stop").fit(X, y)
    assert stop.n_rounds_ < 40 and stop.n_discarded_ == 0 and np.all(stop.errors_ < 0.5)
    keep = RUSSMOTEBoostClassifier(n_rounds=40, random_state=0, chance_rounds="keep").fit(X, y)
    assert keep.n_rounds_ == 40 and np.all(keep.errors_ < 1)
    assert np.any(keep.alphas_ <= 0) and np.all((keep.alphas_ <= 0) == (keep.errors_ >= 0.5))
    # The rounds before the first chance round are the same fit.
    np.testing.assert_array_equal(keep.alphas_[: stop.n_rounds_], stop.alphas_)
    reset = RUSSMOTEBoostClassifier(n_rounds=40, random_state=0, chance_rounds="reset")
    reset.fit(X, y)
    assert reset.n_rounds_ + reset.n_discarded_ == 40 and reset.n_discarded_ > 0
    assert np.all(reset.errors_ < 0.5) and np.all(reset.alphas_ > 0)
    with pytest.raises(ValueError, match="chance_rounds must be one of"):
        RUSSMOTEBoostClassifier(chance_rounds="maybe").fit(X, y)
