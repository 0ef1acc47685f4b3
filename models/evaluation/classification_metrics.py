"""Classifier evaluation of paper 000: repeated stratified holdout, ROC, AUC.

The paper evaluates its boosted classifiers with a stratified holdout repeated ten
times (30 % of the examples for training, 70 % for testing) and draws the ROC averaged
over the repeats. :func:`mean_roc` averages "vertically": each repeat's ROC is
interpolated linearly onto a common false-positive-rate grid and the true-positive
rates are averaged. At a vertical step of a ROC (several positives at one FPR) the
interpolant takes the upper value, so the curve is right-continuous.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import StratifiedShuffleSplit


def stratified_holdout(
    y,
    train_fraction: float = 0.3,
    n_repeats: int = 10,
    random_state: int | np.random.Generator | None = None,
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield ``n_repeats`` ``(train_idx, test_idx)`` splits preserving class proportions.

    Each split puts ``train_fraction`` of every class (rounded as in
    :class:`sklearn.model_selection.StratifiedShuffleSplit`) in the train part and the rest
    in the test part; indices are sorted. The same ``random_state`` gives the same splits.
    """
    y = np.asarray(y)
    if not 0.0 < train_fraction < 1.0:
        raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction}")
    if isinstance(random_state, np.random.Generator):
        random_state = int(random_state.integers(2**31 - 1))
    splitter = StratifiedShuffleSplit(
        n_splits=int(n_repeats), train_size=float(train_fraction), random_state=random_state
    )
    for train, test in splitter.split(np.zeros((y.shape[0], 1)), y):
        yield np.sort(train), np.sort(test)


def _binary(y_true, pos_label) -> np.ndarray:
    y = np.asarray(y_true).reshape(-1)
    if pos_label is None:
        values = np.unique(y)
        if not np.all(np.isin(values, [0, 1])):
            raise ValueError(f"y_true must be binary 0/1 or bool, got values {values[:5]}")
        return y.astype(bool)
    return y == pos_label


def roc_curve(y_true, scores, pos_label=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(fpr, tpr, thresholds)``: one point per distinct score plus the origin.

    ``thresholds[0] = +inf`` (nothing predicted positive); point ``k`` predicts positive
    every example with score >= ``thresholds[k]``.
    """
    pos = _binary(y_true, pos_label)
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if s.shape != pos.shape:
        raise ValueError(f"{pos.shape[0]} labels but {s.shape[0]} scores")
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    if n_pos == 0 or n_neg == 0:
        raise ValueError("ROC needs at least one positive and one negative example")
    order = np.argsort(-s, kind="stable")
    s, pos = s[order], pos[order]
    last = np.flatnonzero(np.r_[s[1:] != s[:-1], True])
    tp = np.cumsum(pos)[last]
    fp = np.cumsum(~pos)[last]
    fpr = np.r_[0.0, fp / n_neg]
    tpr = np.r_[0.0, tp / n_pos]
    return fpr, tpr, np.r_[np.inf, s[last]]


def auc(y_true, scores, pos_label=None) -> float:
    """Area under the ROC (trapezoids; ties count one half, as Mann-Whitney U)."""
    fpr, tpr, _ = roc_curve(y_true, scores, pos_label)
    return float(np.trapezoid(tpr, fpr))


def interpolate_roc(fpr, tpr, grid) -> np.ndarray:
    """TPR of the piecewise-linear ROC ``(fpr, tpr)`` at each ``grid`` FPR.

    ``fpr`` must be non-decreasing; at repeated FPR values (vertical steps) the highest
    TPR is used.
    """
    fpr = np.asarray(fpr, dtype=np.float64)
    tpr = np.asarray(tpr, dtype=np.float64)
    g = np.asarray(grid, dtype=np.float64)
    i = np.clip(np.searchsorted(fpr, g, side="right") - 1, 0, fpr.size - 1)
    j = np.minimum(i + 1, fpr.size - 1)
    dx = fpr[j] - fpr[i]
    t = np.zeros_like(g)
    np.divide(g - fpr[i], dx, out=t, where=dx > 0)
    t = np.clip(t, 0.0, 1.0)
    return tpr[i] + t * (tpr[j] - tpr[i])


@dataclass(frozen=True)
class MeanRoc:
    """ROC averaged over repeats on the FPR grid ``fpr``.

    ``auc``: area under the mean curve (trapezoids on the grid); ``auc_mean`` /
    ``auc_std``: mean / standard deviation of the exact per-repeat AUCs.
    """

    fpr: np.ndarray
    tpr: np.ndarray
    tpr_std: np.ndarray
    auc: float
    auc_mean: float
    auc_std: float
    n_repeats: int


def mean_roc(
    y_true_list: Sequence,
    scores_list: Sequence,
    grid=None,
    pos_label=None,
) -> MeanRoc:
    """Average the ROC of several repeats (e.g. holdout test folds) on a common FPR grid.

    ``grid`` defaults to 1001 evenly spaced FPR values in [0, 1]; it is sorted and must
    lie within [0, 1].
    """
    if len(y_true_list) != len(scores_list) or not len(y_true_list):
        raise ValueError("need the same, non-zero number of label and score arrays")
    g = np.linspace(0.0, 1.0, 1001) if grid is None else np.sort(np.asarray(grid, float))
    if g.size == 0 or g[0] < 0.0 or g[-1] > 1.0:
        raise ValueError("grid must be non-empty and within [0, 1]")
    tprs, aucs = [], []
    for y, s in zip(y_true_list, scores_list, strict=True):
        fpr, tpr, _ = roc_curve(y, s, pos_label)
        tprs.append(interpolate_roc(fpr, tpr, g))
        aucs.append(float(np.trapezoid(tpr, fpr)))
    stack = np.vstack(tprs)
    mean_tpr = stack.mean(axis=0)
    return MeanRoc(
        fpr=g,
        tpr=mean_tpr,
        tpr_std=stack.std(axis=0),
        auc=float(np.trapezoid(mean_tpr, g)),
        auc_mean=float(np.mean(aucs)),
        auc_std=float(np.std(aucs)),
        n_repeats=len(aucs),
    )
