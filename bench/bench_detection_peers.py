"""Paper 000's detector next to the peers a practitioner would pick, in one run on the
simulated dut3d dataset (issue 4, "peer comparison in one run").

    .venv/bin/python bench/bench_detection_peers.py [--quick] [--no-write] [--test-images N]

(a) Classifier: one fragment dictionary (``sample_fragments`` on the training objects'
    28 x 56 windows) and ``training_examples`` (1 positive + 30 background pixels per
    object, Eq. (6) features) computed once. Both learners are fitted on the examples of
    the training images and evaluated on those of the test images (a split by scene,
    stricter than the paper's 30/70 holdout of one example pool): JointBoost (shared
    stumps, exhaustive subset search) and scikit-learn's HistGradientBoostingClassifier,
    one binary model per class (class vs. the rest, background included), as many
    iterations as JointBoost has rounds, no early stopping. Reported: one-vs-rest AUC
    per class, fit time, and the distinct fragments each needs at detection time (each
    used fragment is one NCC map per pyramid level).
(b) Detector: ours (``fit_detector`` with ``TRAINING_DEFAULTS``, the settings of
    ``scandet train`` without the height gate; ``Detector.detect(image, depth)`` at
    its own threshold and score smoothing, so with the
    range gate, which uses the scan's range image) and a HOG + linear SVM sliding-window
    detector (``bench/peers/hog_svm.py``, BA image only) trained on the same training
    images and evaluated on the same test images with ``evaluate_detections`` (IoU > 0.5,
    truths under 10 pixels ignored). Ours is also evaluated without the range gate
    (``detect(image)``), the same detector on the same input as the peer. Reported: AP
    per class, mAP, training time, median detection time per scan.

Writes section "detection-peers" of docs/PERFORMANCE.md. There is no target for these
figures: the script exits 0 unless something fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, update_section  # noqa: E402

from bench.peers.hog_svm import HogSvmDetector  # noqa: E402
from models.detection.fragments import sample_fragments, training_examples  # noqa: E402
from models.detection.jointboost import JointBoostClassifier  # noqa: E402
from models.detection.training import (  # noqa: E402
    TRAINING_DEFAULTS,
    fit_detector,
    load_dataset,
    object_windows,
    read_split,
    truth_json,
)
from models.evaluation.classification_metrics import auc  # noqa: E402
from models.evaluation.detection_metrics import evaluate_detections  # noqa: E402
from workers.experiments.datasets import ensure_preset  # noqa: E402

#: Our detector's training options (``fit_detector`` keywords; ``n_fragments``,
#: ``n_rounds``, ``n_thresholds``, ``search`` and ``n_negatives`` also set up part (a))
#: and the number of test scans. Full: ``scandet train``'s defaults. Quick: the same
#: options with a smaller dictionary and fewer rounds and thresholds. Without the height
#: gate: the HOG + SVM peer sees no floor either, and the documented run came before it.
FULL = {**TRAINING_DEFAULTS, "use_height": False, "n_test": 60}
QUICK = {**FULL, "n_fragments": 300, "n_rounds": 30, "n_thresholds": 100, "n_test": 12}


def hgb_fragments(models: list[HistGradientBoostingClassifier]) -> int:
    """Distinct feature indices split on in any tree of any of the fitted models."""
    used: set[int] = set()
    for model in models:
        for iteration in model._predictors:
            for predictor in iteration:
                nodes = predictor.nodes
                used.update(nodes["feature_idx"][~nodes["is_leaf"].astype(bool)].tolist())
    return len(used)


def compare_classifiers(train, test, classes, settings, rng) -> dict:
    """Part (a): JointBoost vs one-vs-rest HGB on one fragment feature matrix."""
    windows, window_classes = object_windows(train)
    dictionary = sample_fragments(windows, window_classes, settings["n_fragments"], rng)

    def examples(items):
        return training_examples(
            [it.image for it in items],
            [it.boxes for it in items],
            [it.labels for it in items],
            dictionary,
            n_negatives=settings["n_negatives"],
            rng=rng,
        )

    start = time.perf_counter()
    X_train, y_train = examples(train)
    X_test, y_test = examples(test)
    features_s = time.perf_counter() - start
    print(f"(a) features: train {X_train.shape}, test {X_test.shape}, {features_s:.1f} s")

    start = time.perf_counter()
    joint = JointBoostClassifier(
        n_rounds=settings["n_rounds"],
        n_thresholds=settings["n_thresholds"],
        search=settings["search"],
        learning_rate=settings["learning_rate"],
        random_state=0,
    ).fit(X_train, y_train)
    joint_s = time.perf_counter() - start
    F = joint.decision_function(X_test)
    print(f"(a) JointBoost fit {joint_s:.1f} s")

    start = time.perf_counter()
    hgb = [
        HistGradientBoostingClassifier(
            max_iter=settings["n_rounds"], early_stopping=False, random_state=0
        ).fit(X_train, y_train == c)
        for c in range(1, len(classes) + 1)
    ]
    hgb_s = time.perf_counter() - start
    print(f"(a) HGB fit {hgb_s:.1f} s")
    rows = {}
    for c, name in enumerate(classes, start=1):
        rows[name] = {
            "n_train": int(np.sum(y_train == c)),
            "n_test": int(np.sum(y_test == c)),
            "jointboost": auc(y_test == c, F[:, c - 1]),
            "hgb": auc(y_test == c, hgb[c - 1].decision_function(X_test)),
        }
    return {
        "shape_train": X_train.shape,
        "shape_test": X_test.shape,
        "n_background_train": int(np.sum(y_train == 0)),
        "n_background_test": int(np.sum(y_test == 0)),
        "features_s": features_s,
        "classes": rows,
        "jointboost_s": joint_s,
        "hgb_s": hgb_s,
        "jointboost_fragments": len(np.unique(joint.features_)),
        "hgb_fragments": hgb_fragments(hgb),
    }


def evaluate(detect, test, classes) -> tuple[dict, list[float]]:
    """``evaluate_detections`` of ``detect(item)`` (a detector's JSON items) on ``test``
    and the time of each call."""
    images, times = [], []
    for item in test:
        start = time.perf_counter()
        detections = detect(item)
        times.append(time.perf_counter() - start)
        images.append({"detections": detections, "truth": truth_json(item, classes)})
    return evaluate_detections(images, classes), times


def compare_detectors(train, test, classes, settings, seed) -> dict:
    """Part (b): our detector vs HOG + linear SVM on the same images."""
    start = time.perf_counter()
    ours = fit_detector(train, classes, rng=seed, **training_options(settings))
    ours_fit_s = time.perf_counter() - start
    print(f"(b) ours trained in {ours_fit_s:.1f} s, scales {ours.scales}")

    def with_range(item):
        return ours.detections_json(ours.detect(item.image, item.depth))

    def image_only(item):
        # Every peak above the threshold, uncapped (the row's first run had no cap).
        detections = ours.detect(item.image, max_detections=None)
        return ours.detections_json(detections)

    ours_report, ours_times = evaluate(with_range, test, classes)
    print(f"(b) ours mAP {ours_report['map']:.3f}, {np.median(ours_times):.2f} s/scan")
    plain_report, plain_times = evaluate(image_only, test, classes)
    print(f"(b) ours, no range gate: mAP {plain_report['map']:.3f}")

    start = time.perf_counter()
    peer = HogSvmDetector(tuple(classes)).fit(
        [it.image for it in train], [it.boxes for it in train], [it.labels for it in train], seed
    )
    peer_fit_s = time.perf_counter() - start
    print(f"(b) HOG+SVM trained in {peer_fit_s:.1f} s, windows {peer.windows_}, {peer.scales_}")
    peer_report, peer_times = evaluate(
        lambda item: peer.detections_json(peer.detect(item.image)), test, classes
    )
    print(f"(b) HOG+SVM mAP {peer_report['map']:.3f}, {np.median(peer_times):.2f} s/scan")
    return {
        "ours": (ours, ours_report, ours_fit_s, ours_times),
        "ours_no_range": (ours, plain_report, ours_fit_s, plain_times),
        "hog": (peer, peer_report, peer_fit_s, peer_times),
    }


def ours_settings(settings: dict) -> str:
    """Our detector's training options in words, for the section's text."""
    lo, hi = settings["scale_quantiles"]
    return (
        f"{settings['n_fragments']} fragments, {settings['n_rounds']} rounds, "
        f"{settings['n_thresholds']} thresholds, {settings['search']} search, learning "
        f"rate {settings['learning_rate']:g}; per object "
        f"the positives at its centre and within {settings['jitter']} pixel, "
        f"{settings['n_negatives']} background and {settings['part_negatives']} part "
        f"negatives; pyramid step {settings['scale_step']:g} between the {lo * 100:g} % and "
        f"{hi * 100:g} % quantiles of the training objects' scales; "
        f"{settings['bootstrap_rounds']} bootstrap rounds"
    )


def training_options(settings: dict) -> dict:
    """The ``fit_detector`` keywords among ``settings`` (those of ``TRAINING_DEFAULTS``)."""
    return {key: settings[key] for key in TRAINING_DEFAULTS}


def _ap(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def markdown(args, settings, classes, a, b, n_train, n_test, total_s) -> str:
    ours, ours_report, ours_fit_s, ours_times = b["ours"]
    _, plain_report, _, plain_times = b["ours_no_range"]
    peer, peer_report, peer_fit_s, peer_times = b["hog"]
    n_truth = {name: ours_report["classes"][name]["n_truth"] for name in classes}
    mode = "--quick" if args.quick else "full"
    lines = [
        "## Detection peers: JointBoost vs gradient boosting, ours vs HOG + linear SVM",
        "",
        f"Machine: {machine()}. `bench/bench_detection_peers.py` ({mode}), one run, "
        f"{total_s / 60:.1f} min in all; the machine was shared, times are indicative. "
        f"Data: simulated `dut3d` preset (seed 0, 400 scans), the first {n_train} scans of "
        f"`train.txt` for training, the first {n_test} of `test.txt` for testing.",
        "",
        "### (a) Classifiers on one fragment feature matrix",
        "",
        f"{settings['n_fragments']} fragments sampled once from the training objects' "
        "28 x 56 windows (`object_windows`); `training_examples` (1 positive and "
        f"{settings['n_negatives']} background pixels per object, no jitter and no part "
        "negatives: the paper's example set) gives "
        f"{a['shape_train'][0]} training rows (training scans) and {a['shape_test'][0]} "
        f"test rows (test scans) of {a['shape_train'][1]} features "
        f"({a['features_s']:.0f} s). JointBoost: {settings['n_rounds']} rounds, "
        f"{settings['n_thresholds']} thresholds, {settings['search']} subset search. "
        "HistGradientBoostingClassifier: scikit-learn defaults, one binary model per class "
        f"(class vs. rest), `max_iter={settings['n_rounds']}`, `early_stopping=False`. "
        "AUC: test rows, the class against all other rows (background and other classes).",
        "",
        "| class | train / test positives | JointBoost AUC | HGB one-vs-rest AUC |",
        "|---|---|---|---|",
    ]
    for name, row in a["classes"].items():
        lines.append(
            f"| {name} | {row['n_train']} / {row['n_test']} | {row['jointboost']:.3f} | "
            f"{row['hgb']:.3f} |"
        )
    mean_j = np.mean([r["jointboost"] for r in a["classes"].values()])
    mean_h = np.mean([r["hgb"] for r in a["classes"].values()])
    lines += [
        f"| **mean** | | **{mean_j:.3f}** | **{mean_h:.3f}** |",
        "",
        "| model | fit s | distinct fragments needed at detection |",
        "|---|---|---|",
        f"| JointBoost | {a['jointboost_s']:.1f} | {a['jointboost_fragments']} |",
        f"| HGB, {len(classes)} x {settings['n_rounds']} trees | {a['hgb_s']:.1f} | "
        f"{a['hgb_fragments']} |",
        "",
        "### (b) Detectors on the same scans",
        "",
        f"Ours: `fit_detector` with `TRAINING_DEFAULTS` without the height gate "
        f"({ours_settings(settings)}; its own "
        f"fragment sample), {len(ours.scales)} pyramid scales "
        f"{', '.join(f'{s:g}' for s in ours.scales)}; `Detector.detect(image, depth)` at "
        f"threshold {ours.settings.threshold:g} on score maps smoothed by a Gaussian of "
        f"{ours.settings.score_sigma:g} px. With the depth the range gate applies: a peak "
        "is kept only when its pyramid scale fits the range under its box (the spread of "
        "scale / range of the training objects), so ours uses the scan's range image, "
        "which the HOG + SVM peer does not; the column *ours, BA only* is the same detector "
        "called as `detect(image)` (no range gate), on the same input as the peer. "
        "HOG + linear SVM (`bench/peers/hog_svm.py`): skimage HOG (9 orientations, "
        f"{peer.cell}-pixel cells, 2 x 2 blocks, L2-Hys), one window per class (height "
        f"{peer.window_height}, widths "
        + ", ".join(f"{n} {w}" for n, (_, w) in zip(classes, peer.windows_, strict=True))
        + f"), `LinearSVC(C={peer.C})`, mirrored positives (each box grown about its centre "
        f"to the window's aspect, then scaled onto it), {peer.n_random_negatives} random "
        f"background windows per scan and class, one round of hard negatives (up to "
        f"{peer.n_hard_negatives} per scan and class), {len(peer.scales_)} pyramid scales "
        f"{peer.scales_[-1]:g}..{peer.scales_[0]:g}, per-class NMS at IoU 0.5, windows "
        "scoring above -1 (the 300 best per class before NMS). Both evaluated with "
        "`evaluate_detections`: IoU > 0.5, truths under 10 pixels ignored, all-points AP. "
        "Times: one `detect` call per test scan, median over scans.",
        "",
        "| class | test objects | ours AP (range gate) | ours AP, BA only | HOG + SVM AP |",
        "|---|---|---|---|---|",
    ]
    for name in classes:
        lines.append(
            f"| {name} | {n_truth[name]} | {_ap(ours_report['classes'][name]['ap'])} | "
            f"{_ap(plain_report['classes'][name]['ap'])} | "
            f"{_ap(peer_report['classes'][name]['ap'])} |"
        )
    lines += [
        f"| **mAP** | | **{_ap(ours_report['map'])}** | **{_ap(plain_report['map'])}** | "
        f"**{_ap(peer_report['map'])}** |",
        "",
        "| detector | train s | median s per scan |",
        "|---|---|---|",
        f"| ours (fragments + JointBoost + Hough, range gate) | {ours_fit_s:.1f} | "
        f"{np.median(ours_times):.2f} |",
        f"| ours, BA only | (same) | {np.median(plain_times):.2f} |",
        f"| HOG + linear SVM | {peer_fit_s:.1f} | {np.median(peer_times):.2f} |",
        "",
        observations(
            a, ours_report, plain_report, peer_report, ours_times, peer_times, mean_j, mean_h
        ),
    ]
    return "\n".join(lines)


def observations(
    a, ours_report, plain_report, peer_report, ours_times, peer_times, mean_j, mean_h
) -> str:
    """A few plain sentences on what this run's figures show (generated from them)."""
    j, h = f"{mean_j:.3f}", f"{mean_h:.3f}"
    better = "higher than" if j > h else "lower than" if j < h else "the same (to 3 decimals) as"
    text = [
        f"What this run shows: on one feature matrix JointBoost's mean AUC is {better} "
        f"one-vs-rest gradient boosting's ({mean_j:.3f} vs {mean_h:.3f}) while it needs "
        f"{a['jointboost_fragments']} distinct fragments at detection against "
        f"{a['hgb_fragments']} (every fragment is an NCC map per pyramid level, the cost "
        "of detection), and fits in "
        f"{a['jointboost_s']:.0f} s against {a['hgb_s']:.0f} s."
    ]
    m_ours, m_peer = ours_report["map"] or 0.0, peer_report["map"] or 0.0
    m_plain = plain_report["map"] or 0.0
    weak = "both are weak on these scans" if max(m_ours, m_peer) < 0.3 else "on these scans"
    text.append(
        f"As detectors {weak}: mAP {m_ours:.3f} (ours with the range gate; {m_plain:.3f} "
        f"on the BA image alone) and {m_peer:.3f} (HOG + SVM), at "
        f"{np.median(ours_times):.2f} and "
        f"{np.median(peer_times):.2f} s per scan. With a few dozen test objects per class "
        "AP differences of a few hundredths are within noise. The HOG + SVM peer is an "
        "untuned textbook baseline (C=0.1 and C=1 were no better on 12 test scans); our "
        "detector is measured as `fit_detector` trains it at the time of the run, so a "
        "re-run picks up changes to it."
    )
    return " ".join(text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small settings, 12 test scans")
    parser.add_argument("--test-images", type=int, default=None, help="test scans used")
    parser.add_argument(
        "--train-images", type=int, default=None, help="training scans used (smoke runs)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--comment", default="", help="a paragraph appended to the section")
    args = parser.parse_args()
    settings = dict(QUICK if args.quick else FULL)
    if args.test_images is not None:
        settings["n_test"] = args.test_images
    begin = time.perf_counter()
    folder = ensure_preset("dut3d")
    train = load_dataset(folder, read_split(folder, "train")[: args.train_images])
    test = load_dataset(folder, read_split(folder, "test")[: settings["n_test"]])
    classes = train.classes
    print(f"{len(train)} training scans, {len(test)} test scans, settings {settings}")
    a = compare_classifiers(train, test, classes, settings, np.random.default_rng(args.seed))
    b = compare_detectors(train, test, classes, settings, args.seed)
    total_s = time.perf_counter() - begin
    text = markdown(args, settings, classes, a, b, len(train), len(test), total_s)
    if args.comment:
        text += "\n\n" + args.comment.strip()
    print(text)
    if not args.no_write:
        update_section("detection-peers", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
