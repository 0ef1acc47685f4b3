"""Train, run and evaluate RGB-D recognizers (paper 001) on files: the functions behind
``scandet train-recognizer``, ``recognize`` and ``evaluate-recognizer``.

A dataset folder holds DESIGN.md RGB-D frames, each with its LabelMe ``NAME.json`` (the
``fusion`` preset's output, or a user's own annotated frames) and optional ``SPLIT.txt``
name lists. Every frame needs its ``NAME.pose.json``: the segmentation removes the
floor the pose implies.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic
from models.dataset.contact_sheet import dataset_items
from models.dataset.labelme import read_annotation
from models.detection.artifact import dataset_digest
from models.evaluation.plots import figure, save_png
from models.evaluation.rejection import rejection_curves
from models.rgbd.frame import FRAME_SUFFIXES, FrameError, RGBDFrame, read_frame
from models.rgbd.recognition import (
    Example,
    RecognitionSettings,
    Recognizer,
    fit_recognizer,
    frame_examples,
)
from models.rgbd.segmentation import SegmentationSettings, segment_frame
from workers.detectors import load_named, split_names

#: The files of an annotated frame that the dataset digest covers (those that exist).
FRAME_FILES = (*FRAME_SUFFIXES, ".json")


def frame_names(folder: Path, split: str | None, default: str) -> tuple[str, list[str]]:
    """The split used and the annotated frames in it (``NAME.json`` beside
    ``NAME.color.png`` or ``.color.jpg``), sorted; ``split`` as
    :func:`~workers.detectors.split_names`."""
    chosen, names = split_names(folder, split, default)
    annotated = {
        annotation.name[: -len(".json")]
        for color, annotation in dataset_items(folder)
        if color.name.endswith((".color.png", ".color.jpg"))
    }
    if names is None:
        return chosen, sorted(annotated)
    missing = [n for n in names if n not in annotated]
    if missing:
        raise ValueError(
            f"{folder}: {len(missing)} frames of {chosen}.txt have no NAME.color.png (or "
            f".jpg) + NAME.json, e.g. {missing[0]}"
        )
    return chosen, list(names)


def _examples_of(args) -> tuple[list[Example], list[str]]:
    folder, name, settings, segmentation = args
    frame, annotation = read_frame(folder / name), read_annotation(folder / f"{name}.json")
    try:
        return frame_examples(name, frame, annotation, settings, segmentation)
    except FrameError as exc:
        raise FrameError(f"{folder / name}: {exc}") from None


def dataset_examples(
    folder: Path,
    names: Sequence[str],
    settings: RecognitionSettings,
    segmentation: SegmentationSettings | None = None,
    workers: int = 1,
    progress: Callable[[int], object] | None = None,
) -> tuple[list[Example], list[str]]:
    """Examples of the frames ``names`` of ``folder`` (in order) and the objects left out,
    computed in ``workers`` processes."""
    jobs = [(Path(folder), name, settings, segmentation) for name in names]
    examples, left_out = [], []

    def collect(results):
        for found, missed in results:
            examples.extend(found)
            left_out.extend(missed)
            if progress is not None:
                progress(1)

    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(workers) as pool:
            collect(pool.map(_examples_of, jobs, chunksize=4))
    else:
        collect(map(_examples_of, jobs))
    return examples, left_out


def train_recognizer(
    dataset: Path,
    out: Path,
    split: str | None = None,
    settings: RecognitionSettings | None = None,
    workers: int = 1,
    progress: Callable[[int], object] | None = None,
) -> dict:
    """Fit a recognizer on the annotated frames of ``dataset`` (split ``split``, default
    ``train`` when listed) and save it to ``out`` (.npz + .json). Returns a summary."""
    dataset, out = Path(dataset), Path(out)
    if out.suffix != ".npz":
        raise ValueError(f"--out {out}: a recognizer file must end in .npz")
    settings = settings or RecognitionSettings()
    start = time.perf_counter()
    chosen, names = frame_names(dataset, split, "train")
    if not names:
        raise ValueError(f"{dataset}: no annotated frames (NAME.color.png + NAME.json) in {chosen}")
    examples, left_out = dataset_examples(dataset, names, settings, None, workers, progress)
    files = [path for n in names for s in FRAME_FILES if (path := dataset / f"{n}{s}").exists()]
    training = {
        "dataset": {
            "path": str(dataset.resolve()),
            "split": chosen,
            "frames": len(names),
            "sha256": dataset_digest(files),
            "left_out": len(left_out),
        }
    }
    recognizer = fit_recognizer(examples, settings, training=training)
    digest = recognizer.save(out)
    return {
        "model": str(out),
        "npz_sha256": digest,
        "seconds": round(time.perf_counter() - start, 1),
        "classes": recognizer.classes,
        "modalities": list(settings.modalities),
        "training": recognizer.training,
        "left_out": left_out,
    }


def segmentation_result(
    frame: RGBDFrame,
    floor_plane: np.ndarray | None = None,
    settings: SegmentationSettings | None = None,
) -> dict:
    """``scandet segment --json``'s result: DESIGN.md's ``{"hypotheses": [{"mask",
    "box3d", "n_points"}]}`` plus the fitted ``floor_plane`` and ``timings_ms``.
    ``floor_plane`` defaults to the one the frame's pose implies."""
    plane = frame.floor_plane() if floor_plane is None else floor_plane
    start = time.perf_counter()
    segmentation = segment_frame(frame.points(), plane, settings)
    elapsed_ms = round((time.perf_counter() - start) * 1e3, 1)
    return {
        **segmentation.to_json(),
        "floor_plane": [round(float(v), 5) for v in segmentation.floor_plane],
        "timings_ms": {"segment": elapsed_ms},
    }


def recognize_files(model: Path, frames: Sequence[Path], threshold: float | None = None):
    """Yield one result per frame (:meth:`Recognizer.recognize` + ``frame`` and
    ``recognizer``)."""
    recognizer, name = load_named(model, Recognizer.load)
    for path in frames:
        try:
            result = recognizer.recognize(read_frame(path), threshold)
        except FrameError as exc:
            raise FrameError(f"{path}: {exc}") from None
        yield {"frame": str(path), "recognizer": name, **result}


def evaluate_recognizer(
    model: Path,
    dataset: Path,
    out: Path,
    split: str | None = None,
    workers: int = 1,
    progress: Callable[[int], object] | None = None,
) -> dict:
    """Recognise the annotated objects of ``dataset``'s ``split`` (default ``test``) and
    write ``out/report.json`` and ``out/rejection.png``. Objects the segmentation misses
    are listed apart (``left_out``), as are, counted by label, objects of classes the
    recognizer does not know (``unknown_labels``); the others are classified as training
    saw them."""
    recognizer, name = load_named(model, Recognizer.load)
    chosen, names = frame_names(Path(dataset), split, "test")
    examples, left_out = dataset_examples(
        Path(dataset), names, recognizer.settings, recognizer.segmentation, workers, progress
    )
    unknown = Counter(e.label for e in examples if e.label not in recognizer.classes)
    report = recognition_report(recognizer, [e for e in examples if e.label in recognizer.classes])
    report.update(
        {
            "recognizer": name,
            "dataset": {
                "path": str(Path(dataset).resolve()),
                "split": chosen,
                "frames": len(names),
            },
            "left_out": left_out,
            "unknown_labels": dict(sorted(unknown.items())),
        }
    )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plot_rejection({name: report}, out / "rejection.png")
    write_bytes_atomic(out / "report.json", (json.dumps(report, indent=1) + "\n").encode())
    return report


def recognition_report(recognizer: Recognizer, examples: Sequence[Example]) -> dict:
    """Accuracy (no rejection), accuracy and acceptance at the recognizer's threshold,
    per-class recall, the confusion counts and the rejection curves of ``examples``."""
    if not len(examples):
        raise ValueError(
            "nothing to evaluate: no object of the split was segmented, or none is of a "
            "class the recognizer knows"
        )
    truth = np.array([e.label for e in examples])
    unknown = sorted(set(truth) - set(recognizer.classes))
    if unknown:
        raise ValueError(f"classes the recognizer was not trained on: {', '.join(unknown)}")
    X = recognizer.features([e.descriptors for e in examples])
    confidence = recognizer.classifier.predict_proba(X).max(axis=1)
    predicted, accepted = recognizer.classifier.decide(X)
    correct = predicted == truth
    present = [c for c in recognizer.classes if (truth == c).any()]
    confusion = {c: dict(Counter(predicted[truth == c].tolist())) for c in present}
    return {
        "n_objects": len(examples),
        "accuracy": float(correct.mean()),
        "rejection_threshold": recognizer.settings.rejection_threshold,
        "accepted": float(accepted.mean()),
        "accuracy_accepted": float(correct[accepted].mean()) if accepted.any() else None,
        "classes": {
            c: {"n": int((truth == c).sum()), "recall": float(correct[truth == c].mean())}
            for c in present
        },
        "confusion": confusion,
        "curves": rejection_curves(correct, confidence),
    }


def plot_rejection(reports: dict[str, dict], path: Path) -> Path:
    """Fig. 4's two panels: rejection ratio and recognition ratio over the threshold, one
    line per report (``{name: report}``)."""
    fig, axes = figure(2, (10.0, 4.0))
    draw_rejection(axes, reports)
    return save_png(fig, path)


def draw_rejection(axes, reports: dict[str, dict], title: str | None = None) -> None:
    """:func:`plot_rejection`'s two panels on ``axes`` (left, right)."""
    left, right = axes
    for name, report in reports.items():
        curves = report["curves"]
        left.plot(curves["threshold"], curves["rejection_ratio"], marker=".", label=name)
        recognition = [np.nan if v is None else v for v in curves["recognition_ratio"]]
        right.plot(curves["threshold"], recognition, marker=".", label=name)
    for axis, label in ((left, "rejection ratio"), (right, "recognition ratio")):
        axis.set_xlabel("rejection threshold")
        axis.set_ylabel(label)
        axis.set_xlim(0, 1)
        axis.set_ylim(0, 1.02)
        axis.grid(alpha=0.3)
    right.legend(loc="lower right", fontsize=8)
    if title:
        left.set_title(title, fontsize=9, loc="left")
