"""``fusion``: paper 001's experiments (Sec. 3, Fig. 4): rejection ratio and recognition
ratio over the rejection threshold for SIFT, hue, 3-D (surflet) and fused descriptors.

On the simulated ``fusion`` database (:mod:`models.sim.rgbd_dataset`; 4 frames per
view, the paper took 100):

- two series: the first's 7 objects of cabinet, chair and sofa (objects 0-6), and all
  53 objects of the 7 classes (the paper's second series used "objects from all 7
  classes");
- two settings: *recognition* (views 0 and 60 deg, even frames train, odd frames test)
  and *generalisation* (train on views 0 and 60 deg, test on 120 and 300 deg);
- four descriptors: ``sift``, ``hue``, ``surflet`` (3-D) and ``fusion`` (all three
  concatenated), each its own recognizer (vocabularies and perceptron) with the default
  :class:`~models.rgbd.recognition.RecognitionSettings`.

Every frame is segmented as at recognition time and each annotated object takes its
best-overlapping hypothesis (:func:`~models.rgbd.recognition.frame_examples`), so the
classifiers see imperfect segments, as the paper's did. Writes ``fusion.json`` (per
series, setting and descriptor: accuracy, the rejection ratio at 0.5 and at 0.95 - the
highest threshold below 1, where the paper's "maximum rejection ratio" must be read -
and the curves) and ``fusion.png`` (Fig. 4's two panels for each series and setting). Reduced: the
first series only, on its 42 samples.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

from models.atomic_write import write_bytes_atomic
from models.detection.training import read_split
from models.evaluation.plots import figure, save_png
from models.rgbd.recognition import RecognitionSettings, fit_recognizer
from models.sim.rgbd_dataset import SERIES1, fusion_catalogue
from workers.experiments.datasets import ensure_preset
from workers.recognizers import dataset_examples, draw_rejection, recognition_report

SETTINGS = {
    "recognition": ("train", "test"),
    "generalization": ("generalization_train", "generalization_test"),
}
DESCRIPTORS = {
    "sift": ("sift",),
    "hue": ("hue",),
    "surflet": ("surflet",),
    "fusion": ("sift", "hue", "surflet"),
}
#: Processes describing the frames.
WORKERS = 2
#: The paper's reading points: a middle threshold and the highest one below 1.
READ_AT = (0.5, 0.95)


def _series(reduced: bool) -> dict[str, int]:
    """Series name -> number of objects (the catalogue lists series 1 first)."""
    series = {"series1": sum(SERIES1.values())}
    if not reduced:
        series["series2"] = len(fusion_catalogue())
    return series


def _object_id(name: str) -> int:
    """The object of a frame named ``objNN_CLASS_vV_fFFF``."""
    return int(name[3:5])


def run(out_dir: Path, reduced: bool) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    series = _series(reduced)
    n_samples = 6 * max(series.values())
    folder = ensure_preset("fusion", 0, n_samples)
    settings = RecognitionSettings()
    splits = {name: read_split(folder, name) for pair in SETTINGS.values() for name in pair}
    needed = sorted({n for names in splits.values() for n in names})
    start = time.perf_counter()
    examples, left_out = dataset_examples(folder, needed, settings, workers=WORKERS)
    by_frame: dict[str, list] = {}
    for example in examples:
        by_frame.setdefault(example.name, []).append(example)
    describe_s = time.perf_counter() - start

    results = {}
    for series_name, n_objects in series.items():
        for setting, (train_split, test_split) in SETTINGS.items():
            train, test = (
                [e for n in splits[split] if _object_id(n) < n_objects for e in by_frame.get(n, [])]
                for split in (train_split, test_split)
            )
            reports = {}
            for descriptor, modalities in DESCRIPTORS.items():
                recognizer = fit_recognizer(train, replace(settings, modalities=modalities))
                report = recognition_report(recognizer, test)
                curves = report["curves"]
                at = {t: curves["rejection_ratio"][curves["threshold"].index(t)] for t in READ_AT}
                reports[descriptor] = {
                    "accuracy": report["accuracy"],
                    **{f"rejection_ratio_at_{t}": at[t] for t in READ_AT},
                    "classes": report["classes"],
                    "curves": curves,
                }
            key = f"{series_name}_{setting}"
            results[key] = {"n_train": len(train), "n_test": len(test), "descriptors": reports}

    fig, axes = figure(2, (10.0, 3.6 * len(results)), nrows=len(results))
    for row, (key, result) in enumerate(results.items()):
        title = f"{key}: {result['n_train']} training / {result['n_test']} test objects"
        draw_rejection(axes[2 * row : 2 * row + 2], result["descriptors"], title)
    fig.tight_layout()
    save_png(fig, out_dir / "fusion.png")
    summary = {
        "experiment": "fusion",
        "reduced": reduced,
        "dataset": {"preset": "fusion", "seed": 0, "samples": n_samples},
        "frames_described": len(needed),
        "objects_not_segmented": len(left_out),
        "describe_seconds_per_frame": round(describe_s * WORKERS / max(len(needed), 1), 3),
        "settings": settings.to_json(),
        "results": results,
    }
    write_bytes_atomic(out_dir / "fusion.json", (json.dumps(summary, indent=1) + "\n").encode())
    return summary
