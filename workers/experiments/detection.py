"""Detection experiments of paper 000 on the simulated DUT-3-D: ``fig6`` (sharing versus
no sharing), ``fig10`` (multiview chairs with 12, 6, 4 and 2 views) and ``fig13`` (BA
versus depth images for chair and monitor).

Each trains detectors with :data:`~models.detection.training.TRAINING_DEFAULTS` (the
paper's 2400 fragments, 150 rounds, 400 thresholds) without the height gate and with
unsmoothed score maps (their documented runs came before both) on a train split and evaluates them
with the paper's rule (IoU > 0.5, each truth once, boxes under 10 x 10 px ignored) on a
test split by three protocols - whole scans at the model's threshold, and our reading of
the paper's cropped-and-scaled test images (:mod:`models.detection.cropped`, every
peak), without the detector's gates (the paper's detector had none) and with them
(``cropped_gated``, ours) - writing ``NAME.json`` (settings, per-class AP per protocol,
precision/recall curves, timings), ``NAME.png``, ``NAME_cropped.png`` and
``NAME_cropped_gated.png`` (the PR curves).

Splits: ``fig6`` / ``fig13`` use the ``dut3d`` preset's Table III split (20 training
images per class). The full run evaluates the first :data:`FULL_TEST_IMAGES` test scans
(of 369: detection takes seconds per scan, see docs/PERFORMANCE.md). ``fig10`` uses the
``dut3d-multiview`` preset and the paper's split: of the 10 scans of each of the 12
views, 7 train and 3 test (84 / 36). Reduced runs (CI) use small presets and a small
model; their numbers only show the machinery works.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from models.detection.cropped import evaluate_cropped
from models.detection.detector import DetectionSettings
from models.detection.training import (
    TRAINING_DEFAULTS,
    evaluate_on,
    fit_detector,
    load_dataset,
    read_split,
)
from models.evaluation.plots import figure, save_png
from workers.experiments.datasets import ensure_preset

FULL_TEST_IMAGES = 100
REDUCED = {"n_fragments": 300, "n_rounds": 30, "n_thresholds": 64, "bootstrap_rounds": 0}


def documented_settings() -> DetectionSettings:
    """The detection settings of the documented runs (docs/EXPERIMENTS.md), which came
    before session 20's smoothed score maps and session 21's mirror averaging: the peaks
    of the raw maps above 0."""
    return DetectionSettings(threshold=0.0, score_sigma=0.0, mirror_average=False)


def _config(reduced: bool, **changes) -> dict:
    # The documented runs of fig10, fig13 and fig16 (docs/EXPERIMENTS.md) came before
    # the height gate; fig6 measures what it adds.
    return {**(REDUCED if reduced else TRAINING_DEFAULTS), "use_height": False, **changes}


def _dut3d(reduced: bool, classes, image_kind="bearing_angle"):
    """(train, test) LabelledDatasets of the dut3d preset (reduced: 30 scans, 18 / 8)."""
    if reduced:
        folder = ensure_preset("dut3d", n_scenes=30)
        names = sorted(p.stem for p in folder.glob("*.npz"))
        train_names, test_names = names[:18], names[18:26]
    else:
        folder = ensure_preset("dut3d")
        train_names = read_split(folder, "train")
        test_names = read_split(folder, "test")[:FULL_TEST_IMAGES]
    return (
        load_dataset(folder, train_names, classes, image_kind),
        load_dataset(folder, test_names, classes, image_kind),
    )


def _summary(report: dict) -> dict:
    return {
        "map": report["map"],
        "ap": {name: entry["ap"] for name, entry in report["classes"].items()},
    }


#: The name of the full protocol run with the detector's height gate (fig6).
HEIGHT_GATED = "full_height_gate"


def _summaries(reports: dict) -> dict:
    """``{run: {"map", "ap", "cropped": {"map", "ap"}, "cropped_gated": ...}}``: the
    full-scan summary with the cropped protocols' beside it (and :data:`HEIGHT_GATED`'s
    where it was run)."""
    extra = ("cropped", "cropped_gated", HEIGHT_GATED)
    return {
        run: {
            **_summary(both["full"]),
            **{key: _summary(both[key]) for key in extra if key in both},
        }
        for run, both in reports.items()
    }


def plot_pr(curves: dict[str, dict], path: Path, title: str, classes) -> Path:
    """PR curves ``{run name: report}``, one panel per class."""
    fig, axes = figure(ncols=len(classes), size=(4.2 * len(classes), 4.0))
    for ax, label in zip(axes, classes, strict=True):
        for name, report in curves.items():
            entry = report["classes"][label]
            ap = "-" if entry["ap"] is None else f"{entry['ap']:.2f}"
            ax.plot(
                np.r_[0.0, entry["recall"]],
                np.r_[1.0, entry["precision"]],
                label=f"{name} (AP {ap})",
            )
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.set_title(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    return save_png(fig, path)


def _write(out_dir: Path, name: str, result: dict) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def _compare(out_dir: Path, name: str, title: str, classes, runs: dict, settings: dict) -> dict:
    """Train one detector per run (``{run name: (train, test, fit_detector keywords)}``),
    evaluate each on its test scans - whole scans (``evaluate_on``) and the paper's
    per-object crops (``evaluate_cropped``) without and with the detector's gates - plot
    their PR curves into ``NAME.png`` (full), ``NAME_cropped.png`` and
    ``NAME_cropped_gated.png`` and write ``NAME.json``.

    A detector trained with a height gate (``use_height``) is evaluated on whole scans
    both without it (``full``, comparable with the ungated runs) and with it
    (:data:`HEIGHT_GATED`, plotted into ``NAME_height_gate.png``). Fitting the gate draws
    no random numbers and, without hard-negative mining (``bootstrap_rounds`` 0, which
    detects with the gate), boosting does not see it: the model is the one trained
    without it."""
    reports, timings = {}, {}
    for run, (train, test, options) in runs.items():
        start = time.perf_counter()
        detector = fit_detector(train, classes, rng=0, settings=documented_settings(), **options)
        timings[run] = time.perf_counter() - start
        reports[run] = {
            "full": evaluate_on(detector.without_gates(["height"]), test),
            "cropped": evaluate_cropped(detector, test),
            "cropped_gated": {
                **evaluate_cropped(detector, test, gated=True),
                "gates": list(detector.gates),
            },
        }
        if detector.height_gates is not None:
            reports[run][HEIGHT_GATED] = evaluate_on(detector, test)
    protocols = [
        ("full", "", "full"),
        ("cropped", "_cropped", "cropped"),
        ("cropped_gated", "_cropped_gated", "cropped, gates"),
    ]
    if all(HEIGHT_GATED in both for both in reports.values()):
        protocols.append((HEIGHT_GATED, "_height_gate", "full, height gate"))
    for protocol, suffix, caption in protocols:
        curves = {run: both[protocol] for run, both in reports.items()}
        plot_pr(curves, Path(out_dir) / f"{name}{suffix}.png", f"{title} ({caption})", classes)
    return _write(
        Path(out_dir),
        name,
        {
            "settings": settings,
            "train_images": len(train),
            "test_images": len(test),
            "fit_seconds": timings,
            "results": _summaries(reports),
            "reports": reports,
        },
    )


def run_fig6(out_dir: Path, reduced: bool) -> dict:
    """Fig. 6: the four-class detector trained with sharing (exhaustive search) and
    without (``search="none"``), PR per class on the same test scans."""
    classes = ("chair", "monitor", "desk", "sofa")
    train, test = _dut3d(reduced, classes)
    settings = _config(reduced, use_height=True)  # evaluated with and without the gate
    runs = {
        name: (train, test, {**settings, "search": search})
        for name, search in (("sharing", "exhaustive"), ("no sharing", "none"))
    }
    return _compare(out_dir, "fig6", "Fig. 6: sharing vs no sharing", classes, runs, settings)


def run_fig13(out_dir: Path, reduced: bool) -> dict:
    """Fig. 13: chair and monitor detectors trained on BA images and on depth images
    of the same scans, and (our addition) on both as one two-channel image."""
    classes = ("chair", "monitor")
    kinds = (("BA", "bearing_angle"), ("depth", "depth"), ("BA + depth", "bearing_angle+depth"))
    runs = {
        name: (*_dut3d(reduced, classes, kind), _config(reduced, image_kind=kind))
        for name, kind in kinds
    }
    title = "Fig. 13: BA vs depth images"
    return _compare(out_dir, "fig13", title, classes, runs, _config(reduced))


def _multiview_split(reduced: bool):
    """The paper's Fig. 10 split: per view, 7 scans train and 3 test (84 / 36)."""
    folder = ensure_preset("dut3d-multiview")
    names = sorted(p.stem for p in folder.glob("*.npz"))
    # Names are chair_vVV_II: view VV, index II (0-9) within the view. Reduced: 4 + 2.
    index = {n: int(n.rsplit("_", 1)[1]) for n in names}
    n_train, n_test = (4, 2) if reduced else (7, 3)
    train = [n for n in names if index[n] < n_train]
    test = [n for n in names if n_train <= index[n] < n_train + n_test]
    return (
        load_dataset(folder, train, ("chair",)),
        load_dataset(folder, test, ("chair",)),
    )


def run_fig10(out_dir: Path, reduced: bool) -> dict:
    """Fig. 10: view-invariant chair detectors from 12, 6, 4 and 2 view classes (the
    paper's label maps), best-first search as in the paper's Fig. 11."""
    train, test = _multiview_split(reduced)
    settings = _config(reduced, search="best_first")
    runs = {f"{n} views": (train, test, {**settings, "n_views": n}) for n in (12, 6, 4, 2)}
    title = "Fig. 10: multiview chairs"
    return _compare(out_dir, "fig10", title, ("chair",), runs, settings)
