"""Detection time per scan, on one core, with a detector trained on the dut3d preset.

    .venv/bin/python bench/bench_detection.py [--quick] [--no-write]

Trains once (``models.detection.training.TRAINING_DEFAULTS``, or a small configuration with
``--quick``) on the preset's train split, then times ``Detector.detect`` on test scans:

* the trained detector as ``scandet detect`` runs it (its own pyramid, active levels per
  label, range and height gates), and the floor fit the height gate needs;
* the issue's reference case: the same model on 3 pyramid levels (1.0, 0.8, 0.64);
* the fragment maps alone, ours (shared window norms, direct sums for small fragments)
  next to the obvious peer: one ``cv2.matchTemplate(TM_CCOEFF_NORMED)`` per fragment,
  cubed and shifted;
* a detector trained the same way on the two-channel ``bearing_angle+depth`` image, on
  both pyramids (its fragments come from either channel: more filtered images per level);
* the service's ``default`` detector, trained as its bootstrap trains it (the preset
  with difficult objects flagged, ``app.settings.with_service_defaults``: BA, depth and
  height with metric probes, 600 rounds at shrinkage 0.25, calibrated, mirror-averaged
  score maps, both stages, trained on the mirror images of the scans as well;
  ``--quick``: the small configuration's sizes),
  ``Detector.detect`` as the service calls it, on images of its kind, and its voting
  stage with and without the mirror averaging.

Writes section "detection" of docs/PERFORMANCE.md.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from report import machine, update_section  # noqa: E402

from app.settings import Settings, with_service_defaults  # noqa: E402
from models.detection.detector import Detector  # noqa: E402
from models.detection.fragments import apply_filter, feature_maps  # noqa: E402
from models.detection.height_gate import scan_floor  # noqa: E402
from models.detection.training import (  # noqa: E402
    TRAINING_DEFAULTS,  # noqa: E402
    fit_detector,
    load_dataset,
    read_split,
)
from models.scan.formats.npz import read_npz  # noqa: E402
from workers.experiments.datasets import ensure_preset  # noqa: E402
from workers.tasks import train_and_store  # noqa: E402

TARGET_MS = 300.0
REFERENCE_SCALES = (1.0, 0.8, 0.64)
QUICK = {"n_fragments": 600, "n_rounds": 60, "n_thresholds": 100, "bootstrap_rounds": 0}


def matchtemplate_maps(image: np.ndarray, dictionary) -> np.ndarray:
    """The peer: Eq. (6) maps with one OpenCV normalised correlation per fragment."""
    image = np.ascontiguousarray(image, dtype=np.float32)
    out = np.zeros((len(dictionary),) + image.shape, dtype=np.float32)
    filtered = {}
    for j in range(len(dictionary)):
        f = int(dictionary.filter_index[j])
        if f not in filtered:
            filtered[f] = apply_filter(image, f)
        patch = dictionary.patch(j)
        half = patch.shape[0] // 2
        ncc = cv2.matchTemplate(filtered[f], patch, cv2.TM_CCOEFF_NORMED) ** 3
        dr, dc = (int(v) for v in dictionary.offset[j])
        # valid[r, c] is the fragment centred at (r + half, c + half); it votes at
        # (r + half - dr, c + half - dc).
        rows, cols = ncc.shape
        r0, c0 = half - dr, half - dc
        dst_r = slice(max(0, r0), min(image.shape[0], r0 + rows))
        dst_c = slice(max(0, c0), min(image.shape[1], c0 + cols))
        src_r = slice(dst_r.start - r0, dst_r.stop - r0)
        src_c = slice(dst_c.start - c0, dst_c.stop - c0)
        if dst_r.start < dst_r.stop and dst_c.start < dst_c.stop:
            out[j, dst_r, dst_c] = ncc[src_r, src_c]
    return out


#: Each scan is timed this many times and its fastest run kept (as ``timeit`` advises:
#: slower runs measure the other tenants of a shared machine, not the code).
REPEATS = 3


def _median_ms(function, items) -> float:
    """Median over ``items`` of the fastest of :data:`REPEATS` runs, in ms."""
    times = []
    for item in items:
        runs = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            function(item)
            runs.append(time.perf_counter() - start)
        times.append(min(runs))
    return float(np.median(times) * 1e3)


def _detect_ms(detector, test) -> tuple[float, float]:
    """(trained pyramid, 3 reference levels) detection ms of ``detector`` on ``test``."""
    full = _median_ms(lambda item: detector.detect(item.image, item.depth, item.floor), test)
    reference = _median_ms(
        lambda item: detector.detect(item.image, item.depth, item.floor, scales=REFERENCE_SCALES),
        test,
    )
    return full, reference


def service_default(folder: Path, options: dict) -> tuple[Detector, float]:
    """The service's ``default`` detector trained with ``options`` on ``folder``'s train
    split as its bootstrap trains it (both stages), and the seconds the training took."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary = train_and_store(folder, tmp, 0, options, progress=None)
        seconds = time.perf_counter() - start
        return Detector.load(summary["model"]), seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small model, 4 test scans")
    parser.add_argument("--scans", type=int, default=12, help="test scans timed")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    folder = ensure_preset("dut3d")
    train = load_dataset(folder, read_split(folder, "train"))
    config = QUICK if args.quick else TRAINING_DEFAULTS
    start = time.perf_counter()
    detector = fit_detector(train, rng=0, **config)
    train_s = time.perf_counter() - start
    test = load_dataset(folder, read_split(folder, "test")[: 4 if args.quick else args.scans])
    shape = test[0].image.shape
    _ = [item.floor for item in test]  # fitted on first use: not inside the timings

    full_ms, reference_ms = _detect_ms(detector, test)
    scans = [read_npz(folder / f"{item.name}.npz") for item in test]
    floor_ms = _median_ms(scan_floor, scans)
    ours_maps_ms = _median_ms(lambda item: feature_maps(item.image, detector.dictionary), test)
    peer_maps_ms = _median_ms(
        lambda item: matchtemplate_maps(item.image, detector.dictionary), test
    )
    same = np.abs(
        feature_maps(test[0].image, detector.dictionary)
        - matchtemplate_maps(test[0].image, detector.dictionary)
    ).max()
    both_kind = "bearing_angle+depth"
    both_train = load_dataset(folder, read_split(folder, "train"), image_kind=both_kind)
    both = fit_detector(both_train, rng=0, image_kind=both_kind, **config)
    both_test = load_dataset(folder, [item.name for item in test], image_kind=both_kind)
    _ = [item.floor for item in both_test]
    both_full_ms, both_reference_ms = _detect_ms(both, both_test)
    options = with_service_defaults(QUICK if args.quick else {})
    difficult = Settings.model_fields["bootstrap_difficult"].default
    flagged = ensure_preset("dut3d", difficult=difficult)
    default, default_train_s = service_default(flagged, options)
    default_test = load_dataset(folder, [item.name for item in test], image_kind=default.image_kind)
    _ = [item.floor for item in default_test]
    default_ms = _median_ms(
        lambda item: default.detect(item.image, item.depth, item.floor), default_test
    )
    # What the mirror averaging costs: the voting stage alone (the second stage and the
    # calibration were fitted on the averaged scores), with one or two maps per level.
    single = replace(default, settings=replace(default.settings, mirror_average=False))
    voting_ms = {
        name: _median_ms(
            lambda item, d=d: d.detect(
                item.image, item.depth, item.floor, reclassify=False, calibrated=False
            ),
            default_test,
        )
        for name, d in (("mirrored", default), ("single", single))
    }
    service = ", ".join(f"{k}={v}" for k, v in options.items())
    levels = ", ".join(f"{s:g}" for s in detector.scales)
    markdown = "\n".join(
        [
            "## Detection per scan",
            "",
            f"Machine: {machine()}; one thread (`cv2.setNumThreads(1)`). "
            f"`bench/bench_detection.py{' --quick' if args.quick else ''}`: detector trained "
            f"on the dut3d train split ({len(train)} scans, {train_s:.0f} s, "
            f"{', '.join(f'{k}={v}' for k, v in config.items())}), "
            f"{len(detector.model.features_)} rounds on {len(detector.dictionary)} distinct "
            f"fragments; median over {len(test)} test scans of {shape[0]} x {shape[1]} px of "
            f"the fastest of {REPEATS} runs per scan.",
            "",
            "| what | ms per scan |",
            "|---|---|",
            f"| `Detector.detect`, trained pyramid ({len(detector.scales)} levels: {levels}), "
            f"active levels per label, range and height gates | {full_ms:.0f} |",
            f"| `Detector.detect`, 3 levels ({', '.join(map(str, REFERENCE_SCALES))}), every "
            f"label, both gates | {reference_ms:.0f} |",
            f"| the same on the `{both_kind}` image ({len(both.dictionary)} fragments, "
            f"{len(both.scales)} levels) | {both_full_ms:.0f} |",
            f"| the same on the `{both_kind}` image, 3 levels | {both_reference_ms:.0f} |",
            f"| the service's `default` ({service}; both stages; trained in "
            f"{default_train_s:.0f} s; {len(default.dictionary) - default.dictionary.n_probes} "
            f"fragments and {default.dictionary.n_probes} probes, "
            f"{len(default.scales)} levels; `detect` only: the service also makes the "
            f"images, fits the floor and segments the boxes) | {default_ms:.0f} |",
            f"| its voting stage alone (no second stage, no calibration) | "
            f"{voting_ms['mirrored']:.0f} |",
            f"| the same voting stage without mirror averaging (one score map per level) | "
            f"{voting_ms['single']:.0f} |",
            f"| `scan_floor` (the height gate's floor plane, once per scan) | {floor_ms:.0f} |",
            f"| fragment maps only, ours (`feature_maps`, {len(detector.dictionary)} "
            f"fragments, full resolution) | {ours_maps_ms:.0f} |",
            f"| fragment maps only, one `cv2.matchTemplate(TM_CCOEFF_NORMED)` per fragment "
            f"| {peer_maps_ms:.0f} |",
            "",
            f"The two map computations agree to {same:.1e}. Target (issue 4): 3 pyramid "
            f"levels <= {TARGET_MS:.0f} ms: {reference_ms:.0f} ms "
            f"({'met' if reference_ms <= TARGET_MS else 'missed'}).",
        ]
    )
    print(markdown)
    if not args.no_write:
        update_section("detection", markdown)
    return 0 if reference_ms <= TARGET_MS else 1


if __name__ == "__main__":
    sys.exit(main())
