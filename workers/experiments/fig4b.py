"""``fig4b``: boosting rounds needed per shared-stump search method (Fig. 4(b), paper 000).

The paper's 2-D toy problem: points uniform in the unit square, 6 random centre points,
a point belongs to class c when it lies within 0.05 of centre c (the nearest when
several), else to the background; the features are the projections
``x cos(alpha) + y sin(alpha)`` onto 60 lines at angles evenly spaced in [0, pi). For
each search method (and no sharing) JointBoost runs up to ``MAX_ROUNDS`` rounds and the
first round at which the mean over the 6 classes of the one-vs-rest test AUC of
``F(x, c)`` reaches 0.95 is recorded; runs that never reach it count as ``MAX_ROUNDS``
and are reported. Averaged over repeats with different seeds.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from sklearn.metrics import roc_auc_score

from models.detection.jointboost import JointBoostClassifier

METHODS = ("exhaustive", "best_first", "naive_best_first", "pair_best_first", "none")
LABELS = {
    "exhaustive": "exhaustive",
    "best_first": "best first",
    "naive_best_first": "naive best first",
    "pair_best_first": "pair best first",
    "none": "no sharing",
}
N_POINTS = 4000
N_TEST = 4000
N_CLASSES = 6
RADIUS = 0.05
N_ANGLES = 60
TARGET_AUC = 0.95
MAX_ROUNDS = 100
N_THRESHOLDS = 400


def toy_problem(rng: np.random.Generator, centres: np.ndarray, n: int):
    """``n`` points uniform in [0, 1]^2, their labels (0 = background, c = within
    ``RADIUS`` of centre c, the nearest if several) and their 60 projections."""
    points = rng.uniform(size=(n, 2))
    dist = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2)
    nearest = np.argmin(dist, axis=1)
    labels = np.where(dist[np.arange(n), nearest] < RADIUS, nearest + 1, 0)
    angles = np.linspace(0.0, np.pi, N_ANGLES, endpoint=False)
    features = points @ np.stack([np.cos(angles), np.sin(angles)])
    return points, labels, features


def mean_auc(F: np.ndarray, labels: np.ndarray) -> float:
    """Mean over the classes present of the one-vs-rest AUC of ``F[:, c - 1]``."""
    aucs = []
    for c in range(1, F.shape[1] + 1):
        positive = labels == c
        if positive.any() and not positive.all():
            aucs.append(roc_auc_score(positive, F[:, c - 1]))
    return float(np.mean(aucs))


def rounds_to_target(model: JointBoostClassifier, X: np.ndarray, labels: np.ndarray):
    """First round (1-based) whose mean test AUC reaches ``TARGET_AUC``, or None; and
    the AUC curve."""
    curve = []
    first = None
    for r, F in enumerate(model.staged_decision_function(X), start=1):
        curve.append(mean_auc(F, labels))
        if first is None and curve[-1] >= TARGET_AUC:
            first = r
    return first, curve


def run(out_dir: Path, reduced: bool) -> dict:
    """Boost every search method on ``10`` (reduced: 3) seeded toy problems, write
    ``fig4b.json`` and ``fig4b.png`` into ``out_dir`` and return the report."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_repeats = 3 if reduced else 10
    rounds = {m: [] for m in METHODS}
    curves = {m: [] for m in METHODS}
    never = {m: 0 for m in METHODS}
    class_counts = []
    for seed in range(n_repeats):
        rng = np.random.default_rng(1000 + seed)
        centres = rng.uniform(size=(N_CLASSES, 2))
        _, y_train, X_train = toy_problem(rng, centres, N_POINTS)
        _, y_test, X_test = toy_problem(rng, centres, N_TEST)
        class_counts.append(np.bincount(y_train, minlength=N_CLASSES + 1).tolist())
        for method in METHODS:
            model = JointBoostClassifier(
                n_rounds=MAX_ROUNDS, n_thresholds=N_THRESHOLDS, search=method
            )
            model.fit(X_train, y_train)
            first, curve = rounds_to_target(model, X_test, y_test)
            if first is None:
                never[method] += 1
                first = MAX_ROUNDS
            rounds[method].append(first)
            curves[method].append(curve)

    summary = {}
    for method in METHODS:
        values = np.array(rounds[method], dtype=float)
        summary[method] = {
            "mean_rounds": float(values.mean()),
            "std_rounds": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
            "rounds": rounds[method],
            "never_reached": never[method],
            "final_mean_auc": float(np.mean([c[-1] for c in curves[method]])),
            "mean_auc_curve": np.mean(curves[method], axis=0).round(5).tolist(),
        }
    report = {
        "experiment": "fig4b",
        "paper": "000, Sec. III-B, Fig. 4(b)",
        "setup": {
            "n_train": N_POINTS,
            "n_test": N_TEST,
            "n_classes": N_CLASSES,
            "radius": RADIUS,
            "n_angles": N_ANGLES,
            "n_thresholds": N_THRESHOLDS,
            "max_rounds": MAX_ROUNDS,
            "target_mean_auc": TARGET_AUC,
            "n_repeats": n_repeats,
            "reduced": reduced,
            "train_class_counts": class_counts,
        },
        "methods": summary,
        "paper_claim": (
            "sharing (any search) needs fewer rounds than no sharing; pair best first "
            "needs the fewest on average; best first is the most stable heuristic"
        ),
    }
    (out_dir / "fig4b.json").write_text(json.dumps(report, indent=1))
    _plot(summary, out_dir / "fig4b.png", n_repeats)
    return report


def _plot(summary: dict, path: Path, n_repeats: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    means = [summary[m]["mean_rounds"] for m in METHODS]
    stds = [summary[m]["std_rounds"] for m in METHODS]
    figure, axis = plt.subplots(figsize=(6.4, 3.8))
    axis.bar(range(len(METHODS)), means, yerr=stds, capsize=4, color="0.6", edgecolor="k")
    axis.set_xticks(range(len(METHODS)), [LABELS[m] for m in METHODS], rotation=15)
    axis.set_ylabel(f"boosting rounds to mean AUC {TARGET_AUC}")
    axis.set_title(f"Fig. 4(b) toy problem ({n_repeats} repeats, mean ± std)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
