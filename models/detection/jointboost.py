"""JointBoost: multiclass GentleBoost with shared regression stumps (Sec. III-B of paper
000, Eqs. 2-5; Torralba, Murphy & Freeman, PAMI 2007).

Labels ``Y`` are integers in ``0..C``: 0 is the background, ``1..C`` the object classes
(or class/view pairs). Internally each example gets ``y_i^c = +1`` when ``Y_i == c`` and
``-1`` otherwise (the background is -1 for every class), and ``C`` weights ``w_i^c``
starting at 1.

At every round a shared stump is fitted for a subset ``S`` of the classes (Eq. 3)::

    f(x, c) = a_S if x_f > theta else b_S    for c in S
    f(x, c) = k^c                            for c not in S

with ``a_S, b_S, k^c`` the weighted least-squares solutions, and the
``(S, f, theta)`` with the smallest error ``J(S)`` (Eq. 2) is added to ``F(x, c)``
(Eq. 4); the weights become ``w_i^c exp(-y_i^c f(x_i, c))`` (Eq. 5). With shrinkage
(``learning_rate`` nu < 1, not in the paper) ``nu * f`` is added and used in Eq. 5.

The error is never computed by refitting: with per-class sums over the examples above
(``A_c = sum w y [x_f > theta]``, ``B_c = sum w [x_f > theta]``) and below
(``A'_c, B'_c``) the threshold, and the per-class totals ``T_c = sum w y``,
``W_c = sum w``::

    J(S) = sum_c W_c - sum_{c not in S} T_c^2 / W_c
           - (sum_S A)^2 / sum_S B - (sum_S A')^2 / sum_S B'

(``y^2 = 1``; an empty side contributes 0). The per-class sums for every feature and
each of the ``n_thresholds`` thresholds (uniform between the feature's training min and
max) come from one sparse product per round: the example -> (feature, threshold bin)
incidence matrix times the ``(w y, w)`` columns, then cumulative sums over the bins.

Subset searches (``search``): ``"exhaustive"`` all ``2^C - 1`` subsets (``C <= 8``);
``"best_first"`` start from the best single class, add the class that gives the lowest
error jointly with the current subset until all classes are in, keep the best subset
on the path; ``"naive_best_first"`` add the single classes in the order of their own
errors, keep the best prefix; ``"pair_best_first"`` best single class and its best
partner (subsets of at most two classes); ``"none"`` single classes only (no sharing).
A subset's error is the smallest over all features and thresholds.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from itertools import combinations

import numpy as np
import scipy.sparse as sp
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_array, check_is_fitted
from threadpoolctl import threadpool_limits

from models.progress import Progress, tracked

SEARCHES = ("exhaustive", "best_first", "naive_best_first", "pair_best_first", "none")
#: Largest number of classes the exhaustive search accepts (255 subsets).
MAX_EXHAUSTIVE_CLASSES = 8
#: Rows of the (feature x threshold, subset) score blocks (bounds the temporary memory).
_BLOCK_ELEMENTS = 1 << 16
#: Denominator standing in for an empty side (its numerator is exactly 0).
_TINY = 1e-300
#: Two threads share the subset scoring (numpy releases the GIL in its loops).
_POOL = ThreadPoolExecutor(max_workers=2)
#: Weights are rescaled (globally, which changes no fit) when they grow past this.
_WEIGHT_RESCALE_AT = 1e100
#: Weights are kept at or above this (Eq. 5 is exact above it).
_WEIGHT_FLOOR = 1e-250


def threshold_grid(X: np.ndarray, n_thresholds: int) -> np.ndarray:
    """``(n_features, n_thresholds)`` thresholds evenly spaced between each feature's
    minimum and maximum in ``X``."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    steps = np.linspace(0.0, 1.0, n_thresholds)
    grid = lo[:, None] + (hi - lo)[:, None] * steps[None, :]
    grid[:, -1] = hi
    return grid


def _bin_indices(X: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``bins[i, f]`` = number of thresholds of feature f strictly below ``X[i, f]``, so
    ``X[i, f] > grid[f, t]`` exactly when ``t < bins[i, f]``."""
    n, n_features = X.shape
    columns = np.asfortranarray(X)
    bins = np.empty((n, n_features), dtype=np.uint16)
    for f in range(n_features):
        bins[:, f] = np.searchsorted(grid[f], columns[:, f], side="left")
    return bins


class _SplitSums:
    """Per-class weighted sums above each threshold, for all features at once.

    The example -> (feature, threshold bin) incidence is a sparse 0/1 matrix, split in
    two feature blocks that two threads multiply at once."""

    def __init__(self, bins: np.ndarray, n_thresholds: int, n_columns: int):
        n, n_features = bins.shape
        width = n_thresholds + 1
        self.n_features, self.n_thresholds, self.width = n_features, n_thresholds, width
        edges = np.linspace(0, n_features, 3).astype(int)
        self.blocks = []
        for f0, f1 in zip(edges[:-1], edges[1:], strict=True):
            nf = int(f1 - f0)
            if nf == 0:
                continue
            cols = (np.arange(nf, dtype=np.int64) * width)[None, :] + bins[:, f0:f1]
            incidence_t = sp.csr_matrix(
                (
                    np.ones(n * nf),
                    cols.ravel().astype(np.int32 if nf * width < 2**31 else np.int64),
                    np.arange(0, n * nf + 1, nf, dtype=np.int64),
                ),
                shape=(n, nf * width),
            )
            del cols
            # Rows = (feature, bin), columns = examples: the product gathers.
            self.blocks.append((int(f0), int(f1), incidence_t.T.tocsr()))
        # Cells with no example above the threshold (t >= the feature's largest bin).
        top = bins.max(axis=0).astype(np.int64)
        t = np.arange(n_thresholds)
        self.empty = np.flatnonzero((t[None, :] >= top[:, None]).ravel())
        self.out = np.empty((n_features, n_thresholds, n_columns))

    def above(self, columns: np.ndarray) -> np.ndarray:
        """``(n_features * n_thresholds, k)`` sums of ``columns`` (n, k) over the examples
        above each threshold (exact zeros when no example is above); a reused buffer."""
        k = columns.shape[1]

        def work(block):
            f0, f1, incidence = block
            hist = np.asarray(incidence @ columns).reshape(f1 - f0, self.width, k)
            # Reverse cumulative sum over the bins; threshold t keeps bins t+1..T.
            np.cumsum(hist[:, :0:-1], axis=1, out=self.out[f0:f1, ::-1])

        list(_POOL.map(work, self.blocks))
        return self.out.reshape(-1, k)


class _RoundStats:
    """The sums of one round and the best stump of any set of subsets."""

    def __init__(self, sums: _SplitSums, w: np.ndarray, y: np.ndarray):
        n_classes = w.shape[1]
        self.n_classes = n_classes
        wy = w * y
        # Columns: sum w y above (one per class), then sum w above.
        self.above = sums.above(np.concatenate([wy, w], axis=1))
        # No example above the threshold: every class sum is exactly 0 there; a tiny
        # denominator makes that side's gain 0 / tiny = 0 without a branch.
        self.above[sums.empty, n_classes:] = _TINY
        self.T = wy.sum(axis=0)  # sum_i w y per class
        self.W = w.sum(axis=0)  # sum_i w per class
        self.K = self.T**2 / self.W  # constant-only fit per class
        self.constant = float(self.W.sum() - self.K.sum())

    def best(self, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each subset (a column of the boolean ``(C, m)`` ``masks``): the error
        ``J`` of its best stump and the flat (feature, threshold) index of that stump."""
        c, m = masks.shape
        mk = masks.astype(np.float64)
        t_s, w_s, k_s = self.T @ mk, self.W @ mk, self.K @ mk
        n_cells = self.above.shape[0]
        step = max(1, _BLOCK_ELEMENTS // m)
        starts = list(range(0, n_cells, step))
        halves = [starts[: len(starts) // 2], starts[len(starts) // 2 :]]
        cols = np.arange(m)

        def scan(block_starts):
            best_r = np.full(m, -np.inf)
            best_idx = np.zeros(m, dtype=np.int64)
            for start in block_starts:
                stop = min(n_cells, start + step)
                block = self.above[start:stop]
                sa = block[:, :c] @ mk
                sb = block[:, c:] @ mk  # > 0: empty cells hold _TINY
                r = sa * sa
                r /= sb
                sa = np.subtract(t_s, sa, out=sa)
                sb = np.subtract(w_s, sb, out=sb)
                np.maximum(sb, _TINY, out=sb)
                sa *= sa
                sa /= sb
                r += sa
                idx = np.argmax(r, axis=0)
                val = r[idx, cols]
                better = val > best_r
                best_r[better] = val[better]
                best_idx[better] = idx[better] + start
            return best_r, best_idx

        if n_cells * m >= 4 * _BLOCK_ELEMENTS:
            parts = list(_POOL.map(scan, halves))
        else:
            parts = [scan(starts)]
        best_r, best_idx = parts[0]
        for other_r, other_idx in parts[1:]:
            better = other_r > best_r  # ties keep the earlier cell
            best_r = np.where(better, other_r, best_r)
            best_idx = np.where(better, other_idx, best_idx)
        return self.constant - (best_r - k_s), best_idx

    def stump(self, mask: np.ndarray, cell: int) -> tuple[float, float, np.ndarray]:
        """``a_S, b_S`` of the subset ``mask`` at flat cell ``cell``, and ``k`` (C,)."""
        c = self.n_classes
        sa, sb = self.above[cell, :c][mask].sum(), self.above[cell, c:][mask].sum()
        sb = 0.0 if sb <= mask.sum() * _TINY else sb
        sa_below = self.T[mask].sum() - sa
        sb_below = self.W[mask].sum() - sb
        a = sa / sb if sb > 0 else 0.0
        b = sa_below / sb_below if sb_below > 0 else 0.0
        return float(a), float(b), self.T / self.W


def _masks_from_sets(sets: list[tuple[int, ...]], n_classes: int) -> np.ndarray:
    masks = np.zeros((n_classes, len(sets)), dtype=bool)
    for j, s in enumerate(sets):
        masks[list(s), j] = True
    return masks


def _search(stats: _RoundStats, n_classes: int, search: str):
    """The (subset tuple, flat cell, J) the ``search`` method picks."""

    def evaluate(sets):
        errs, cells = stats.best(_masks_from_sets(sets, n_classes))
        return errs, cells

    if search == "exhaustive":
        sets = [s for k in range(1, n_classes + 1) for s in combinations(range(n_classes), k)]
        errs, cells = evaluate(sets)
        j = int(np.argmin(errs))
        return sets[j], int(cells[j]), float(errs[j])

    singles = [(c,) for c in range(n_classes)]
    errs, cells = evaluate(singles)
    j = int(np.argmin(errs))
    best = (singles[j], int(cells[j]), float(errs[j]))
    if search == "none" or n_classes == 1:
        return best
    if search == "naive_best_first":
        order = np.argsort(errs, kind="stable")
        prefixes = [tuple(sorted(order[: k + 1].tolist())) for k in range(1, n_classes)]
        p_errs, p_cells = evaluate(prefixes)
        j = int(np.argmin(p_errs))
        if p_errs[j] < best[2]:
            best = (prefixes[j], int(p_cells[j]), float(p_errs[j]))
        return best
    # best_first / pair_best_first: grow the current subset by its best partner.
    max_size = 2 if search == "pair_best_first" else n_classes
    current = best[0]
    while len(current) < max_size:
        grown = [tuple(sorted((*current, c))) for c in range(n_classes) if c not in current]
        g_errs, g_cells = evaluate(grown)
        j = int(np.argmin(g_errs))
        current = grown[j]
        if g_errs[j] < best[2]:
            best = (current, int(g_cells[j]), float(g_errs[j]))
    return best


class JointBoostClassifier(BaseEstimator):
    """Multiclass GentleBoost with shared regression stumps (JointBoost).

    Parameters
    ----------
    n_rounds : boosting rounds (one shared stump each).
    n_thresholds : candidate thresholds per feature, evenly spaced between the
        feature's training minimum and maximum.
    search : subset search, one of ``SEARCHES`` (see the module docstring).
    learning_rate : shrinkage ``nu`` in (0, 1]: each round adds ``nu * f(x, c)`` to
        ``F`` and updates the weights with it (Friedman's shrinkage; 1 = the paper's
        JointBoost). Smaller values need more rounds and generalise better.
    random_state : accepted for the scikit-learn interface; the fit is deterministic
        (ties go to the first subset / feature / threshold).

    Fitted attributes
    -----------------
    n_classes_ (C), classes_ (``0..C``), n_features_in_, and per round ``r``:
    features_[r], thresholds_[r], a_[r], b_[r], subsets_[r] (boolean (C,) over the
    classes 1..C), k_[r] ((C,) the class constants; only the entries outside the subset
    are used; ``a_``, ``b_``, ``k_`` include the learning rate), errors_[r] (the
    training error J of Eq. 2 of the chosen stump, before shrinkage); and
    weights_ (n_samples, C), the training weights after the last round (Eq. 5; divided
    by a common factor past 1e100 and floored at 1e-250, neither of which changes a fit).
    Column ``c - 1`` of every (n, C) array belongs to class label ``c``.
    """

    def __init__(
        self,
        n_rounds=150,
        n_thresholds=400,
        search="exhaustive",
        learning_rate=1.0,
        random_state=None,
    ):
        self.n_rounds = n_rounds
        self.n_thresholds = n_thresholds
        self.search = search
        self.learning_rate = learning_rate
        self.random_state = random_state

    # -- fitting --------------------------------------------------------------------
    def _check_params(self, n_classes: int) -> None:
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")
        if int(self.n_rounds) < 0:
            raise ValueError(f"n_rounds must be >= 0, got {self.n_rounds}")
        if not 0 < float(self.learning_rate) <= 1:
            raise ValueError(f"learning_rate must be in (0, 1], got {self.learning_rate}")
        if not 1 <= int(self.n_thresholds) < 2**16 - 1:
            raise ValueError(f"n_thresholds must be in 1..65534, got {self.n_thresholds}")
        if self.search == "exhaustive" and n_classes > MAX_EXHAUSTIVE_CLASSES:
            raise ValueError(
                f"exhaustive search over {n_classes} classes means {2**n_classes - 1} "
                f"subsets per round; it is limited to {MAX_EXHAUSTIVE_CLASSES} classes, "
                "use search='best_first' (or another heuristic) instead"
            )

    # The feature blocks already run on a thread pool; BLAS threads on top of it made a
    # fit 30 % slower on 2 cores (the same stumps either way).
    @threadpool_limits.wrap(limits=1, user_api="blas")
    def fit(self, X, Y, progress: Progress | None = None):
        """Boost ``n_rounds`` shared stumps. ``X`` (n_samples, n_features) floats, ``Y``
        (n_samples,) integer labels in 0..C (0 = background); ``progress``
        (:data:`models.progress.Progress`) hears of each round. Returns ``self``. BLAS
        runs on one thread meanwhile."""
        X = check_array(X, dtype=np.float64)
        Y = np.asarray(Y)
        if Y.ndim != 1 or Y.shape[0] != X.shape[0]:
            raise ValueError(f"Y must have shape ({X.shape[0]},), got {Y.shape}")
        if Y.size and not np.issubdtype(Y.dtype, np.integer):
            if not np.all(np.equal(np.mod(Y, 1), 0)):
                raise ValueError("Y must hold integer labels 0..C (0 = background)")
        Y = Y.astype(np.int64)
        if Y.size == 0 or Y.min() < 0:
            raise ValueError("Y must hold integer labels 0..C (0 = background), none < 0")
        n_classes = int(Y.max())
        if n_classes < 1:
            raise ValueError("Y has no object class (every label is 0 = background)")
        self._check_params(n_classes)
        n_rounds, n_thr = int(self.n_rounds), int(self.n_thresholds)
        nu = float(self.learning_rate)

        grid = threshold_grid(X, n_thr)
        sums = _SplitSums(_bin_indices(X, grid), n_thr, 2 * n_classes)
        y = np.where(Y[:, None] == np.arange(1, n_classes + 1)[None, :], 1.0, -1.0)
        w = np.ones_like(y)

        feats = np.zeros(n_rounds, dtype=np.int64)
        thrs = np.zeros(n_rounds)
        a_s, b_s = np.zeros(n_rounds), np.zeros(n_rounds)
        subsets = np.zeros((n_rounds, n_classes), dtype=bool)
        ks = np.zeros((n_rounds, n_classes))
        errors = np.zeros(n_rounds)
        for r in tracked(range(n_rounds), progress, "boosting"):
            stats = _RoundStats(sums, w, y)
            subset, cell, err = _search(stats, n_classes, self.search)
            mask = np.zeros(n_classes, dtype=bool)
            mask[list(subset)] = True
            f, t = divmod(cell, n_thr)
            a, b, k = stats.stump(mask, cell)
            a, b, k = nu * a, nu * b, nu * k  # exact for nu = 1
            feats[r], thrs[r], a_s[r], b_s[r] = f, grid[f, t], a, b
            subsets[r], ks[r], errors[r] = mask, k, err
            h = _stump_values(X[:, f] > grid[f, t], a, b, mask, k)
            w *= np.exp(-y * h)  # Eq. (5)
            if w.max() > _WEIGHT_RESCALE_AT:
                w /= w.max()
            np.maximum(w, _WEIGHT_FLOOR, out=w)  # never 0: keeps every ratio defined

        self.n_classes_ = n_classes
        self.classes_ = np.arange(n_classes + 1)
        self.n_features_in_ = X.shape[1]
        self.features_, self.thresholds_ = feats, thrs
        self.a_, self.b_, self.subsets_, self.k_ = a_s, b_s, subsets, ks
        self.errors_ = errors
        self.weights_ = w
        return self

    # -- prediction -----------------------------------------------------------------
    def _check_X(self, X) -> np.ndarray:
        check_is_fitted(self, "features_")
        X = check_array(X, dtype=np.float64)
        if X.shape[1] != self.n_features_in_:
            raise ValueError(
                f"X has {X.shape[1]} features, the classifier was fitted on {self.n_features_in_}"
            )
        return X

    def _staged(self, X: np.ndarray, columns: np.ndarray) -> Iterator[np.ndarray]:
        F = np.zeros((X.shape[0], self.n_classes_))
        for r in range(len(self.features_)):
            gt = X[:, columns[r]] > self.thresholds_[r]
            F += _stump_values(gt, self.a_[r], self.b_[r], self.subsets_[r], self.k_[r])
            yield F

    def staged_decision_function(self, X) -> Iterator[np.ndarray]:
        """``F(x, c)`` (n_samples, C) after each round (a fresh array per round)."""
        X = self._check_X(X)
        for F in self._staged(X, self.features_):
            yield F.copy()

    def decision_function(self, X) -> np.ndarray:
        """``F(x, c)`` (n_samples, C); column ``c - 1`` scores class ``c``."""
        X = self._check_X(X)
        return _last(self._staged(X, self.features_), X.shape[0], self.n_classes_)

    def decision_function_selected(self, X_selected) -> np.ndarray:
        """As ``decision_function`` from only the columns ``selected_features_`` (in that
        order), so a detector computes just the features the classifier uses."""
        check_is_fitted(self, "features_")
        selected = self.selected_features_
        X_selected = check_array(X_selected, dtype=np.float64)
        if X_selected.shape[1] != len(selected):
            raise ValueError(
                f"X_selected has {X_selected.shape[1]} columns, expected {len(selected)}"
            )
        position = {f: j for j, f in enumerate(selected.tolist())}
        columns = np.array([position[f] for f in self.features_.tolist()], dtype=np.int64)
        staged = self._staged(X_selected, columns)
        return _last(staged, X_selected.shape[0], self.n_classes_)

    def predict(self, X) -> np.ndarray:
        """The class ``1..C`` with the largest ``F(x, c)``, or 0 when every F < 0."""
        F = self.decision_function(X)
        labels = np.argmax(F, axis=1) + 1
        labels[np.all(F < 0, axis=1)] = 0
        return labels

    # -- introspection --------------------------------------------------------------
    @property
    def shared_features_(self) -> list[tuple[int, list[int]]]:
        """Per round: (feature index, the class labels 1..C sharing its stump)."""
        check_is_fitted(self, "features_")
        return [
            (int(f), (np.flatnonzero(m) + 1).tolist())
            for f, m in zip(self.features_, self.subsets_, strict=True)
        ]

    @property
    def max_decision_(self) -> np.ndarray:
        """``(C,)``: the highest ``F(x, c)`` any ``x`` can get - per round the larger of
        its stump's two values for the classes sharing it, ``k^c`` for the others."""
        check_is_fitted(self, "features_")
        subsets = np.asarray(self.subsets_, dtype=bool).reshape(-1, self.n_classes_)
        larger = np.maximum(self.a_, self.b_)[:, None]
        return np.where(subsets, larger, np.reshape(self.k_, subsets.shape)).sum(axis=0)

    @property
    def selected_features_(self) -> np.ndarray:
        """The distinct feature indices used, in the order they were first picked."""
        check_is_fitted(self, "features_")
        _, first = np.unique(self.features_, return_index=True)
        return self.features_[np.sort(first)]

    @classmethod
    def averaged(cls, models: Sequence[JointBoostClassifier]) -> JointBoostClassifier:
        """One classifier whose ``F(x, c)`` is the mean of the fitted ``models``' (an
        ensemble; same labels) on their feature sets laid end to end, in order: model
        ``i``'s feature ``j`` becomes ``j`` plus the features of the models before it.
        Their rounds follow each other, each stump's ``a``, ``b`` and ``k`` divided by
        the number of models; ``n_rounds`` is the total, the other parameters model 0's."""
        if not models:
            raise ValueError("averaging needs at least one model")
        arrays = [model.to_arrays() for model in models]
        n_labels = {int(a["n_classes"]) for a in arrays}
        if len(n_labels) > 1:
            raise ValueError(f"models with different label counts {sorted(n_labels)}")
        widths = [int(a["n_features_in"]) for a in arrays]
        offsets = np.cumsum([0, *widths[:-1]])
        out = dict(arrays[0])
        out["features"] = np.concatenate(
            [a["features"] + offset for a, offset in zip(arrays, offsets, strict=True)]
        )
        for key in ("thresholds", "subsets", "errors"):
            out[key] = np.concatenate([a[key] for a in arrays])
        for key in ("a", "b", "k"):
            out[key] = np.concatenate([a[key] for a in arrays]) / len(models)
        out["n_features_in"] = np.array(sum(widths))
        out["n_rounds"] = np.array(len(out["features"]))
        return cls.from_arrays(out)

    # -- persistence (no pickle) ----------------------------------------------------
    _ARRAY_KEYS = ("features_", "thresholds_", "a_", "b_", "subsets_", "k_", "errors_")

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The parameters and the fitted model as plain numpy arrays (for ``np.savez``)."""
        check_is_fitted(self, "features_")
        out = {key.rstrip("_"): np.array(getattr(self, key)) for key in self._ARRAY_KEYS}
        out["n_classes"] = np.array(self.n_classes_)
        out["n_features_in"] = np.array(self.n_features_in_)
        out["n_rounds"] = np.array(int(self.n_rounds))
        out["n_thresholds"] = np.array(int(self.n_thresholds))
        out["search"] = np.array(str(self.search))
        out["learning_rate"] = np.array(float(self.learning_rate))
        return out

    @classmethod
    def from_arrays(cls, arrays) -> JointBoostClassifier:
        """The classifier saved by ``to_arrays`` (a dict or an ``np.load`` result)."""
        model = cls(
            n_rounds=int(arrays["n_rounds"]),
            n_thresholds=int(arrays["n_thresholds"]),
            search=str(arrays["search"]),
            # Archives before the learning rate existed were fitted with nu = 1.
            learning_rate=float(arrays["learning_rate"]) if "learning_rate" in arrays else 1.0,
        )
        model.n_classes_ = int(arrays["n_classes"])
        model.classes_ = np.arange(model.n_classes_ + 1)
        model.n_features_in_ = int(arrays["n_features_in"])
        model.features_ = np.asarray(arrays["features"], dtype=np.int64)
        model.thresholds_ = np.asarray(arrays["thresholds"], dtype=np.float64)
        model.a_ = np.asarray(arrays["a"], dtype=np.float64)
        model.b_ = np.asarray(arrays["b"], dtype=np.float64)
        model.subsets_ = np.asarray(arrays["subsets"], dtype=bool).reshape(
            len(model.features_), model.n_classes_
        )
        model.k_ = np.asarray(arrays["k"], dtype=np.float64).reshape(model.subsets_.shape)
        model.errors_ = np.asarray(arrays["errors"], dtype=np.float64)
        return model


def _stump_values(gt: np.ndarray, a: float, b: float, mask: np.ndarray, k: np.ndarray):
    """``f(x, c)`` of Eq. (3) for all examples: (n, C)."""
    shared = np.where(gt, a, b)[:, None]
    return np.where(mask[None, :], shared, k[None, :])


def _last(staged: Iterator[np.ndarray], n: int, n_classes: int) -> np.ndarray:
    """The final ``F`` of a staged sum (zeros without rounds)."""
    final = np.zeros((n, n_classes))
    for final in staged:  # noqa: B007 - only the last stage is wanted
        pass
    return final
