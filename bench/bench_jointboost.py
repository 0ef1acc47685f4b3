"""JointBoost training at the size of paper 000's experiments, next to scikit-learn's
HistGradientBoostingClassifier on the same matrix.

    .venv/bin/python bench/bench_jointboost.py [--no-write] [--rounds 150]

150 rounds, exhaustive search, 4 classes, 2400 features, 400 thresholds, 9000 examples
(synthetic: each class lifts a few random features). Writes section "jointboost" of
docs/PERFORMANCE.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import roc_auc_score

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, update_section  # noqa: E402

from models.detection.jointboost import JointBoostClassifier  # noqa: E402

TARGET_S = 60.0


N_FEATURES, N_CLASSES = 2400, 4
#: Which features each class lifts: 10 of its own and a prefix of 20 shared ones.
_SIGNATURE = np.random.default_rng(42)
OWN = [_SIGNATURE.choice(N_FEATURES, 10, replace=False) for _ in range(N_CLASSES)]
SHARED = _SIGNATURE.choice(N_FEATURES, 20, replace=False)


def problem(rng, n=9000):
    """Examples of the fixed class signatures: 70 % background, features N(0, 1) with
    each class's own features lifted by 1.5 and a growing prefix of shared ones by 1."""
    y = rng.choice(N_CLASSES + 1, size=n, p=[0.7] + [0.3 / N_CLASSES] * N_CLASSES)
    X = rng.normal(size=(n, N_FEATURES)).astype(np.float32)
    for c in range(1, N_CLASSES + 1):
        X[np.ix_(y == c, OWN[c - 1])] += 1.5
        X[np.ix_(y == c, SHARED[: 5 * c])] += 1.0  # features shared by several classes
    return X, y


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=150)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    X, y = problem(rng)
    X_test, y_test = problem(np.random.default_rng(1))
    start = time.perf_counter()
    model = JointBoostClassifier(n_rounds=args.rounds, n_thresholds=400).fit(X, y)
    ours_s = time.perf_counter() - start
    F = model.decision_function(X_test)
    ours_auc = np.mean([roc_auc_score(y_test == c, F[:, c - 1]) for c in range(1, 5)])
    start = time.perf_counter()
    peer = HistGradientBoostingClassifier(max_iter=args.rounds, random_state=0).fit(X, y)
    peer_s = time.perf_counter() - start
    P = peer.predict_proba(X_test)
    peer_auc = np.mean([roc_auc_score(y_test == c, P[:, c]) for c in range(1, 5)])
    used = len(model.selected_features_)
    markdown = "\n".join(
        [
            "## JointBoost training",
            "",
            f"Machine: {machine()}. `bench/bench_jointboost.py`, one run each: {len(y)} examples x "
            f"{X.shape[1]} features, 4 classes + background, {args.rounds} rounds.",
            "",
            "| model | fit s | mean one-vs-rest test AUC | features needed at detection |",
            "|---|---|---|---|",
            f"| JointBoost, exhaustive search, 400 thresholds | {ours_s:.1f} | "
            f"{ours_auc:.4f} | {used} |",
            f"| scikit-learn HistGradientBoostingClassifier, {args.rounds} iterations | "
            f"{peer_s:.1f} | {peer_auc:.4f} | any of {X.shape[1]} (one tree per class "
            "and round, each splitting on its own features) |",
            "",
            f"Target (issue 4): <= {TARGET_S:.0f} s (aim 20 s): {ours_s:.1f} s.",
        ]
    )
    print(markdown)
    if not args.no_write:
        update_section("jointboost", markdown)
    return 0 if ours_s <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
