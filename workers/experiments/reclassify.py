"""Reclassification experiments of paper 000 (Section IV) on the simulated DUT-3-D:

* ``table6``: AUC of RUSBoost, SMOTEBoost and RUS-SMOTEboost at RUS 75 / 80 / 90 %, four
  classes, 30 rounds, logistic-regression base, 30/70 stratified holdout repeated ten
  times;
* ``fig14``: RUS-SMOTEboost on chair with 10, 20, 30, 40, 50 rounds (RUS 80 %), mean ROC;
* ``fig15``: logistic regression, linear SVM and decision tree as base learner (RUS 75 %,
  30 rounds, five repeats), mean ROC per class;
* ``fig16``: detection precision-recall for chair and monitor, the voting stage alone
  versus voting + reclassification (the cascade of ``models.reclassify.cascade``).

Examples for ``table6`` / ``fig14`` / ``fig15`` are shaped like the paper's Table V: per
class, ``n_images`` scans holding the class (drawn, seeded, from the test split so that
they never served to train anything else), one positive per object of the class (its
annotated box) and 20 background windows per scan (``background_boxes``), every window
normalised to the class's window at its mean aspect ratio (``window_shape``) and
described by HOG-LBP (``models.reclassify.features``). A split's AUC is the test part's
AUC of the boosted margin.

Reduced mode (CI) uses 12 scans per class, two repeats and fewer rounds; its numbers only
show the machinery works.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from models.detection.training import (
    DEFAULT_CLASSES,
    TRAINING_DEFAULTS,
    evaluate_on,
    fit_detector,
    load_dataset,
    read_split,
)
from models.evaluation.classification_metrics import auc, mean_roc, stratified_holdout
from models.evaluation.plots import figure, save_png
from models.reclassify.boosting import RUSSMOTEBoostClassifier
from models.reclassify.cascade import CASCADE_DEFAULTS, class_windows, fit_cascade, window_shape
from models.reclassify.features import cell_means, hog_lbp
from workers.experiments.datasets import ensure_preset
from workers.experiments.detection import REDUCED as REDUCED_DETECTOR
from workers.experiments.detection import _dut3d, _write, documented_settings, plot_pr

SEED = 0
SAMPLINGS = {"RUS": "rus", "SMOTE": "smote", "RUS-SMOTE": "rus_smote"}
SHARES = (0.75, 0.8, 0.9)
N_BACKGROUND = 20
FULL = {"n_images": 130, "n_repeats": 10, "fig15_repeats": 5, "rounds": 30}
REDUCED = {"n_images": 12, "n_repeats": 2, "fig15_repeats": 2, "rounds": 5}
FIG14_ROUNDS = (10, 20, 30, 40, 50)
#: table6's extra run: RUS-SMOTEboost at 80 % on HOG-LBP + the cells' mean BA.
MEANS_RUN = "RUS-SMOTE 80 + cell means"

#: Table VI of the paper (AUC, 30 rounds); the 90 % rows of desk and sofa are illegible
#: in the text we have (None).
PAPER_TABLE6 = {
    "chair": {
        "75": [0.9941, 0.9980, 0.9978],
        "80": [0.9935, 0.9981, 0.9988],
        "90": [0.9883, 0.9984, 0.9987],
    },
    "monitor": {
        "75": [0.9816, 0.9900, 0.9941],
        "80": [0.9843, 0.9911, 0.9938],
        "90": [0.9792, 0.9911, 0.9915],
    },
    "desk": {"75": [0.9655, 0.9812, 0.9808], "80": [0.9695, 0.9780, 0.9851], "90": None},
    "sofa": {"75": [0.9963, 0.9982, 0.9982], "80": [0.9973, 0.9976, 0.9982], "90": None},
}
#: Fig. 14's AUCs for 10..50 rounds (chair).
PAPER_FIG14 = [0.9936, 0.9972, 0.9983, 0.9990, 0.9992]


def table5_examples(reduced: bool, classes=DEFAULT_CLASSES) -> dict:
    """Per class name: ``X`` (HOG-LBP rows), ``y`` (1 object, 0 background), the
    ``windows`` they come from, the ``window`` shape and the ``images`` drawn (see the
    module docstring)."""
    sizes = REDUCED if reduced else FULL
    folder = ensure_preset("dut3d", n_scenes=40) if reduced else ensure_preset("dut3d")
    names = sorted(p.stem for p in folder.glob("*.npz")) if reduced else read_split(folder, "test")
    rng = np.random.default_rng(SEED)
    dataset = load_dataset(folder, names, classes)
    out = {}
    for c, name in enumerate(classes, start=1):
        holding = [item for item in dataset if np.any(item.labels == c)]
        if len(holding) < 4:
            raise ValueError(f"only {len(holding)} scans hold a {name}")
        pick = rng.choice(len(holding), size=min(sizes["n_images"], len(holding)), replace=False)
        chosen = [holding[i] for i in sorted(pick)]
        window = window_shape(np.concatenate([item.boxes[item.labels == c] for item in chosen]))
        windows, y = class_windows(chosen, c, window, N_BACKGROUND, rng)
        out[name] = {
            "X": hog_lbp(windows),
            "y": y,
            "windows": windows,
            "window": window,
            "images": [item.name for item in chosen],
        }
    return out


def _holdout(X, y, n_repeats: int, models: dict, seed: int = SEED) -> dict:
    """Fit each ``{name: estimator factory}`` on the same 30/70 stratified splits; per name
    the per-split test labels / scores, AUCs and fit seconds."""
    results = {name: {"y": [], "scores": [], "auc": [], "seconds": 0.0} for name in models}
    for repeat, (train, test) in enumerate(stratified_holdout(y, 0.3, n_repeats, seed)):
        for name, make in models.items():
            start = time.perf_counter()
            model = make(repeat).fit(X[train], y[train])
            results[name]["seconds"] += time.perf_counter() - start
            scores = model.decision_function(X[test])
            results[name]["y"].append(y[test])
            results[name]["scores"].append(scores)
            results[name]["auc"].append(auc(y[test], scores))
    return results


def _booster(n_rounds, share, sampling="rus_smote", base="logistic"):
    def make(repeat: int) -> RUSSMOTEBoostClassifier:
        return RUSSMOTEBoostClassifier(
            n_rounds=n_rounds,
            majority_share=share,
            sampling=sampling,
            base=base,
            random_state=SEED + repeat,
        )

    return make


def _auc_summary(result: dict) -> dict:
    return {
        "mean": float(np.mean(result["auc"])),
        "std": float(np.std(result["auc"])),
        "fit_seconds": round(result["seconds"], 2),
    }


def _setup(examples: dict, reduced: bool, **extra) -> dict:
    return {
        "reduced": reduced,
        "seed": SEED,
        "n_background_per_scan": N_BACKGROUND,
        "base": "logistic unless stated",
        # Rounds no better than chance reset the weights (docs/RECLASSIFICATION.md).
        "chance_rounds": RUSSMOTEBoostClassifier().chance_rounds,
        "classes": {
            name: {
                "window": list(e["window"]),
                "positives": int(np.sum(e["y"] == 1)),
                "negatives": int(np.sum(e["y"] == 0)),
                "features": int(e["X"].shape[1]),
                "scans": len(e["images"]),
            }
            for name, e in examples.items()
        },
        **extra,
    }


def run_table6(out_dir: Path, reduced: bool) -> dict:
    """Table VI: AUC per class, sampling and RUS share (see the module docstring)."""
    sizes = REDUCED if reduced else FULL
    examples = table5_examples(reduced)
    results = {}
    for name, e in examples.items():
        models = {
            f"{label} {round(100 * share)}": _booster(sizes["rounds"], share, sampling)
            for share in SHARES
            for label, sampling in SAMPLINGS.items()
        }
        fitted = _holdout(e["X"], e["y"], sizes["n_repeats"], models)
        results[name] = {run: _auc_summary(r) for run, r in fitted.items()}
        # Our addition: the cells' mean BA after HOG-LBP (models.reclassify.features).
        extended = np.concatenate([e["X"], cell_means(e["windows"])], axis=1)
        means = {MEANS_RUN: models["RUS-SMOTE 80"]}
        fitted = _holdout(extended, e["y"], sizes["n_repeats"], means)
        results[name][MEANS_RUN] = _auc_summary(fitted[MEANS_RUN])
    wins = {
        name: sum(
            results[name][f"RUS-SMOTE {round(100 * s)}"]["mean"]
            >= results[name][f"RUS {round(100 * s)}"]["mean"]
            for s in SHARES
        )
        for name in results
    }
    _plot_table6(results, Path(out_dir) / "table6.png")
    setup = _setup(examples, reduced, n_rounds=sizes["rounds"], n_repeats=sizes["n_repeats"])
    return _write(
        out_dir,
        "table6",
        {
            "setup": setup,
            "results": results,
            "rus_smote_beats_rus": wins,
            "paper": PAPER_TABLE6,
            "paper_columns": list(SAMPLINGS),
        },
    )


def run_fig14(out_dir: Path, reduced: bool) -> dict:
    """Fig. 14: RUS-SMOTEboost on chair at RUS 80 % with 10-50 rounds, mean ROC."""
    sizes = REDUCED if reduced else FULL
    examples = table5_examples(reduced, ("chair",))
    e = examples["chair"]
    rounds = FIG14_ROUNDS[:2] if reduced else FIG14_ROUNDS
    models = {f"{n} rounds": _booster(n, 0.8) for n in rounds}
    fitted = _holdout(e["X"], e["y"], sizes["n_repeats"], models)
    curves = {run: mean_roc(r["y"], r["scores"]) for run, r in fitted.items()}
    _plot_rocs({"chair": curves}, Path(out_dir) / "fig14.png", "Fig. 14: rounds (chair)")
    setup = _setup(examples, reduced, n_repeats=sizes["n_repeats"], majority_share=0.8)
    return _write(
        out_dir,
        "fig14",
        {
            "setup": setup,
            "results": {run: _auc_summary(r) for run, r in fitted.items()},
            "paper_auc": dict(zip([f"{n} rounds" for n in FIG14_ROUNDS], PAPER_FIG14, strict=True)),
        },
    )


def run_fig15(out_dir: Path, reduced: bool) -> dict:
    """Fig. 15: base learners of RUS-SMOTEboost (RUS 75 %, 30 rounds, five repeats)."""
    sizes = REDUCED if reduced else FULL
    examples = table5_examples(reduced)
    bases = {"logistic regression": "logistic", "linear SVM": "linear_svm", "tree": "tree"}
    results, curves = {}, {}
    for name, e in examples.items():
        models = {label: _booster(sizes["rounds"], 0.75, base=b) for label, b in bases.items()}
        fitted = _holdout(e["X"], e["y"], sizes["fig15_repeats"], models)
        results[name] = {run: _auc_summary(r) for run, r in fitted.items()}
        curves[name] = {run: mean_roc(r["y"], r["scores"]) for run, r in fitted.items()}
    _plot_rocs(curves, Path(out_dir) / "fig15.png", "Fig. 15: base learners")
    setup = _setup(examples, reduced, n_rounds=sizes["rounds"], n_repeats=sizes["fig15_repeats"])
    return _write(out_dir, "fig15", {"setup": setup, "results": results})


#: Recall levels at which fig16 compares precision.
RECALL_LEVELS = np.linspace(0.05, 1.0, 20)


def precision_gain(with_stage: dict, without: dict, grid=RECALL_LEVELS) -> dict:
    """Precision of two PR curves (report entries with ``precision`` / ``recall``) at the
    recall levels both reach: per level the better precision reaching at least that
    recall (interpolated precision), and the mean difference ``with - without``."""

    def interpolated(entry, levels):
        precision = np.asarray(entry["precision"], dtype=float)
        recall = np.asarray(entry["recall"], dtype=float)
        best = [np.max(precision, where=recall >= r, initial=-np.inf) for r in levels]
        return np.where(np.isfinite(best), best, np.nan)

    reach = min(max(with_stage["recall"], default=0.0), max(without["recall"], default=0.0))
    levels = grid[grid <= reach]
    a, b = interpolated(with_stage, levels), interpolated(without, levels)
    return {
        "recall": levels.round(3).tolist(),
        "precision_with": a.round(4).tolist(),
        "precision_without": b.round(4).tolist(),
        "mean_gain": float(np.mean(a - b)) if len(levels) else None,
        "max_common_recall": float(reach),
    }


#: fig16's two second stages: the paper's (HOG-LBP; annotated and background windows
#: only) and ours (CASCADE_DEFAULTS: the cells' mean BA and the voting stage's boxes).
FIG16_CASCADES = {
    "paper": {"features": "hog_lbp", "detector_examples": False},
    "ours": {},
}


def band_on_test(report: dict, cascade) -> dict:
    """Per class with a reclassifier: its ``precise_above`` (chosen on the training scans
    at the cascade's ``precision``) and the precision and recall the voting stage really
    has at and above it on the test scans (``report``: the voting stage's)."""
    out = {}
    for c, reclassifier in cascade.reclassifiers.items():
        name = list(report["classes"])[c - 1]
        entry = report["classes"][name]
        above = np.flatnonzero(np.asarray(entry["thresholds"]) >= reclassifier.precise_above)
        last = above[-1] if len(above) else None
        out[name] = {
            "precise_above": reclassifier.precise_above,
            "test_precision": None if last is None else entry["precision"][last],
            "test_recall": None if last is None else entry["recall"][last],
        }
    return out


def run_fig16(out_dir: Path, reduced: bool) -> dict:
    """Fig. 16: the four-class sharing detector (the paper's Section III-C setting) alone
    and with each second stage of :data:`FIG16_CASCADES` (300 rounds, RUS 80 %, logistic
    regression), PR for chair and monitor on the same test scans; ours also with the
    boxes it rejects kept, ranked below every kept box (``keep_rejected``, not the
    paper's)."""
    classes = DEFAULT_CLASSES
    train, test = _dut3d(reduced, classes)
    # Without the height gate and unsmoothed, as its documented run (docs/EXPERIMENTS.md) was.
    options = {**(REDUCED_DETECTOR if reduced else TRAINING_DEFAULTS), "use_height": False}
    start = time.perf_counter()
    detector = fit_detector(train, classes, rng=SEED, settings=documented_settings(), **options)
    seconds = {"detector": round(time.perf_counter() - start, 1)}
    reports = {"sharing": evaluate_on(detector, test, reclassify=False)}
    settings, cascades, bands = {"detector": options}, {}, {}
    for variant, changes in FIG16_CASCADES.items():
        run = f"sharing + reclassification ({variant})"
        settings[run] = {**CASCADE_DEFAULTS, **changes, **({"n_rounds": 20} if reduced else {})}
        start = time.perf_counter()
        detector.cascade = fit_cascade(detector, train, rng=SEED, **settings[run])
        seconds[run] = round(time.perf_counter() - start, 1)
        reports[run] = evaluate_on(detector, test, reclassify=True)
        cascades[run] = detector.cascade.metadata(classes)
        bands[run] = band_on_test(reports["sharing"], detector.cascade)
        if variant == "ours":
            reports[f"{run}, rejected kept"] = evaluate_on(detector, test, keep_rejected=True)
    shown = ("chair", "monitor")
    plot_pr(reports, Path(out_dir) / "fig16.png", "Fig. 16: reclassification", shown)
    gains = {
        run: {
            name: precision_gain(reports[run]["classes"][name], reports["sharing"]["classes"][name])
            for name in classes
        }
        for run in reports
        if run != "sharing"
    }
    return _write(
        out_dir,
        "fig16",
        {
            "settings": settings,
            "train_images": len(train),
            "test_images": len(test),
            "fit_seconds": seconds,
            "cascades": cascades,
            "band_on_test": bands,
            "results": {
                run: {
                    "map": r["map"],
                    "ap": {name: e["ap"] for name, e in r["classes"].items()},
                    "detections_per_image": r["detections_per_image"],
                    "detect_ms_median": r["detect_ms_median"],
                }
                for run, r in reports.items()
            },
            "precision_gain": gains,
            "reports": reports,
        },
    )


# -- plots -------------------------------------------------------------------------------


def _plot_table6(results: dict, path: Path) -> Path:
    classes = list(results)
    fig, axes = figure(ncols=len(classes), size=(4.0 * len(classes), 3.8))
    for ax, name in zip(axes, classes, strict=True):
        for offset, label in enumerate(SAMPLINGS):
            shares = [round(100 * s) for s in SHARES]
            means = [results[name][f"{label} {s}"]["mean"] for s in shares]
            x = np.arange(len(shares)) + (offset - 1) * 0.27
            ax.bar(x, means, width=0.27, label=label)
        ax.set_xticks(np.arange(len(SHARES)), [f"{round(100 * s)} %" for s in SHARES])
        low = min(r["mean"] for r in results[name].values())
        ax.set_ylim(max(0.0, low - 0.02), 1.0)
        ax.set_title(name)
        ax.set_xlabel("RUS share")
        ax.set_ylabel("mean AUC")
        ax.legend(fontsize="small", loc="upper right")
    fig.suptitle("Table VI: RUSBoost vs SMOTEBoost vs RUS-SMOTEboost")
    fig.tight_layout()
    return save_png(fig, path)


def _plot_rocs(curves: dict[str, dict], path: Path, title: str) -> Path:
    """Mean ROC curves ``{panel: {run: MeanRoc}}``, the paper's zoom (FPR <= 0.2)."""
    fig, axes = figure(ncols=len(curves), size=(4.2 * len(curves), 4.0))
    for ax, (panel, runs) in zip(axes, curves.items(), strict=True):
        for run, roc in runs.items():
            ax.plot(roc.fpr, roc.tpr, label=f"{run} (AUC {roc.auc_mean:.4f})")
        ax.set_xlim(0, 0.2)
        ax.set_ylim(0.5, 1.0)
        ax.set_xlabel("false positive rate")
        ax.set_ylabel("true positive rate")
        ax.set_title(panel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    return save_png(fig, path)
