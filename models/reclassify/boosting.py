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

The paper leaves two cases open:
* ``eps_m = 0`` (a perfect round): the round is kept with ``alpha`` computed from
  ``eps`` clipped to :data:`EPS_FLOOR`, and boosting stops - every later round would
  see the same weights (AdaBoost.M1);
* ``eps_m >= 0.5`` (no better than chance on the weighted data), ``chance_rounds``:
  ``"stop"`` (AdaBoost.M1, and imbalanced-learn's RUSBoostClassifier) discards the round
  and stops; ``"reset"`` (default; Bauer and Kohavi 1999) discards it, resets the
  weights to ``1 / N`` and goes on; ``"keep"`` is Algorithm 1 as printed: the round
  stays with ``alpha <= 0`` and the weights are updated, so all T rounds run.
  RUS-SMOTEboost meets this case early: its base learner sees the weights only through
  which negatives are drawn, and once the weights concentrate on the hard examples a
  balanced, unweighted fit is rarely better than chance on them. On HOG features of
  dut3d chairs (30/70 holdout) "stop" kept 3 of 30 rounds (AUC 0.758), "keep" 0.753,
  "reset" 25 rounds and 0.789 (0.797 at T = 100): hence the default.
``n_rounds_`` records how many rounds were kept, ``n_discarded_`` how many were not.

Speed (issue: 300 logistic rounds on ~3000 x ~400 in <= 30 s on one BLAS thread): the
positives never change, so SMOTE's nearest neighbours are computed once per fit
(:func:`smote_neighbours`); the RNG draws are the same as computing them every round, so
fits are unchanged. Each round's base learner is still a fresh, default fit. After
fitting, every round lives in stacked arrays (linear bases: ``coef`` ``(T, d)`` and
``intercept`` ``(T,)``; trees: padded node arrays), and :meth:`decision_function` is
``sign(X @ W.T + b) @ alphas`` or a vectorised walk of all trees at once - no sklearn
object is needed to predict, which is what :meth:`RUSSMOTEBoostClassifier.to_arrays` /
:meth:`~RUSSMOTEBoostClassifier.from_arrays` store (an .npz, no pickle).
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import NearestNeighbors
from sklearn.svm import LinearSVC
from sklearn.tree import DecisionTreeClassifier
from sklearn.utils.multiclass import check_classification_targets, unique_labels
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

#: eps below this counts as a perfect round (see the module docstring).
EPS_FLOOR = 1e-10

#: What a round with eps >= 0.5 does (see the module docstring).
CHANCE_ROUNDS = ("stop", "reset", "keep")

SAMPLINGS = ("rus_smote", "rus", "smote")
BASES = ("logistic", "linear_svm", "tree")
LINEAR_BASES = ("logistic", "linear_svm")

#: Version of the :meth:`RUSSMOTEBoostClassifier.to_arrays` layout.
ARRAYS_FORMAT = 1
#: sklearn's marker for a leaf in ``tree_.children_left`` / ``children_right``.
TREE_LEAF = -1
#: sklearn's ``tree_.feature`` / ``tree_.threshold`` at a leaf (and our padding).
TREE_UNDEFINED = -2


def base_learner(name: str, random_state=None):
    """The paper's base learners: ``"logistic"`` (default), ``"linear_svm"``, ``"tree"``."""
    if name == "logistic":
        return LogisticRegression(max_iter=1000)
    if name == "linear_svm":
        return LinearSVC(dual="auto", random_state=random_state)
    if name == "tree":
        return DecisionTreeClassifier(max_depth=3, random_state=random_state)
    raise ValueError(f"unknown base learner {name!r}; expected logistic, linear_svm or tree")


def smote_neighbours(X_minority: np.ndarray, k: int) -> np.ndarray | None:
    """Row ``i``: the indices of the ``min(k, m - 1) + 1`` nearest minority points of
    minority point ``i`` (column 0 is the point itself, or a duplicate of it), as
    :func:`smote` uses them. ``None`` for a single minority point."""
    X_minority = np.asarray(X_minority, dtype=np.float64)
    if len(X_minority) <= 1:
        return None
    k = min(int(k), len(X_minority) - 1)
    _, index = NearestNeighbors(n_neighbors=k + 1).fit(X_minority).kneighbors(X_minority)
    return index


def smote(
    X_minority: np.ndarray,
    n: int,
    k: int,
    rng: np.random.Generator,
    neighbours: np.ndarray | None = None,
) -> np.ndarray:
    """``n`` synthetic points, each on the segment between a random minority point and
    one of its ``k`` nearest minority neighbours (Chawla et al. 2002), float64 ``(n, d)``.
    With a single minority point the copies are that point. ``neighbours``: the
    :func:`smote_neighbours` of ``X_minority`` when already computed (same result)."""
    X_minority = np.asarray(X_minority, dtype=np.float64)
    if n <= 0:
        return np.zeros((0, X_minority.shape[1]))
    if len(X_minority) == 1:
        return np.repeat(X_minority, n, axis=0)
    index = smote_neighbours(X_minority, k) if neighbours is None else neighbours
    k = index.shape[1] - 1
    base = rng.integers(0, len(X_minority), n)
    other = index[base, rng.integers(1, k + 1, n)]
    gap = rng.random((n, 1))
    return X_minority[base] + gap * (X_minority[other] - X_minority[base])


def resample(X, y, w, sampling: str, majority_share: float, k: int, rng, neighbours=None):
    """One round's training set (``X``, ``y`` in {-1, +1}, weights ``w``): see the
    module docstring. Returns ``(X_round, y_round, w_round)``: the kept examples carry
    their weights, synthetic positives the mean weight of the positives. ``neighbours``:
    :func:`smote_neighbours` of the positives, when already computed."""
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
    synthetic = smote(X[positives], n_synthetic, k, rng, neighbours)
    X_round = np.concatenate([X[kept], X[positives], synthetic])
    y_round = np.concatenate([-np.ones(len(kept)), np.ones(n_pos + len(synthetic))])
    w_synthetic = np.full(len(synthetic), w[positives].mean())
    w_round = np.concatenate([w[kept], w[positives], w_synthetic])
    return X_round, y_round, w_round


# -- rounds as arrays --------------------------------------------------------------------


def linear_votes(X: np.ndarray, coef: np.ndarray, intercept: np.ndarray) -> np.ndarray:
    """``(n, T)`` in {-1, +1}: each linear round's vote, +1 where ``x . w + b > 0`` (as
    sklearn's ``predict``, which gives ``classes_[0] = -1`` at exactly 0)."""
    return np.where(X @ coef.T + intercept > 0, 1.0, -1.0)


def tree_votes(X: np.ndarray, trees: dict[str, np.ndarray]) -> np.ndarray:
    """``(n, T)`` in {-1, +1}: each tree's vote, walking all trees at once. As sklearn's
    trees, ``X`` is compared in float32 (``x <= threshold`` goes left)."""
    left, right = trees["tree_children_left"], trees["tree_children_right"]
    feature, threshold = trees["tree_feature"], trees["tree_threshold"]
    X32 = np.asarray(X, dtype=np.float32)
    n, T = len(X32), len(left)
    rows, cols = np.arange(n)[:, None], np.arange(T)[None, :]
    node = np.zeros((n, T), dtype=np.int64)
    for _ in range(left.shape[1] if T else 0):  # a path visits each node at most once
        child = left[cols, node]
        internal = child != TREE_LEAF
        if not internal.any():
            break
        go_left = X32[rows, np.where(internal, feature[cols, node], 0)] <= threshold[cols, node]
        node = np.where(internal, np.where(go_left, child, right[cols, node]), node)
    return trees["tree_leaf_sign"][cols, node]


def tree_arrays(trees) -> dict[str, np.ndarray]:
    """Fitted sklearn trees (classes ``[-1, +1]``) as ``(T, L)`` arrays padded with
    unreachable leaves to the largest node count ``L``: children, feature, threshold and
    ``tree_leaf_sign`` (the leaf's predicted label, 0 at internal nodes and padding)."""
    width = max((t.tree_.node_count for t in trees), default=1)
    out = {
        "tree_children_left": np.full((len(trees), width), TREE_LEAF, dtype=np.int64),
        "tree_children_right": np.full((len(trees), width), TREE_LEAF, dtype=np.int64),
        "tree_feature": np.full((len(trees), width), TREE_UNDEFINED, dtype=np.int64),
        "tree_threshold": np.full((len(trees), width), float(TREE_UNDEFINED)),
        "tree_leaf_sign": np.zeros((len(trees), width)),
    }
    for i, learner in enumerate(trees):
        tree, m = learner.tree_, learner.tree_.node_count
        out["tree_children_left"][i, :m] = tree.children_left
        out["tree_children_right"][i, :m] = tree.children_right
        out["tree_feature"][i, :m] = tree.feature
        out["tree_threshold"][i, :m] = tree.threshold
        labels = learner.classes_[tree.value[:, 0, :].argmax(axis=1)].astype(np.float64)
        out["tree_leaf_sign"][i, :m] = np.where(tree.children_left == TREE_LEAF, labels, 0.0)
    return out


class LinearRound:
    """One loaded linear round: ``predict`` in {-1, +1} as the fitted base learner."""

    def __init__(self, coef: np.ndarray, intercept: float):
        self.coef_, self.intercept_ = coef.reshape(1, -1), np.array([intercept])

    def predict(self, X) -> np.ndarray:
        return linear_votes(np.asarray(X, dtype=np.float64), self.coef_, self.intercept_)[:, 0]


class TreeRound:
    """One loaded tree (row ``i`` of the padded tree arrays): ``predict`` in {-1, +1}."""

    def __init__(self, trees: dict[str, np.ndarray], i: int):
        self.arrays = {key: value[i : i + 1] for key, value in trees.items()}

    def predict(self, X) -> np.ndarray:
        return tree_votes(np.asarray(X, dtype=np.float64), self.arrays)[:, 0]


def _scalar(arrays, key, kind):
    value = np.asarray(arrays[key])
    if value.shape != () or value.dtype.kind not in kind:
        raise ValueError(
            f"arrays[{key!r}] must be a 0-d array of kind {kind!r}, got "
            f"shape {value.shape} dtype {value.dtype}"
        )
    return value[()]


def _shaped(arrays, key, shape, kind):
    value = np.asarray(arrays[key])
    ok = value.ndim == len(shape) and all(
        s is None or s == v for s, v in zip(shape, value.shape, strict=True)
    )
    if not ok or value.dtype.kind not in kind:
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(
            f"arrays[{key!r}] must have shape {want} and kind {kind!r}, got "
            f"shape {value.shape} dtype {value.dtype}"
        )
    return value


class RUSSMOTEBoostClassifier(ClassifierMixin, BaseEstimator):
    """Binary boosting with per-round resampling (Algorithm 1 of paper 000).

    n_rounds : T
    majority_share : M, the share of negatives after undersampling (0.75 -> 3:1)
    sampling : ``"rus_smote"`` (RUS-SMOTEboost), ``"rus"`` (RUSBoost), ``"smote"``
        (SMOTEBoost)
    base : ``"logistic"``, ``"linear_svm"`` or ``"tree"`` (:func:`base_learner`)
    k_neighbors : SMOTE's k
    random_state : seed
    chance_rounds : ``"stop"``, ``"reset"`` or ``"keep"``: rounds with eps >= 0.5 (module
        docstring)

    The minority class (``minority_``) is the less frequent of the two labels. Fitted:
    ``estimators_``, ``alphas_``, ``errors_`` (eps_m per kept round), ``n_rounds_``,
    ``n_discarded_`` (rounds of ``chance_rounds="reset"`` that were not kept),
    ``classes_`` (sorted, as in scikit-learn), ``n_features_in_``. Binary only (the
    ``multi_class`` tag is off). A model restored by :meth:`from_arrays` has numpy
    :class:`LinearRound` / :class:`TreeRound` objects as ``estimators_``.
    """

    def __init__(
        self,
        n_rounds=30,
        majority_share=0.8,
        sampling="rus_smote",
        base="logistic",
        k_neighbors=5,
        random_state=None,
        chance_rounds="reset",
    ):
        self.n_rounds = n_rounds
        self.majority_share = majority_share
        self.sampling = sampling
        self.base = base
        self.k_neighbors = k_neighbors
        self.random_state = random_state
        self.chance_rounds = chance_rounds

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def _check_params(self):
        if self.sampling not in SAMPLINGS:
            raise ValueError(f"sampling must be one of {SAMPLINGS}, got {self.sampling!r}")
        if self.base not in BASES:
            base_learner(self.base)  # raises the "unknown base learner" error
        if not 0.0 < float(self.majority_share) < 1.0:
            raise ValueError(f"majority_share must be in (0, 1), got {self.majority_share}")
        if int(self.n_rounds) < 1:
            raise ValueError(f"n_rounds must be >= 1, got {self.n_rounds}")
        if self.chance_rounds not in CHANCE_ROUNDS:
            raise ValueError(
                f"chance_rounds must be one of {CHANCE_ROUNDS}, got {self.chance_rounds!r}"
            )
        if int(self.k_neighbors) < 1:
            raise ValueError(f"k_neighbors must be >= 1, got {self.k_neighbors}")

    # Every round fits a small problem (a few hundred rows); BLAS threads cost far more
    # than they save there: OpenBLAS on 2 cores made an L-BFGS iteration on 480-1000
    # rows x 1000 features 35x slower (9 ms against 0.25 ms).
    @threadpool_limits.wrap(limits=1, user_api="blas")
    def fit(self, X, y):
        """Boost on ``X`` ``(n_samples, n_features)`` and binary labels ``y``
        ``(n_samples,)`` (any two values; the rarer is the minority, +1). Returns self.
        BLAS runs on one thread meanwhile."""
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        self.classes_ = unique_labels(y)
        if len(self.classes_) != 2:
            n = len(self.classes_)
            # sklearn's wording for a binary-only classifier given more classes.
            prefix = "Only binary classification is supported: " if n > 2 else ""
            raise ValueError(
                f"{prefix}a binary classifier needs 2 classes, "
                f"got {n} class{'' if n == 1 else 'es'}"
            )
        self._check_params()
        counts = np.array([np.sum(y == c) for c in self.classes_])
        # The rarer label is the minority (+1); on a tie, classes_[1].
        self.minority_ = self.classes_[0] if counts[0] < counts[1] else self.classes_[1]
        signs = np.where(y == self.minority_, 1.0, -1.0)
        rng = np.random.default_rng(self.random_state)
        X = np.ascontiguousarray(X, dtype=np.float64)
        sampling, share = self.sampling, float(self.majority_share)
        # The positives are the same every round: their SMOTE neighbours too.
        neighbours = None
        if sampling != "rus":
            neighbours = smote_neighbours(X[signs > 0], self.k_neighbors)
        w = np.full(len(y), 1.0 / len(y))
        self.estimators_, alphas, errors = [], [], []
        discarded = 0
        template = base_learner(self.base, self.random_state)
        linear = self.base in LINEAR_BASES
        for _ in range(int(self.n_rounds)):
            X_round, y_round, w_round = resample(
                X, signs, w, sampling, share, self.k_neighbors, rng, neighbours
            )
            learner = clone(template)
            if sampling == "rus_smote":
                learner.fit(X_round, y_round)  # Algorithm 1: BLearner(NEWD'), unweighted
            else:
                learner.fit(X_round, y_round, sample_weight=w_round / w_round.mean())
            if linear:  # sklearn's predict without its per-call validation
                f = linear_votes(X, learner.coef_, learner.intercept_)[:, 0]
            else:
                f = learner.predict(X)
            correct = f == signs
            eps = float(np.sum(w[~correct]))
            if eps >= 0.5 and self.chance_rounds == "stop":
                break
            if eps >= 0.5 and self.chance_rounds == "reset":
                discarded += 1
                w = np.full(len(y), 1.0 / len(y))
                continue
            perfect = eps < EPS_FLOOR
            eps = min(max(eps, EPS_FLOOR), 1.0 - EPS_FLOOR)
            beta = eps / (1.0 - eps)
            self.estimators_.append(learner)
            alphas.append(0.5 * np.log(1.0 / beta))
            errors.append(eps)
            if perfect:
                break
            w = np.where(correct, w * beta, w)
            w /= w.sum()
        self.alphas_ = np.asarray(alphas, dtype=np.float64)
        self.errors_ = np.asarray(errors, dtype=np.float64)
        self.n_rounds_ = len(self.estimators_)
        self.n_discarded_ = discarded
        if linear:
            d = X.shape[1]
            self._rounds = {
                "coef": np.array([e.coef_.ravel() for e in self.estimators_]).reshape(-1, d),
                "intercept": np.array([e.intercept_[0] for e in self.estimators_], float),
            }
        else:
            self._rounds = tree_arrays(self.estimators_)
        return self

    def _margin(self, X) -> np.ndarray:
        """``sum_m alpha_m f_m(x)``, f_m in {-1, +1} with +1 the minority class."""
        check_is_fitted(self, "alphas_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        if self.base in LINEAR_BASES:
            votes = linear_votes(X, self._rounds["coef"], self._rounds["intercept"])
        else:
            votes = tree_votes(X, self._rounds)
        return votes @ self.alphas_

    def decision_function(self, X) -> np.ndarray:
        """The boosted margin ``(n_samples,)`` of ``X`` ``(n_samples, n_features)``,
        oriented as scikit-learn expects: > 0 means ``classes_[1]``. 0 everywhere when no
        round was kept."""
        margin = self._margin(X)
        return margin if self.minority_ == self.classes_[1] else -margin

    def predict_proba(self, X) -> np.ndarray:
        """``(n, 2)`` in ``classes_`` order, ``P(classes_[1]) = 1 / (1 + exp(-2 F))`` with
        ``F`` the decision function (Friedman, Hastie and Tibshirani's AdaBoost link)."""
        p1 = expit(2.0 * self.decision_function(X))
        return np.stack([1.0 - p1, p1], axis=1)

    def predict(self, X) -> np.ndarray:
        """Labels ``(n_samples,)``: ``classes_[1]`` where the margin is > 0 (so
        ``classes_[0]`` everywhere for a model that kept no round)."""
        positive = self.decision_function(X) > 0
        return self.classes_[positive.astype(int)]

    # -- persistence without pickle ------------------------------------------------------

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fitted model as plain arrays for ``np.savez`` (loads with
        ``allow_pickle=False``); :meth:`from_arrays` is the inverse. Keys: ``format``,
        the hyper-parameters (``n_rounds``, ``majority_share``, ``k_neighbors``,
        ``n_discarded_``, 0-d; ``sampling``, ``base``, ``chance_rounds``, 0-d str;
        ``random_state``, 0-d int or ``(0,)`` when not an int), ``classes_`` ``(2,)``,
        ``minority_``, ``n_features_in_``, ``alphas_`` and ``errors_`` ``(T,)``,
        optional ``feature_names_in_``; then for linear bases
        ``coef`` ``(T, d)`` and ``intercept`` ``(T,)``, for trees ``tree_children_left``,
        ``tree_children_right``, ``tree_feature`` (int64), ``tree_threshold``,
        ``tree_leaf_sign`` (float64), all ``(T, L)`` padded to the largest tree."""
        check_is_fitted(self, "alphas_")
        classes = np.asarray(self.classes_)
        if classes.dtype.kind == "O":
            if not all(isinstance(c, str) for c in classes):
                raise ValueError("to_arrays needs numeric or str classes_, got objects")
            classes = classes.astype(str)
        seed = self.random_state
        is_int = isinstance(seed, int | np.integer) and not isinstance(seed, bool)
        arrays = {
            "format": np.asarray(ARRAYS_FORMAT, dtype=np.int64),
            "n_rounds": np.asarray(int(self.n_rounds), dtype=np.int64),
            "majority_share": np.asarray(float(self.majority_share)),
            "sampling": np.asarray(str(self.sampling)),
            "base": np.asarray(str(self.base)),
            "k_neighbors": np.asarray(int(self.k_neighbors), dtype=np.int64),
            "chance_rounds": np.asarray(str(self.chance_rounds)),
            "n_discarded_": np.asarray(int(self.n_discarded_), dtype=np.int64),
            "random_state": np.asarray(int(seed) if is_int else [], dtype=np.int64),
            "classes_": classes,
            "minority_": classes[list(self.classes_).index(self.minority_)],
            "n_features_in_": np.asarray(self.n_features_in_, dtype=np.int64),
            "alphas_": self.alphas_.copy(),
            "errors_": self.errors_.copy(),
        }
        arrays["minority_"] = np.asarray(arrays["minority_"], dtype=classes.dtype)
        if hasattr(self, "feature_names_in_"):
            arrays["feature_names_in_"] = np.asarray(self.feature_names_in_).astype(str)
        arrays.update({key: value.copy() for key, value in self._rounds.items()})
        return arrays

    @classmethod
    def from_arrays(cls, arrays) -> RUSSMOTEBoostClassifier:
        """A fitted model from :meth:`to_arrays`' arrays (a dict or an ``NpzFile``); its
        ``decision_function`` / ``predict`` / ``predict_proba`` are identical to the
        saved model's. Raises ``ValueError`` naming the first missing or mis-shaped key."""
        keys = set(arrays.keys())
        need = ["format", "n_rounds", "majority_share", "sampling", "base", "k_neighbors",
                "chance_rounds", "n_discarded_", "random_state", "classes_", "minority_",
                "n_features_in_", "alphas_", "errors_"]  # fmt: skip
        missing = [key for key in need if key not in keys]
        if missing:
            raise ValueError(f"missing key {missing[0]!r} in the model arrays")
        version = _scalar(arrays, "format", "iu")
        if version != ARRAYS_FORMAT:
            raise ValueError(f"arrays['format'] is {version}, this code reads {ARRAYS_FORMAT}")
        base = str(_scalar(arrays, "base", "U"))
        if base not in BASES:
            raise ValueError(f"arrays['base'] must be one of {BASES}, got {base!r}")
        seed = np.asarray(arrays["random_state"])
        if seed.dtype.kind not in "iu" or seed.shape not in ((), (0,)):
            raise ValueError("arrays['random_state'] must be a 0-d int or an empty array")
        model = cls(
            n_rounds=int(_scalar(arrays, "n_rounds", "iu")),
            majority_share=float(_scalar(arrays, "majority_share", "f")),
            sampling=str(_scalar(arrays, "sampling", "U")),
            base=base,
            k_neighbors=int(_scalar(arrays, "k_neighbors", "iu")),
            random_state=int(seed[()]) if seed.shape == () else None,
            chance_rounds=str(_scalar(arrays, "chance_rounds", "U")),
        )
        try:
            model._check_params()
        except ValueError as error:
            raise ValueError(f"model arrays: {error}") from None
        classes = _shaped(arrays, "classes_", (2,), "biufU")
        minority = np.asarray(arrays["minority_"])
        if minority.shape != () or minority[()] not in classes:
            raise ValueError("arrays['minority_'] must be a 0-d array holding one of classes_")
        d = int(_scalar(arrays, "n_features_in_", "iu"))
        if d < 1:
            raise ValueError(f"arrays['n_features_in_'] must be >= 1, got {d}")
        alphas = _shaped(arrays, "alphas_", (None,), "f").astype(np.float64)
        T = len(alphas)
        errors = _shaped(arrays, "errors_", (T,), "f").astype(np.float64)
        if base in LINEAR_BASES:
            for key in ("coef", "intercept"):
                if key not in keys:
                    raise ValueError(f"missing key {key!r} in the model arrays (base {base})")
            rounds = {
                "coef": _shaped(arrays, "coef", (T, d), "f").astype(np.float64),
                "intercept": _shaped(arrays, "intercept", (T,), "f").astype(np.float64),
            }
            estimators = [LinearRound(rounds["coef"][i], rounds["intercept"][i]) for i in range(T)]
        else:
            rounds = model._tree_rounds(arrays, keys, T, d)
            estimators = [TreeRound(rounds, i) for i in range(T)]
        model.classes_ = classes.copy()
        model.minority_ = classes[list(classes).index(minority[()])]
        model.n_features_in_ = d
        model.n_discarded_ = int(_scalar(arrays, "n_discarded_", "iu"))
        if "feature_names_in_" in keys:
            names = _shaped(arrays, "feature_names_in_", (d,), "U")
            model.feature_names_in_ = names.astype(object)
        model.alphas_, model.errors_ = alphas.copy(), errors.copy()
        model.estimators_, model.n_rounds_, model._rounds = estimators, T, rounds
        return model

    @staticmethod
    def _tree_rounds(arrays, keys, T, d) -> dict[str, np.ndarray]:
        """The tree arrays of :meth:`from_arrays`, checked so that every walk ends at a
        leaf: children index forward (sklearn numbers depth-first) or are -1 together."""
        names = ("tree_children_left", "tree_children_right", "tree_feature",
                 "tree_threshold", "tree_leaf_sign")  # fmt: skip
        for key in names:
            if key not in keys:
                raise ValueError(f"missing key {key!r} in the model arrays (base tree)")
        width = np.asarray(arrays["tree_children_left"]).shape[-1]
        rounds = {}
        for key in names:
            kind = "f" if key in ("tree_threshold", "tree_leaf_sign") else "iu"
            rounds[key] = _shaped(arrays, key, (T, width), kind)
            rounds[key] = rounds[key].astype(np.float64 if kind == "f" else np.int64)
        if width < 1:
            raise ValueError("arrays['tree_children_left'] must have at least one node")
        left, right = rounds["tree_children_left"], rounds["tree_children_right"]
        own = np.arange(width)[None, :]
        leaf = left == TREE_LEAF
        if not np.array_equal(leaf, right == TREE_LEAF):
            raise ValueError("arrays['tree_children_right'] must be -1 exactly where "
                             "'tree_children_left' is")  # fmt: skip
        for key, child in (("tree_children_left", left), ("tree_children_right", right)):
            if np.any(~leaf & ((child <= own) | (child >= width))):
                raise ValueError(f"arrays[{key!r}] must index later nodes of the same tree")
        feature = rounds["tree_feature"]
        if np.any(~leaf & ((feature < 0) | (feature >= d))):
            raise ValueError(f"arrays['tree_feature'] must be in [0, {d}) at internal nodes")
        # Padding is unreachable; every leaf a walk can end at must vote -1 or +1.
        reachable = np.zeros((len(left), width), dtype=bool)
        reachable[:, 0] = True
        rows = np.arange(len(left))
        for node in range(width):  # children index forward: parents are settled first
            inner = reachable[:, node] & ~leaf[:, node]
            reachable[rows[inner], left[inner, node]] = True
            reachable[rows[inner], right[inner, node]] = True
        if np.any(reachable & leaf & ~np.isin(rounds["tree_leaf_sign"], (-1.0, 1.0))):
            raise ValueError("arrays['tree_leaf_sign'] must be -1 or +1 at reachable leaves")
        return rounds
