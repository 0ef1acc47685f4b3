"""RUS-SMOTEboost (paper 000, Algorithm 1) at the size of the paper's reclassifiers, and
next to imbalanced-learn's ensembles on real imbalanced data that ships with
scikit-learn, in one run.

    .venv/bin/python bench/bench_reclassify_boosting.py [--quick] [--no-write]

(a) "reclassify-fit": 300 rounds, logistic-regression base, M = 0.8, on a synthetic
    HOG-LBP-like problem: 150 positives, 2850 negatives (5 %), 400 non-negative features
    in [0, 0.5] (Beta(2, 8) * 0.6, clipped; the background is a mixture of 12 "texture"
    clusters, each lifting 40 features of its own and a growing part of the object's 40).
    BLAS is held to one thread (threadpoolctl). Timed: the fit with each
    ``chance_rounds`` rule (stop at the first round with eps >= 0.5 as AdaBoost.M1;
    reset the weights, the default; keep every round, Algorithm 1 as printed, which
    always fits all 300 rounds: what the 30 s target is about), and
    ``decision_function`` on 100 rows of the 300-round model (target 20 ms). Exits 1
    when a target is missed.
(b) "imbalanced-peers": digits 3, 8 and 9 one-vs-rest (``load_digits``, ~10 %
    positives each) and ``load_breast_cancer`` with the malignant class subsampled
    (seed 0) to 19 of 376 examples (5 %). Stratified 30 % train / 70 % test holdout
    (paper 000's protocol) repeated 10 times (seeds 0..9; 3 with ``--quick``, digit 3 and
    breast cancer only). Every model gets the same StandardScaler in front. Reported:
    mean (std) test AUC and mean fit seconds, BLAS on one thread, ``n_jobs=1``.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, median_ms, update_section  # noqa: E402

from models.reclassify.boosting import RUSSMOTEBoostClassifier  # noqa: E402

FIT_TARGET_S = 30.0
DECISION_TARGET_MS = 20.0
N_POS, N_NEG, N_FEATURES, N_CLUSTERS, LIFT = 150, 2850, 400, 12, 0.03

#: The fixed object signature and background textures of the synthetic problem.
_SIGNATURE = np.random.default_rng(42)
OBJECT = _SIGNATURE.choice(N_FEATURES, 40, replace=False)
TEXTURES = [_SIGNATURE.choice(N_FEATURES, 40, replace=False) for _ in range(N_CLUSTERS)]


def hog_lbp_like(rng, n_pos=N_POS, n_neg=N_NEG):
    """``(X, y)``: ``n_pos`` objects (label 1) then ``n_neg`` background windows."""
    X = rng.beta(2.0, 8.0, size=(n_pos + n_neg, N_FEATURES)) * 0.6
    y = np.r_[np.ones(n_pos, int), np.zeros(n_neg, int)]
    X[:n_pos, OBJECT] += LIFT * rng.uniform(0.3, 1.0, (n_pos, len(OBJECT)))
    cluster = rng.integers(0, N_CLUSTERS, n_neg)
    for c, texture in enumerate(TEXTURES):
        rows = n_pos + np.flatnonzero(cluster == c)
        shared = OBJECT[: 20 * c // N_CLUSTERS]  # later textures look more like objects
        X[np.ix_(rows, texture)] += LIFT * rng.uniform(0.3, 1.0, (len(rows), len(texture)))
        X[np.ix_(rows, shared)] += LIFT * rng.uniform(0.3, 1.0, (len(rows), len(shared)))
    return np.clip(X, 0.0, 0.5), y


def fit_section() -> tuple[str, bool]:
    from sklearn.metrics import roc_auc_score

    X, y = hog_lbp_like(np.random.default_rng(0))
    X_test, y_test = hog_lbp_like(np.random.default_rng(1))
    rows = []
    with threadpool_limits(limits=1):
        for label, chance in (
            ('`chance_rounds="stop"` (stops at eps >= 0.5)', "stop"),
            ('`chance_rounds="reset"` (restarts the weights)', "reset"),
            ('`chance_rounds="keep"` (Algorithm 1 as printed)', "keep"),
        ):
            model = RUSSMOTEBoostClassifier(
                n_rounds=300,
                majority_share=0.8,
                base="logistic",
                random_state=0,
                chance_rounds=chance,
            )
            start = time.perf_counter()
            model.fit(X, y)
            seconds = time.perf_counter() - start
            auc = roc_auc_score(y_test, model.decision_function(X_test))
            rows.append((label, model, seconds, auc))
        full = rows[-1][1]  # "keep": all 300 rounds
        decision_ms = median_ms(lambda: full.decision_function(X_test[:100]), repeats=50)
        accept_ms, n_features = reclassify_boxes_ms()
    fit_s = rows[-1][2]
    ok = fit_s <= FIT_TARGET_S and accept_ms <= DECISION_TARGET_MS
    lines = [
        "## RUS-SMOTEboost training (reclassifier size)",
        "",
        f"Machine: {machine()}. `bench/bench_reclassify_boosting.py`, BLAS limited to one "
        f"thread: {N_POS} positives + {N_NEG} negatives x {N_FEATURES} HOG-LBP-like "
        "features in [0, 0.5] (synthetic, see the script), logistic-regression base "
        "(lbfgs, scikit-learn defaults, a fresh fit every round), M = 0.8, T = 300; test "
        "AUC on a second draw of the same problem.",
        "",
        "| fit | rounds kept | rounds discarded | fit s | test AUC |",
        "|---|---|---|---|---|",
    ]
    for label, model, seconds, auc in rows:
        lines.append(
            f"| {label} | {model.n_rounds_} | {model.n_discarded_} | {seconds:.2f} | {auc:.4f} |"
        )
    lines += [
        "",
        f"Target: 300 rounds in <= {FIT_TARGET_S:.0f} s: {fit_s:.1f} s. "
        f"`decision_function` on 100 rows of the 300-round model: {decision_ms:.2f} ms "
        "(one `X @ W.T`, signs, `@ alphas`). Reclassifying 100 boxes of a 361 x 361 "
        "image end to end (`Reclassifier.accepts`: `window_stack` to 32 x 32, "
        f"HOG-LBP + cell means, {n_features} features, a 300-round model): "
        f"{accept_ms:.1f} ms (target <= {DECISION_TARGET_MS:.0f} ms).",
        "",
        f'With `chance_rounds="stop"` only {rows[0][1].n_rounds_} rounds are kept: '
        "Algorithm 1 fits each base learner unweighted on a balanced resample, so the "
        "boosting weights reach it only through which negatives are drawn, and the "
        "weighted error soon reaches 0.5, where AdaBoost.M1 stops. The default "
        '`"reset"` restarts the weights instead and goes on. The target is timed on '
        '`"keep"`, which always fits all 300 rounds (Algorithm 1 as printed: no stop; '
        "rounds past eps = 0.5 get alpha <= 0).",
    ]
    return "\n".join(lines), ok


def reclassify_boxes_ms() -> tuple[float, int]:
    """Median ms of ``Reclassifier.accepts`` on 100 boxes of a smooth random 361 x 361
    BA-like image, with a 300-round ("keep") model fitted on windows of that image."""
    import cv2

    from models.reclassify.cascade import Reclassifier
    from models.reclassify.features import window_features, window_stack

    rng = np.random.default_rng(5)
    noise = rng.uniform(0.0, np.pi, (361, 361)).astype(np.float32)
    image = cv2.GaussianBlur(noise, (0, 0), 2.0)

    def boxes(n):
        size = rng.uniform(15, 90, (n, 2))
        corner = rng.uniform(0, 361 - size)
        return np.concatenate([corner, corner + size], axis=1)

    X = window_features(window_stack(image, boxes(3000), (32, 32)), "hog_lbp_means")
    y = (rng.random(3000) < 0.05).astype(int)
    model = RUSSMOTEBoostClassifier(n_rounds=300, random_state=0, chance_rounds="keep")
    reclassifier = Reclassifier((32, 32), model.fit(X, y), np.inf, "hog_lbp_means")
    probe = boxes(100)
    return median_ms(lambda: reclassifier.accepts(image, probe), repeats=30), X.shape[1]


def datasets(quick: bool):
    from sklearn.datasets import load_breast_cancer, load_digits

    X, y = load_digits(return_X_y=True)
    for digit in (3,) if quick else (3, 8, 9):
        yield f"digits {digit} vs rest", X, (y == digit).astype(int)
    X, y = load_breast_cancer(return_X_y=True)
    rng = np.random.default_rng(0)
    malignant = rng.permutation(np.flatnonzero(y == 0))[:19]  # 19 / 376 = 5 %
    keep = np.concatenate([malignant, np.flatnonzero(y == 1)])
    yield "breast cancer, malignant at 5 %", X[keep], (y[keep] == 0).astype(int)


def peers(n_pos_train: int):
    """``name -> (unfitted model, score function)``; every model behind a StandardScaler."""
    from imblearn.ensemble import (
        BalancedRandomForestClassifier,
        EasyEnsembleClassifier,
        RUSBoostClassifier,
    )
    from imblearn.over_sampling import SMOTE
    from imblearn.pipeline import make_pipeline
    from sklearn.linear_model import LogisticRegression
    from sklearn.preprocessing import StandardScaler
    from sklearn.tree import DecisionTreeClassifier

    def scaled(*steps):
        return make_pipeline(StandardScaler(), *steps)

    ours = dict(n_rounds=30, majority_share=0.8, random_state=0)
    return {
        "RUS-SMOTEboost (ours), logistic, 30 rounds, M = 0.8": scaled(
            RUSSMOTEBoostClassifier(sampling="rus_smote", base="logistic", **ours)
        ),
        "RUSBoost (ours, `sampling='rus'`), logistic, 30 rounds, M = 0.8": scaled(
            RUSSMOTEBoostClassifier(sampling="rus", base="logistic", **ours)
        ),
        "RUSBoost (ours), tree depth 3, 30 rounds, M = 0.8": scaled(
            RUSSMOTEBoostClassifier(sampling="rus", base="tree", **ours)
        ),
        "imblearn RUSBoostClassifier, tree depth 3, 30 rounds, ratio 1:4": scaled(
            RUSBoostClassifier(
                estimator=DecisionTreeClassifier(max_depth=3),
                n_estimators=30,
                sampling_strategy=0.25,
                random_state=0,
            )
        ),
        "imblearn BalancedRandomForestClassifier, 100 trees": scaled(
            BalancedRandomForestClassifier(
                n_estimators=100,
                sampling_strategy="all",
                replacement=True,
                bootstrap=False,
                n_jobs=1,
                random_state=0,
            )
        ),
        "imblearn EasyEnsembleClassifier, 10 AdaBoost members": scaled(
            EasyEnsembleClassifier(n_estimators=10, n_jobs=1, random_state=0)
        ),
        "SMOTE + LogisticRegression (imblearn pipeline)": scaled(
            SMOTE(k_neighbors=min(5, n_pos_train - 1), random_state=0),
            LogisticRegression(max_iter=1000),
        ),
    }


def score(model, X) -> np.ndarray:
    if hasattr(model, "decision_function"):
        try:
            return model.decision_function(X)
        except AttributeError:
            pass
    return model.predict_proba(X)[:, 1]


def peers_section(quick: bool) -> str:
    from sklearn.metrics import roc_auc_score
    from sklearn.model_selection import train_test_split

    repeats = 3 if quick else 10
    auc, fit_s, rounds, names, sizes = {}, {}, {}, None, {}
    with threadpool_limits(limits=1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # lbfgs / imblearn chatter
        for data_name, X, y in datasets(quick):
            sizes[data_name] = (len(y), int(y.sum()))
            for seed in range(repeats):
                X_tr, X_te, y_tr, y_te = train_test_split(
                    X, y, train_size=0.3, stratify=y, random_state=seed
                )
                for name, model in peers(int(y_tr.sum())).items():
                    start = time.perf_counter()
                    model.fit(X_tr, y_tr)
                    fit_s.setdefault((data_name, name), []).append(time.perf_counter() - start)
                    a = roc_auc_score(y_te, score(model, X_te))
                    auc.setdefault((data_name, name), []).append(a)
                    last = model[-1]
                    if isinstance(last, RUSSMOTEBoostClassifier):
                        rounds.setdefault((data_name, name), []).append(last.n_rounds_)
                names = list(peers(5))
    data_names = list(sizes)
    header = " | ".join(f"{d} AUC" for d in data_names)
    lines = [
        "## Imbalanced-learning peers (reclassifier learner)",
        "",
        f"Machine: {machine()}. `bench/bench_reclassify_boosting.py"
        f"{' --quick' if quick else ''}`, one run: stratified 30 % train / 70 % test "
        f"holdout repeated {repeats} times (seeds 0..{repeats - 1}); mean (std) test AUC, "
        "mean fit seconds over all data sets and repeats. StandardScaler in front of every "
        "model, BLAS on one thread. Data ("
        + "; ".join(f"{d}: {n} examples, {p} positives" for d, (n, p) in sizes.items())
        + "). Boosters' rounds kept (ours) in brackets, mean over repeats.",
        "",
        f"| model | {header} | mean AUC | fit s |",
        "|---|" + "---|" * len(data_names) + "---|---|",
    ]
    means = {}
    for name in names:
        cells = []
        for d in data_names:
            values = np.asarray(auc[(d, name)])
            cell = f"{values.mean():.4f} ({values.std():.4f})"
            if (d, name) in rounds:
                cell += f" [{np.mean(rounds[(d, name)]):.1f}]"
            cells.append(cell)
        means[name] = np.mean([np.mean(auc[(d, name)]) for d in data_names])
        seconds = np.mean([np.mean(fit_s[(d, name)]) for d in data_names])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {means[name]:.4f} | {seconds:.3f} |")
    best = max(means, key=means.get)

    def kept(name):
        per_data = [np.mean(rounds[(d, name)]) for d in data_names]
        return f"{min(per_data):.1f}-{max(per_data):.1f}"

    ours_std = np.mean([np.std(auc[(d, names[0])]) for d in data_names])
    ours = names[0]
    rank = sorted(means, key=means.get, reverse=True).index(ours) + 1
    lines += [
        "",
        f"- Best mean AUC: {best} ({means[best]:.4f}). RUS-SMOTEboost ranks {rank} of "
        f"{len(names)} ({means[ours]:.4f}), {means[best] - means[ours]:.4f} below the best, "
        f"against a repeat-to-repeat AUC std of {ours_std:.4f} (its mean over the data sets).",
        "- Ours discards rounds with weighted error >= 0.5 and resets the weights (the "
        'default `chance_rounds="reset"`): RUS-SMOTEboost, whose base learner is fitted '
        f"unweighted (Algorithm 1), keeps {kept(names[0])} of 30 rounds, the weighted "
        f"RUSBoost mode {kept(names[1])}; a perfect round (eps = 0) ends boosting, which is "
        "what happens on the easy breast-cancer splits.",
        f"- Like for like (tree depth 3, 30 rounds, 1:4): our RUSBoost mode "
        f"{means[names[2]]:.4f}, imbalanced-learn's RUSBoost {means[names[3]]:.4f}.",
        "- The breast-cancer set has only ~6 training positives per split: its AUCs vary "
        "most, and SMOTE there uses k = positives - 1 (ours caps k the same way).",
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats, 2 data sets")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    fit_md, ok = fit_section()
    print(fit_md, flush=True)
    peers_md = peers_section(args.quick)
    print("\n" + peers_md)
    print(f"\n(bench ran {time.perf_counter() - start:.0f} s)")
    if not args.no_write:
        update_section("reclassify-fit", fit_md)
        update_section("imbalanced-peers", peers_md)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
