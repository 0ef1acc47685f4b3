"""RUS-SMOTEboost (paper 000, Algorithm 1) and, in the same framework, RUSBoost and
SMOTEBoost: AdaBoost.M1-style boosting of a binary base learner on a re-sampled copy
of the data at every round.

Algorithm 1, for labels ``y in {-1, +1}`` (+1 the minority, e.g. the object class):

    w_1 = 1 / N
    for m = 1..T:
        R  = the negatives, randomly undersampled by w_m so that they make M of the set
             (M = 0.75, 0.8, 0.9: 3, 4, 9 negatives per positive)
        N' = |R| - (number of positives)          # synthetic positives needed
        P' = the positives and N' SMOTE points     # so the set is balanced
        f_m = BaseLearner(R u P')
        eps_m = sum_i w_m,i [f_m(x_i) != y_i]      # on the full original data
        beta_m = eps_m / (1 - eps_m),  alpha_m = 0.5 ln(1 / beta_m)
        w_m+1 = w_m * beta_m ^ [f_m(x_i) = y_i] / Z_m
    F(x) = sign(sum_m alpha_m f_m(x))

``sampling="rus"`` (RUSBoost, Seiffert et al. 2010) skips the SMOTE step;
``sampling="smote"`` (SMOTEBoost, Chawla et al. 2003) keeps every negative and adds
SMOTE positives until the positives make ``1 - M`` of the set. As in those papers (and
imbalanced-learn's RUSBoostClassifier) their base learner is fitted with the boosting
weights of the examples it sees (synthetic positives: the positives' mean weight);
Algorithm 1 fits RUS-SMOTEboost's base learner on the resampled set unweighted, and so
does this code.

The paper leaves two cases open; as in AdaBoost.M1:
* ``eps_m = 0`` (a perfect round): the round is kept with ``alpha`` computed from
  ``eps`` clipped to :data:`EPS_FLOOR`, and boosting stops - every later round would
  see the same weights;
* ``eps_m >= 0.5`` (no better than chance on the weighted data): the round is
  discarded and boosting stops.
``n_rounds_`` records how many rounds were kept.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import NearestNeighbors
from sklearn.svm import LinearSVC
from sklearn.tree import DecisionTreeClassifier
from sklearn.utils.multiclass import unique_labels
from sklearn.utils.validation import check_is_fitted, validate_data

#: eps below this counts as a perfect round (see the module docstring).
EPS_FLOOR = 1e-10

SAMPLINGS = ("rus_smote", "rus", "smote")


def base_learner(name: str, random_state=None):
    """The paper's base learners: ``"logistic"`` (default), ``"linear_svm"``, ``"tree"``."""
    if name == "logistic":
        return LogisticRegression(max_iter=1000)
    if name == "linear_svm":
        return LinearSVC(dual="auto", random_state=random_state)
    if name == "tree":
        return DecisionTreeClassifier(max_depth=3, random_state=random_state)
    raise ValueError(f"unknown base learner {name!r}; expected logistic, linear_svm or tree")


def smote(X_minority: np.ndarray, n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` synthetic points, each on the segment between a random minority point and
    one of its ``k`` nearest minority neighbours (Chawla et al. 2002), float64 ``(n, d)``.
    With a single minority point the copies are that point."""
    X_minority = np.asarray(X_minority, dtype=np.float64)
    if n <= 0:
        return np.zeros((0, X_minority.shape[1]))
    if len(X_minority) == 1:
        return np.repeat(X_minority, n, axis=0)
    k = min(int(k), len(X_minority) - 1)
    neighbours = NearestNeighbors(n_neighbors=k + 1).fit(X_minority)
    _, index = neighbours.kneighbors(X_minority)
    base = rng.integers(0, len(X_minority), n)
    other = index[base, rng.integers(1, k + 1, n)]
    gap = rng.random((n, 1))
    return X_minority[base] + gap * (X_minority[other] - X_minority[base])


def resample(X, y, w, sampling: str, majority_share: float, k: int, rng):
    """One round's training set (``X``, ``y`` in {-1, +1}, weights ``w``): see the
    module docstring. Returns ``(X_round, y_round, w_round)``: the kept examples carry
    their weights, synthetic positives the mean weight of the positives."""
    positives, negatives = np.flatnonzero(y > 0), np.flatnonzero(y < 0)
    n_pos = len(positives)
    ratio = majority_share / (1.0 - majority_share)
    if sampling in ("rus_smote", "rus"):
        n_keep = min(len(negatives), max(1, int(round(n_pos * ratio))))
        p = w[negatives] / w[negatives].sum()
        kept = rng.choice(negatives, size=n_keep, replace=False, p=p)
    else:
        kept = negatives
    if sampling == "rus":
        n_synthetic = 0
    elif sampling == "rus_smote":
        n_synthetic = len(kept) - n_pos
    else:
        n_synthetic = int(round(len(kept) / ratio)) - n_pos
    synthetic = smote(X[positives], n_synthetic, k, rng)
    X_round = np.concatenate([X[kept], X[positives], synthetic])
    y_round = np.concatenate([-np.ones(len(kept)), np.ones(n_pos + len(synthetic))])
    w_synthetic = np.full(len(synthetic), w[positives].mean())
    w_round = np.concatenate([w[kept], w[positives], w_synthetic])
    return X_round, y_round, w_round


class RUSSMOTEBoostClassifier(ClassifierMixin, BaseEstimator):
    """Binary boosting with per-round resampling (Algorithm 1 of paper 000).

    n_rounds : T
    majority_share : M, the share of negatives after undersampling (0.75 -> 3:1)
    sampling : ``"rus_smote"`` (RUS-SMOTEboost), ``"rus"`` (RUSBoost), ``"smote"``
        (SMOTEBoost)
    base : ``"logistic"``, ``"linear_svm"`` or ``"tree"`` (:func:`base_learner`)
    k_neighbors : SMOTE's k
    random_state : seed

    The minority class (``minority_``) is the less frequent of the two labels. Fitted:
    ``estimators_``, ``alphas_``, ``errors_`` (eps_m per kept round), ``n_rounds_``,
    ``classes_`` (sorted, as in scikit-learn).
    """

    def __init__(
        self,
        n_rounds=30,
        majority_share=0.8,
        sampling="rus_smote",
        base="logistic",
        k_neighbors=5,
        random_state=None,
    ):
        self.n_rounds = n_rounds
        self.majority_share = majority_share
        self.sampling = sampling
        self.base = base
        self.k_neighbors = k_neighbors
        self.random_state = random_state

    def fit(self, X, y):
        X, y = validate_data(self, X, y)
        self.classes_ = unique_labels(y)
        if len(self.classes_) != 2:
            raise ValueError(f"a binary classifier needs 2 classes, got {len(self.classes_)}")
        if self.sampling not in SAMPLINGS:
            raise ValueError(f"sampling must be one of {SAMPLINGS}, got {self.sampling!r}")
        if not 0.0 < float(self.majority_share) < 1.0:
            raise ValueError(f"majority_share must be in (0, 1), got {self.majority_share}")
        if int(self.n_rounds) < 1:
            raise ValueError(f"n_rounds must be >= 1, got {self.n_rounds}")
        counts = np.array([np.sum(y == c) for c in self.classes_])
        # The rarer label is the minority (+1); on a tie, classes_[1].
        self.minority_ = self.classes_[0] if counts[0] < counts[1] else self.classes_[1]
        signs = np.where(y == self.minority_, 1.0, -1.0)
        rng = np.random.default_rng(self.random_state)
        X = X.astype(np.float64)
        w = np.full(len(y), 1.0 / len(y))
        self.estimators_, self.alphas_, self.errors_ = [], [], []
        template = base_learner(self.base, self.random_state)
        for _ in range(int(self.n_rounds)):
            X_round, y_round, w_round = resample(
                X, signs, w, self.sampling, float(self.majority_share), self.k_neighbors, rng
            )
            learner = clone(template)
            if self.sampling == "rus_smote":
                learner.fit(X_round, y_round)  # Algorithm 1: BLearner(NEWD'), unweighted
            else:
                learner.fit(X_round, y_round, sample_weight=w_round / w_round.mean())
            correct = learner.predict(X) == signs
            eps = float(np.sum(w[~correct]))
            if eps >= 0.5:
                break
            perfect = eps < EPS_FLOOR
            eps = max(eps, EPS_FLOOR)
            beta = eps / (1.0 - eps)
            self.estimators_.append(learner)
            self.alphas_.append(0.5 * np.log(1.0 / beta))
            self.errors_.append(eps)
            if perfect:
                break
            w = np.where(correct, w * beta, w)
            w /= w.sum()
        self.alphas_ = np.asarray(self.alphas_)
        self.errors_ = np.asarray(self.errors_)
        self.n_rounds_ = len(self.estimators_)
        return self

    def _margin(self, X) -> np.ndarray:
        """``sum_m alpha_m f_m(x)``, f_m in {-1, +1} with +1 the minority class."""
        check_is_fitted(self, "estimators_")
        X = validate_data(self, X, reset=False).astype(np.float64)
        score = np.zeros(len(X))
        for alpha, learner in zip(self.alphas_, self.estimators_, strict=True):
            score += alpha * learner.predict(X)
        return score

    def decision_function(self, X) -> np.ndarray:
        """The boosted margin oriented as scikit-learn expects: > 0 means
        ``classes_[1]``. 0 everywhere when no round was kept."""
        margin = self._margin(X)
        return margin if self.minority_ == self.classes_[1] else -margin

    def predict_proba(self, X) -> np.ndarray:
        """``(n, 2)`` in ``classes_`` order, ``P(classes_[1]) = 1 / (1 + exp(-2 F))`` with
        ``F`` the decision function (Friedman, Hastie and Tibshirani's AdaBoost link)."""
        p1 = 1.0 / (1.0 + np.exp(-2.0 * self.decision_function(X)))
        return np.stack([1.0 - p1, p1], axis=1)

    def predict(self, X) -> np.ndarray:
        return self.classes_[(self.decision_function(X) > 0).astype(int)]
