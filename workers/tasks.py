"""The service's tasks: plain functions of paths and plain values that return JSON-able
dicts, submitted to the worker pool (:mod:`workers.pool`). They never open the database,
so they run unchanged on a remote Dask worker that mounts the data folder.

A stored detector is content-addressed: ``<detector_dir>/<SHA-256 of the .npz>.npz``
and its sidecar ``.json``. A path therefore always names the same bytes, which lets a
worker keep the detectors it loaded.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

from models.atomic_write import write_bytes_atomic
from models.detection.artifact import ArtifactError, sha256_bytes, sidecar_path
from models.detection.detector import DetectionSettings, Detector, check_mirror_views
from models.detection.images import IMAGE_KINDS
from models.detection.training import TRAINING_DEFAULTS, check_probe_options
from models.progress import Progress
from models.reclassify.cascade import CASCADE_DEFAULTS
from models.rgbd.frame import RGBDFrame
from models.rgbd.recognition import Recognizer
from models.scan.formats.npz import read_npz_bytes
from models.scan.polar import ScanValidationError
from workers.detectors import (
    AS_TRAINED,
    DetectionOptions,
    detect_scan,
    evaluate_detector,
    train_detector,
)
from workers.experiments.datasets import ensure_preset
from workers.recognizers import segmentation_result
from workers.task_progress import task_progress

#: The simulated preset the default detector is trained on (its train split).
BOOTSTRAP_PRESET = "dut3d"

#: Keys of a training's ``options`` besides :data:`TRAINING_DEFAULTS`'s: arguments of
#: :func:`~workers.detectors.train_detector`; ``reclassify`` is an object of
#: :data:`CASCADE_DEFAULTS` keys, or null for the voting stage only; ``mirror_average``
#: is the detection setting (``DetectionSettings``) the detector is trained with.
TRAINING_ARGUMENTS = (
    "reclassify",
    "calibrate",
    "classes",
    "n_views",
    "image_kind",
    "mirror_average",
    "mirror_scans",
)

#: Training options that must be booleans.
BOOLEAN_OPTIONS = ("calibrate", "probes", "mirror_average", "mirror_scans")

#: Prefix of the files a training or an upload writes in the detector folder before
#: they get their content address; what a crash leaves is removed at start-up.
SCRATCH_PREFIX = ".scratch-"


class StoredFileError(RuntimeError):
    """A stored file is missing, unreadable, or no longer matches its SHA-256."""


def check_training_options(options: dict) -> None:
    """Raise ``ValueError`` naming the keys of ``options`` that training does not take,
    one of :data:`BOOLEAN_OPTIONS` that is not a boolean, an
    ``image_kind`` it does not know, an ``image_kind`` and ``probes`` that do not go
    together, or ``mirror_average`` with ``n_views``."""
    unknown = set(options) - set(TRAINING_DEFAULTS) - set(TRAINING_ARGUMENTS)
    reclassify = options.get("reclassify") or {}
    if not isinstance(reclassify, dict):
        raise ValueError("training option reclassify must be an object or null")
    unknown |= {f"reclassify.{key}" for key in set(reclassify) - set(CASCADE_DEFAULTS)}
    if unknown:
        raise ValueError(f"unknown training options {sorted(unknown)}")
    for key in BOOLEAN_OPTIONS:
        if not isinstance(options.get(key, False), bool):
            raise ValueError(f"training option {key} must be true or false, got {options[key]!r}")
    if options.get("image_kind", IMAGE_KINDS[0]) not in IMAGE_KINDS:
        raise ValueError(
            f"training option image_kind must be one of {list(IMAGE_KINDS)}, "
            f"got {options['image_kind']!r}"
        )
    kind, probes = options.get("image_kind", IMAGE_KINDS[0]), options.get("probes", False)
    check_probe_options(kind, probes)
    check_mirror_views(options.get("mirror_average", False), options.get("n_views"))


def _read_verified(path: str, sha256: str) -> bytes:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise StoredFileError(f"{path}: {exc.strerror or exc}") from exc
    if sha256_bytes(data) != sha256:
        raise StoredFileError(f"{path} does not match its SHA-256 {sha256}")
    return data


def scratch_path(detector_dir: Path) -> Path:
    """A fresh scratch .npz path in ``detector_dir`` (unique across hosts)."""
    return Path(detector_dir) / f"{SCRATCH_PREFIX}{uuid.uuid4().hex}.npz"


def remove_scratch_files(detector_dir: Path) -> None:
    """Remove the scratch files and folders a crash left in ``detector_dir``."""
    for path in Path(detector_dir).glob(f"{SCRATCH_PREFIX}*"):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)


def store_detector_files(model: Path, detector_dir: Path) -> Path:
    """Move ``model`` (.npz) and its sidecar to their content address in
    ``detector_dir``; returns the new .npz path. Each move is an atomic rename, and the
    sidecar goes last, so a reader that finds it finds the archive too."""
    model, detector_dir = Path(model), Path(detector_dir)
    target = detector_dir / f"{sha256_bytes(model.read_bytes())}.npz"
    detector_dir.mkdir(parents=True, exist_ok=True)
    os.replace(model, target)
    os.replace(sidecar_path(model), sidecar_path(target))
    return target


@lru_cache(maxsize=4)
def _stored_detector(model_path: str) -> Detector:
    # Safe to cache by path: stored detectors are content-addressed (module docstring).
    return Detector.load(model_path)


def detect_stored_scan(
    model_path: str,
    detector_name: str,
    scan_path: str,
    scan_sha256: str,
    max_uncompressed_bytes: int,
    options: DetectionOptions = AS_TRAINED,
) -> dict:
    """The detection result (:func:`~workers.detectors.detect_scan`, with segmentation and
    ``options``) of the stored detector ``model_path`` on the scan archive at
    ``scan_path``, whose bytes must hash to ``scan_sha256``. The result's ``detector`` is
    ``detector_name``. A stored file that cannot be used raises :class:`StoredFileError`."""
    data = _read_verified(scan_path, scan_sha256)
    try:
        scan = read_npz_bytes(data, max_uncompressed_bytes=max_uncompressed_bytes)
        detector = _stored_detector(model_path)
    except (ScanValidationError, ArtifactError) as exc:
        raise StoredFileError(str(exc)) from exc
    return detect_scan(detector, detector_name, scan, options=options)


@lru_cache(maxsize=4)
def _stored_recognizer(model_path: str) -> Recognizer:
    return Recognizer.load(model_path)  # content-addressed, as detectors


def segment_frame_task(frame: RGBDFrame) -> dict:
    """``scandet segment --json``'s result for ``frame`` (it has its pose)."""
    return segmentation_result(frame)


def recognize_frame_task(
    model_path: str, recognizer_name: str, frame: RGBDFrame, threshold: float | None
) -> dict:
    """The recognition result (:meth:`~models.rgbd.recognition.Recognizer.recognize`) of
    the stored recognizer ``model_path`` on ``frame``, with ``recognizer`` set to
    ``recognizer_name``. A stored file that cannot be used raises
    :class:`StoredFileError`."""
    try:
        recognizer = _stored_recognizer(model_path)
    except ArtifactError as exc:
        raise StoredFileError(str(exc)) from exc
    return {"recognizer": recognizer_name, **recognizer.recognize(frame, threshold)}


def train_and_store(
    dataset: Path, detector_dir: str, seed: int, options: dict, progress: Progress | None
) -> dict:
    """Train a detector on ``dataset`` (its train split) as the service does, with the
    service's training ``options`` (:func:`check_training_options`: ``reclassify``,
    default ``{}``, and ``mirror_average`` become the second stage's options and a
    detection setting; the rest go to :func:`~workers.detectors.train_detector`), and
    store it in ``detector_dir`` under its content address. Returns the training
    summary, whose ``model`` is the stored .npz path."""
    options = dict(options)
    reclassify = options.pop("reclassify", {})
    settings = DetectionSettings(mirror_average=options.pop("mirror_average", False))
    scratch = scratch_path(Path(detector_dir))
    try:
        summary = train_detector(
            dataset,
            scratch,
            seed=seed,
            settings=settings,
            reclassify=reclassify,
            progress=progress,
            **options,
        )
        summary["model"] = str(store_detector_files(scratch, Path(detector_dir)))
    finally:
        scratch.unlink(missing_ok=True)
        sidecar_path(scratch).unlink(missing_ok=True)
    return summary


def train_default_detector(
    dataset_root: str,
    detector_dir: str,
    n_scenes: int,
    seed: int,
    options: dict,
    difficult: float | None = None,
) -> dict:
    """Simulate the ``dut3d`` preset (``n_scenes`` scans, ``seed``, objects flagged
    ``difficult`` as :func:`~models.sim.laser_dataset.is_difficult` says) under
    ``dataset_root`` unless it is there already, train a detector on its train split
    and store it in ``detector_dir``. ``options``: as for :func:`train_on_items`. Returns
    the training summary of :func:`~workers.detectors.train_detector`, whose ``model`` is
    the stored .npz path."""
    progress = task_progress()
    # One process: a Dask worker is a daemon process and cannot start a process pool.
    dataset = ensure_preset(
        BOOTSTRAP_PRESET,
        seed,
        n_scenes,
        workers=1,
        root=Path(dataset_root),
        progress=progress,
        difficult=difficult,
    )
    return train_and_store(dataset, detector_dir, seed, options, progress)


def write_dataset_folder(folder: str, items: Sequence[dict], n_views: int) -> Path:
    """The dataset folder (DESIGN.md) of ``items`` at ``folder``, written unless it is
    there already (its name must therefore change with its content).

    Each item is ``{"name", "scan_path", "scan_sha256", "annotation", "split"}``: it
    becomes ``NAME.npz`` (the scan's bytes, verified against ``scan_sha256``) and
    ``NAME.json`` (the LabelMe document). When any item is marked, ``test.txt`` lists the
    ``test`` items and ``train.txt`` all the others, so that a test item is never
    trained on. ``dataset.json`` records ``n_views``, the views the annotations count.
    The folder is written beside itself and renamed into place, so a half-written one is
    never taken for whole."""
    folder = Path(folder)
    if (folder / "dataset.json").exists():
        return folder
    partial = folder.with_name(f"{folder.name}.partial-{uuid.uuid4().hex}")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    for item in items:
        data = _read_verified(item["scan_path"], item["scan_sha256"])
        (partial / f"{item['name']}.npz").write_bytes(data)
        (partial / f"{item['name']}.json").write_text(json.dumps(item["annotation"], indent=1))
    if any(item["split"] is not None for item in items):
        test = [item["name"] for item in items if item["split"] == "test"]
        train = [item["name"] for item in items if item["split"] != "test"]
        for split, names in (("train", train), ("test", test)):
            (partial / f"{split}.txt").write_text("".join(f"{name}\n" for name in names))
    manifest = {"source": "scandet datasets API", "images": len(items), "n_views": n_views}
    write_bytes_atomic(partial / "dataset.json", json.dumps(manifest).encode())
    try:
        partial.rename(folder)
    except OSError:
        # Another task wrote the same folder first; it holds the same content.
        shutil.rmtree(partial, ignore_errors=True)
    return folder


def train_on_items(
    folder: str, items: Sequence[dict], n_views: int, detector_dir: str, seed: int, options: dict
) -> dict:
    """Train a detector on the dataset of ``items`` (:func:`write_dataset_folder` at
    ``folder``; its train split, or every item when none is marked) and store it in
    ``detector_dir``. ``options`` override
    :data:`~models.detection.training.TRAINING_DEFAULTS` and may hold the arguments
    :data:`TRAINING_ARGUMENTS`; ``reclassify`` (default ``{}``: the reclassifier's
    defaults) overrides :data:`~models.reclassify.cascade.CASCADE_DEFAULTS`, null trains
    the voting stage only. Returns the summary of :func:`train_default_detector`."""
    dataset = write_dataset_folder(folder, items, n_views)
    return train_and_store(dataset, detector_dir, seed, options, task_progress())


def evaluate_on_items(
    model_path: str,
    detector_name: str,
    folder: str,
    items: Sequence[dict],
    n_views: int,
    out_dir: str,
    split: str | None,
    protocol: str,
    options: DetectionOptions = AS_TRAINED,
) -> dict:
    """The report of :func:`~workers.detectors.evaluate_detector` (``protocol``,
    ``options``) for the stored detector ``model_path`` on the dataset of ``items``
    (``split``: None for ``test`` when marked, else every item), with ``detector`` set
    to ``detector_name``; its PNG plots are written to ``out_dir``."""
    dataset = write_dataset_folder(folder, items, n_views)
    report = evaluate_detector(
        Path(model_path),
        dataset,
        Path(out_dir),
        split,
        progress=task_progress(),
        protocol=protocol,
        options=options,
    )
    report["detector"] = detector_name
    return report
