"""The service's tasks: plain functions of paths and plain values that return JSON-able
dicts, submitted to the worker pool (:mod:`workers.pool`). They never open the database,
so they run unchanged on a remote Dask worker that mounts the data folder.

A stored detector is content-addressed: ``<detector_dir>/<SHA-256 of the .npz>.npz``
and its sidecar ``.json``. A path therefore always names the same bytes, which lets a
worker keep the detectors it loaded.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

from models.detection.artifact import sha256_bytes, sidecar_path
from models.detection.detector import Detector
from models.scan.formats.npz import read_npz_bytes
from workers.detectors import detect_scan, train_detector
from workers.experiments.datasets import ensure_preset

#: The simulated preset the default detector is trained on, and its split.
BOOTSTRAP_PRESET = "dut3d"


class CorruptedFileError(RuntimeError):
    """A stored file no longer matches its SHA-256."""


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
) -> dict:
    """The detection result (:func:`~workers.detectors.detect_scan`, with segmentation) of
    the stored detector ``model_path`` on the scan archive at ``scan_path``, whose bytes
    must hash to ``scan_sha256`` (else :class:`CorruptedFileError`). The result's
    ``detector`` is ``detector_name``."""
    data = Path(scan_path).read_bytes()
    if hashlib.sha256(data).hexdigest() != scan_sha256:
        raise CorruptedFileError(f"{scan_path} does not match its SHA-256 {scan_sha256}")
    scan = read_npz_bytes(data, max_uncompressed_bytes=max_uncompressed_bytes)
    return detect_scan(_stored_detector(model_path), detector_name, scan)


def train_default_detector(
    dataset_root: str, detector_dir: str, n_scenes: int, seed: int, options: dict
) -> dict:
    """Simulate the ``dut3d`` preset (``n_scenes`` scans, ``seed``) under
    ``dataset_root`` unless it is there already, train a detector with both stages on
    its train split, and store it in ``detector_dir``. ``options`` override
    :data:`~models.detection.training.TRAINING_DEFAULTS`; its ``reclassify`` entry (a
    dict) overrides :data:`~models.reclassify.cascade.CASCADE_DEFAULTS`. Returns the
    training summary of :func:`~workers.detectors.train_detector`, whose ``model`` is the
    stored .npz path."""
    options = dict(options)
    reclassify = options.pop("reclassify", {})
    # One process: a Dask worker is a daemon process and cannot start a process pool.
    dataset = ensure_preset(BOOTSTRAP_PRESET, seed, n_scenes, workers=1, root=Path(dataset_root))
    scratch = Path(detector_dir) / f"training-{os.getpid()}.npz"
    summary = train_detector(dataset, scratch, seed=seed, reclassify=reclassify, **options)
    summary["model"] = str(store_detector_files(scratch, Path(detector_dir)))
    return summary
