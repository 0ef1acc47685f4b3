"""``table1`` / ``table2``: AUC with and without feature sharing for little training data
(Tables I and II of paper 000, Sec. III-B).

The paper jointly trains four JointBoost classifiers (chair, monitor, desk, sofa) on
2400-D fragment features of BA images, with shared stumps (exhaustive subset search) and
without (``search="none"``), holds out 5 %, 10 % or 15 % of the examples for training
(stratified, repeated ten times), boosts 50 (Table I) or 100 (Table II) rounds with 200
candidate thresholds (Fig. 5) and reports the AUC per class.

Design decisions (the paper leaves them open):

* **Images and examples.** Simulated ``dut3d`` (``ensure_preset("dut3d")``). For each
  class, ``N_IMAGES`` (70) images containing the class are drawn at random (seeded) from
  the dataset's *test* split, and in each of them one object of that class (random if
  several): so exactly 70 positives per class, as in the paper. An image may be drawn
  for several classes (then it gives one object to each). Each object gives one positive
  (its centre, the image scaled so the object fits 28 x 56) and 30 background negatives
  from the same scaled image (``training_examples``: half near the object, half
  uniform, none inside *any* annotated box of the image): 70 x 30 = 2100 negatives per
  class. The four classes are pooled into one multiclass set (labels 0..4, about 280
  positives and 8400 negatives), features are computed once.
* **Fragment dictionary without test leakage.** The 2400 fragments are cut from the
  objects of the dataset's *train* split (31 images, 149 objects), which are disjoint
  from every image the examples come from, so no test object is ever in the
  dictionary, and the features can be computed once for all repeats.
* **Splits.** ``stratified_holdout`` on the multiclass labels 0..4 at each training
  fraction, ten seeded repeats; sharing and no sharing are fitted on the *same* splits
  (a paired comparison). At 5 % only 3-4 positives per class are in training - the
  paper's point. Every repeat's training class counts are recorded in the JSON.
* **Per-class AUC.** One-vs-rest AUC of ``F(x, c)`` on the test part, positives of class
  c against the negatives of class c's own 2100 (the negatives drawn around c's
  objects, at c's scale): the paper's "70 positive and 2100 negative examples for each
  object category". Positives of the other classes are not counted as negatives for c
  in this headline number; ``auc_all`` (c against every other test example, background
  of all classes and the other classes' positives) is reported beside it. Mean and
  standard deviation over the repeats.

Reduced mode (CI): 20 images per class (so that 5 % still holds one positive per
class), 300 fragments, 2 repeats.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.dataset.labelme import read_annotation
from models.detection.fragments import sample_fragments, training_examples
from models.detection.jointboost import JointBoostClassifier
from models.detection.training import load_dataset, object_windows, read_split
from models.evaluation.classification_metrics import auc, stratified_holdout
from workers.experiments.datasets import ensure_preset

CLASSES = ("chair", "monitor", "desk", "sofa")
FRACTIONS = (0.05, 0.10, 0.15)
#: Mode -> JointBoost subset search.
MODES = {"sharing": "exhaustive", "none": "none"}
N_THRESHOLDS = 200
N_NEGATIVES = 30
SEED = 0
FULL = {"n_images": 70, "n_fragments": 2400, "n_repeats": 10}
REDUCED = {"n_images": 20, "n_fragments": 300, "n_repeats": 2}
ROUNDS = {"table1": 50, "table2": 100}

#: The paper's AUCs exactly as printed, per table, fraction (percent), class and mode.
#: Table II prints no 10 % row.
PAPER = {
    "table1": {
        "5": {
            "chair": {"none": 0.9469, "sharing": 0.9465},
            "monitor": {"none": 0.7427, "sharing": 0.6916},
            "desk": {"none": 0.7654, "sharing": 0.7844},
            "sofa": {"none": 0.8750, "sharing": 0.8942},
        },
        "10": {
            "chair": {"none": 0.9859, "sharing": 0.9856},
            "monitor": {"none": 0.8768, "sharing": 0.8819},
            "desk": {"none": 0.7963, "sharing": 0.8256},
            "sofa": {"none": 0.9565, "sharing": 0.9850},
        },
        "15": {
            "chair": {"none": 0.9834, "sharing": 0.9882},
            "monitor": {"none": 0.9733, "sharing": 0.9853},
            "desk": {"none": 0.8514, "sharing": 0.9227},
            "sofa": {"none": 0.9876, "sharing": 0.9956},
        },
    },
    "table2": {
        "5": {
            "chair": {"none": 0.9934, "sharing": 0.9944},
            "monitor": {"none": 0.8342, "sharing": 0.8054},
            "desk": {"none": 0.6785, "sharing": 0.7154},
            "sofa": {"none": 0.9467, "sharing": 0.9492},
        },
        "15": {
            "chair": {"none": 0.9950, "sharing": 0.9959},
            "monitor": {"none": 0.9796, "sharing": 0.9901},
            "desk": {"none": 0.9150, "sharing": 0.9488},
            "sofa": {"none": 0.9928, "sharing": 0.9963},
        },
    },
}


@dataclass
class Examples:
    """The pooled example set: features ``X`` (n, n_fragments), labels ``y`` (0..C), and
    ``group`` (n,): the class 1..C of the object whose scaled image each row comes from
    (its positive and its negatives)."""

    X: np.ndarray
    y: np.ndarray
    group: np.ndarray
    images: dict[str, list[str]]
    dictionary_images: list[str]
    n_dictionary_objects: int


def build_examples(folder, n_images: int, n_fragments: int, rng: np.random.Generator) -> Examples:
    """The example set described in the module docstring, from a dataset ``folder``."""
    folder = Path(folder)
    train_names = read_split(folder, "train")
    test_names = read_split(folder, "test")
    if set(train_names) & set(test_names):
        raise ValueError(f"{folder}: train.txt and test.txt share images")
    source = load_dataset(folder, train_names, CLASSES)
    windows, window_classes = object_windows(source)
    missing = [n for c, n in enumerate(CLASSES, 1) if not np.any(window_classes == c)]
    if missing:
        raise ValueError(f"{folder}: no train-split objects of {missing} for the fragments")
    dictionary = sample_fragments(windows, window_classes, n_fragments, rng)

    # The class index of each loaded object, in load_image's order, from the annotations
    # alone: only the images drawn are rendered.
    labels = {}
    for name in test_names:
        objects = read_annotation(folder / f"{name}.json").objects
        labels[name] = np.array([CLASSES.index(o.label) + 1 for o in objects if o.label in CLASSES])
    chosen: dict[str, list[tuple[int, int]]] = {}  # image name -> [(object, class)]
    images: dict[str, list[str]] = {}
    for c, name in enumerate(CLASSES, start=1):
        candidates = [n for n in test_names if np.any(labels[n] == c)]
        if len(candidates) < n_images:
            raise ValueError(f"only {len(candidates)} test images hold a {name}, need {n_images}")
        images[name] = sorted(rng.choice(candidates, size=n_images, replace=False).tolist())
        for image_name in images[name]:
            obj = int(rng.choice(np.flatnonzero(labels[image_name] == c)))
            chosen.setdefault(image_name, []).append((obj, c))

    rows_x, rows_y, rows_group = [], [], []
    for item in load_dataset(folder, sorted(chosen), CLASSES):
        if not np.array_equal(item.labels, labels[item.name]):
            raise AssertionError(f"{item.name}: loaded labels differ from the annotation")
        # All boxes are passed so that no negative falls inside another object; each
        # object's rows start at its positive (the only row with y > 0).
        X, y = training_examples(
            [item.image], [item.boxes], [item.labels], dictionary, N_NEGATIVES, rng=rng
        )
        starts = np.flatnonzero(y > 0)
        if len(starts) != len(item.labels):
            raise AssertionError(f"{item.name}: {len(starts)} positives for {len(item.labels)}")
        ends = np.r_[starts[1:], len(y)]
        for obj, c in chosen[item.name]:
            rows = slice(starts[obj], ends[obj])
            rows_x.append(X[rows])
            rows_y.append(y[rows])
            rows_group.append(np.full(ends[obj] - starts[obj], c, dtype=np.int64))
    return Examples(
        X=np.concatenate(rows_x),
        y=np.concatenate(rows_y),
        group=np.concatenate(rows_group),
        images=images,
        dictionary_images=train_names,
        n_dictionary_objects=len(windows),
    )


def class_aucs(
    F: np.ndarray, y: np.ndarray, group: np.ndarray, classes=CLASSES
) -> dict[str, dict[str, float]]:
    """Per class: ``auc`` (positives of c vs the background rows of c's own objects) and
    ``auc_all`` (c vs every other row) of the scores ``F[:, c - 1]``."""
    out = {}
    for c, name in enumerate(classes, start=1):
        own = (group == c) & ((y == c) | (y == 0))
        out[name] = {
            "auc": auc(y[own] == c, F[own, c - 1]),
            "auc_all": auc(y == c, F[:, c - 1]),
        }
    return out


def holdout(
    examples: Examples,
    n_rounds: int,
    fractions=FRACTIONS,
    n_repeats: int = 10,
    seed: int = SEED,
    modes=MODES,
) -> dict:
    """Fit every mode on ``n_repeats`` stratified splits per training fraction; per
    fraction (key: percent as a string): per class and mode the AUCs of every repeat,
    their mean and std, and the training class counts of every repeat."""
    X, y, group = examples.X, examples.y, examples.group
    results = {}
    for fraction in fractions:
        key = f"{round(100 * fraction):d}"
        per = {name: {m: {"auc": [], "auc_all": []} for m in modes} for name in CLASSES}
        counts, seconds = [], {m: 0.0 for m in modes}
        splits = stratified_holdout(y, fraction, n_repeats, random_state=seed + int(key))
        for repeat, (train, test) in enumerate(splits):
            counts.append(np.bincount(y[train], minlength=len(CLASSES) + 1).tolist())
            if min(counts[-1]) == 0:
                raise ValueError(f"{key} % split {repeat}: a class is absent: {counts[-1]}")
            for mode, search in modes.items():
                start = time.perf_counter()
                model = JointBoostClassifier(
                    n_rounds=n_rounds,
                    n_thresholds=N_THRESHOLDS,
                    search=search,
                    random_state=seed + repeat,
                )
                model.fit(X[train], y[train])
                seconds[mode] += time.perf_counter() - start
                scores = class_aucs(model.decision_function(X[test]), y[test], group[test])
                for name in CLASSES:
                    for metric in ("auc", "auc_all"):
                        per[name][mode][metric].append(scores[name][metric])
        summary = {}
        for name in CLASSES:
            summary[name] = {}
            for mode in modes:
                values = per[name][mode]
                summary[name][mode] = {
                    "mean": float(np.mean(values["auc"])),
                    "std": float(np.std(values["auc"], ddof=1)) if n_repeats > 1 else 0.0,
                    "repeats": [round(v, 5) for v in values["auc"]],
                    "mean_all": float(np.mean(values["auc_all"])),
                }
            if "sharing" in modes and "none" in modes:
                diff = np.subtract(per[name]["sharing"]["auc"], per[name]["none"]["auc"])
                summary[name]["sharing_minus_none"] = float(diff.mean())
                summary[name]["sharing_wins"] = int(np.sum(diff > 0))
        results[key] = {
            "classes": summary,
            "train_class_counts": counts,
            "fit_seconds": {m: round(s, 2) for m, s in seconds.items()},
        }
    return results


def run_table(name: str, out_dir: Path, reduced: bool) -> dict:
    """Build the example set, run the holdout at ``ROUNDS[name]`` rounds, write
    ``NAME.json`` and ``NAME.png`` into ``out_dir`` and return the report."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sizes = REDUCED if reduced else FULL
    n_rounds = ROUNDS[name]
    folder = ensure_preset("dut3d")
    start = time.perf_counter()
    examples = build_examples(
        folder, sizes["n_images"], sizes["n_fragments"], np.random.default_rng(SEED)
    )
    feature_seconds = time.perf_counter() - start
    start = time.perf_counter()
    results = holdout(examples, n_rounds, FRACTIONS, sizes["n_repeats"], SEED)
    holdout_seconds = time.perf_counter() - start
    y, group = examples.y, examples.group
    report = {
        "experiment": name,
        "paper": f"000, Sec. III-B, Table {'I' if name == 'table1' else 'II'}",
        "setup": {
            "dataset": str(folder.name),
            "classes": list(CLASSES),
            "n_images_per_class": sizes["n_images"],
            "n_fragments": sizes["n_fragments"],
            "n_negatives_per_object": N_NEGATIVES,
            "n_rounds": n_rounds,
            "n_thresholds": N_THRESHOLDS,
            "searches": MODES,
            "fractions": list(FRACTIONS),
            "n_repeats": sizes["n_repeats"],
            "seed": SEED,
            "reduced": reduced,
            "positives_per_class": {c: int(np.sum(y == k)) for k, c in enumerate(CLASSES, start=1)},
            "negatives_per_class": {
                c: int(np.sum((y == 0) & (group == k))) for k, c in enumerate(CLASSES, start=1)
            },
            "dictionary_source": "train split",
            "dictionary_images": len(examples.dictionary_images),
            "dictionary_objects": examples.n_dictionary_objects,
            "example_images": examples.images,
            "auc": "class c positives vs the background rows of class c's own objects",
            "auc_all": "class c positives vs every other test row",
            "feature_seconds": round(feature_seconds, 1),
            "holdout_seconds": round(holdout_seconds, 1),
        },
        "results": results,
        "paper_values": PAPER[name],
    }
    (out_dir / f"{name}.json").write_text(json.dumps(report, indent=1))
    _plot(report, out_dir / f"{name}.png")
    return report


def run_table1(out_dir: Path, reduced: bool) -> dict:
    """Table I: 50 boosting rounds."""
    return run_table("table1", out_dir, reduced)


def run_table2(out_dir: Path, reduced: bool) -> dict:
    """Table II: 100 boosting rounds."""
    return run_table("table2", out_dir, reduced)


def _plot(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results, paper = report["results"], report["paper_values"]
    keys = list(results)
    x = np.array([int(k) for k in keys])
    colours = {"sharing": "tab:red", "none": "k"}
    labels = {"sharing": "feature sharing", "none": "no sharing"}
    figure, axes = plt.subplots(1, len(CLASSES), figsize=(12.0, 3.4), sharey=False)
    for axis, name in zip(axes, CLASSES, strict=True):
        for mode in ("sharing", "none"):
            means = [results[k]["classes"][name][mode]["mean"] for k in keys]
            stds = [results[k]["classes"][name][mode]["std"] for k in keys]
            axis.errorbar(
                x, means, yerr=stds, color=colours[mode], marker="o", capsize=3,
                label=f"ours, {labels[mode]}",
            )  # fmt: skip
            px = [int(k) for k in keys if k in paper]
            py = [paper[k][name][mode] for k in keys if k in paper]
            axis.plot(
                px, py, color=colours[mode], marker="s", linestyle="--", mfc="none",
                label=f"paper, {labels[mode]}",
            )  # fmt: skip
        axis.set_title(name)
        axis.set_xticks(x, [f"{k} %" for k in keys])
        axis.set_xlabel("training examples")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("AUC")
    axes[-1].legend(fontsize=7, loc="lower right")
    setup = report["setup"]
    figure.suptitle(
        f"{report['paper']}: {setup['n_rounds']} rounds, {setup['n_thresholds']} thresholds, "
        f"{setup['n_repeats']} repeats (mean ± std)",
        fontsize=10,
    )
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
