"""Training, running and evaluating detectors on files: what ``scandet train``,
``detect`` and ``evaluate`` do, and what the service's tasks (:mod:`workers.tasks`) call.

A dataset is a folder of DESIGN.md: ``NAME.npz`` + ``NAME.json`` (LabelMe) pairs, an
optional ``dataset.json`` (its ``n_views`` is the number of annotated views) and
optional split files ``SPLIT.txt`` listing names. Training uses the ``train`` split
when there is one and every pair otherwise; evaluation likewise uses ``test``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from models.detection.artifact import dataset_digest, sha256_bytes
from models.detection.calibration import calibrate_detector
from models.detection.cropped import evaluate_cropped
from models.detection.detector import (
    DEFAULT_SOURCE_VIEWS,
    GATES,
    DetectionSettings,
    Detector,
    check_max_detections,
    check_mirror_views,
)
from models.detection.height_gate import scan_floor
from models.detection.images import channel_names, detection_images
from models.detection.training import (
    DEFAULT_CLASSES,
    TRAINING_DEFAULTS,
    check_probe_options,
    evaluate_on,
    fit_detector,
    load_dataset,
    read_split,
    with_mirror_images,
)
from models.evaluation.plots import plot_pr_curves
from models.progress import Progress
from models.reclassify.cascade import fit_cascade
from models.reclassify.foreground import background_mask, segment_box, segment_json
from models.scan.formats import read_scan
from models.scan.geometry import organized_points
from models.scan.polar import PolarScan


def split_names(folder: Path, split: str | None, default: str) -> tuple[str, list[str] | None]:
    """The split used and its names: ``split`` (``SPLIT.txt``, or ``"all"`` for every
    pair), else ``default`` when ``default.txt`` exists, else all (None)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such dataset folder")
    chosen = split or (default if (folder / f"{default}.txt").exists() else "all")
    if chosen == "all":
        return chosen, None
    if not (folder / f"{chosen}.txt").exists():
        raise ValueError(f"{folder}: no split file {chosen}.txt (use --split all for every scan)")
    return chosen, read_split(folder, chosen)


def annotated_views(folder: Path) -> int:
    """``n_views`` of the dataset's ``dataset.json``, else DUT-3-D's 12."""
    try:
        return int(json.loads((Path(folder) / "dataset.json").read_text())["n_views"])
    except (OSError, ValueError, KeyError, TypeError):
        return DEFAULT_SOURCE_VIEWS


def train_detector(
    dataset: Path,
    out: Path,
    split: str | None = None,
    classes: Sequence[str] = DEFAULT_CLASSES,
    n_views: int | None = None,
    image_kind: str = "bearing_angle",
    seed: int = 0,
    settings: DetectionSettings | None = None,
    reclassify: dict | None = None,
    calibrate: bool = False,
    mirror_scans: bool = False,
    progress: Progress | None = None,
    **options,
) -> dict:
    """Fit a detector on ``dataset`` and save it to ``out`` (.npz + .json); ``options``
    override :data:`TRAINING_DEFAULTS`. ``reclassify`` (None: no second stage) overrides
    :data:`~models.reclassify.cascade.CASCADE_DEFAULTS` for the reclassifiers trained on
    the same scans (:func:`~models.reclassify.cascade.fit_cascade`). ``calibrate`` fits
    the per-level score calibration on them as well
    (:func:`~models.detection.calibration.calibrate_detector`). ``mirror_scans`` trains
    every stage on each scan and its mirror image
    (:func:`~models.detection.training.with_mirror_images`). ``progress``
    (:data:`models.progress.Progress`) hears of every stage. Returns a summary (also in
    the sidecar)."""
    dataset, out = Path(dataset), Path(out)
    if out.suffix != ".npz":
        raise ValueError(f"--out {out}: a detector file must end in .npz")
    split, names = split_names(dataset, split, "train")
    config = {**TRAINING_DEFAULTS, **options}
    # Before minutes of loading:
    check_probe_options(image_kind, config["probes"])
    check_mirror_views(settings is not None and settings.mirror_average, n_views)
    start = time.perf_counter()
    images = load_dataset(dataset, names, classes, image_kind, progress)
    if not images:
        raise ValueError(f"{dataset}: no NAME.json + NAME.npz pairs in split {split!r}")
    used = [item.name for item in images]
    source_views = annotated_views(dataset)
    if mirror_scans:
        images = with_mirror_images(images, source_views)
    detector = fit_detector(
        images,
        classes,
        rng=seed,
        n_views=n_views,
        source_views=source_views,
        image_kind=image_kind,
        settings=settings,
        progress=progress,
        **config,
    )
    # With mirror averaging a mirrored copy's voting detections are its original's,
    # mirrored: the calibration is fitted on the originals, not on each detection twice.
    # (The second stage's HOG and LBP features of a mirrored box are new examples.)
    calibrated_on = images
    if mirror_scans and detector.settings.mirror_average:
        calibrated_on = images[: len(used)]
    # One voting pass over the training scans serves both the second stage and calibration.
    voted = None
    if reclassify is not None or calibrate:
        voted = detector.voting_detections(
            images if reclassify is not None else calibrated_on, progress
        )
    if reclassify is not None:
        detector.cascade = fit_cascade(
            detector, images, rng=seed, voted=voted, progress=progress, **reclassify
        )
    if calibrate:
        detector.calibration = calibrate_detector(
            detector, calibrated_on, voted[: len(calibrated_on)]
        )
    detector.training.update(
        {
            "seed": seed,
            "mirror_scans": mirror_scans,
            "dataset": {
                "path": str(dataset.resolve()),
                "split": split,
                "names": len(used),
                "sha256": dataset_digest(
                    dataset / f"{name}{suffix}" for name in used for suffix in (".npz", ".json")
                ),
                "skipped_labels": images.skipped,
            },
        }
    )
    digest = detector.save(out)
    # The time is reported, not stored: the same data and seed give the same file.
    seconds = round(time.perf_counter() - start, 1)
    return {"model": str(out), "npz_sha256": digest, "seconds": seconds, **detector.metadata()}


def load_named(model: Path, load=Detector.load):
    """The model saved at ``model`` (``load``: :meth:`Detector.load`, or a recognizer's)
    and its ``"STEM:SHA12"`` name (the ``detector`` / ``recognizer`` field of results and
    reports)."""
    model = Path(model)
    return load(model), f"{model.stem}:{sha256_bytes(model.read_bytes())[:12]}"


#: Score maps are float32: a peak threshold beyond their range would overflow there.
THRESHOLD_LIMIT = float(np.finfo(np.float32).max)


@dataclass(frozen=True)
class DetectionOptions:
    """What one detection run may change of a trained detector (``scandet detect``'s
    flags, ``POST /v1/detect``'s query): the peak ``threshold`` on the voting score
    (None: the detector's), whether the second stage runs (``reclassify``) and scores
    are calibrated (``calibrated``) where the detector has them, the gates
    (:data:`~models.detection.detector.GATES`) not to apply (``skip_gates``), and
    whether the boxes the second stage rejects are kept, ranked last
    (``keep_rejected``), and how many of the voting stage's best boxes go on
    (``max_detections``; None: the detector's)."""

    threshold: float | None = None
    reclassify: bool = True
    calibrated: bool = True
    skip_gates: tuple[str, ...] = ()
    keep_rejected: bool = False
    max_detections: int | None = None

    def __post_init__(self) -> None:
        if self.threshold is not None and not abs(self.threshold) <= THRESHOLD_LIMIT:
            raise ValueError(
                f"threshold must be a finite number within +-{THRESHOLD_LIMIT:.3g}, "
                f"got {self.threshold}"
            )
        check_max_detections(self.max_detections)
        unknown = sorted(set(self.skip_gates) - set(GATES))
        if unknown:
            raise ValueError(f"unknown gates {unknown}; choose from {', '.join(GATES)}")
        object.__setattr__(self, "skip_gates", tuple(sorted(set(self.skip_gates))))

    @classmethod
    def of(cls, source) -> DetectionOptions:
        """The options held by ``source``'s attributes of the same names (``scandet
        detect``'s parsed flags, an evaluation request)."""
        return cls(**{option.name: getattr(source, option.name) for option in fields(cls)})

    def detect_kwargs(self) -> dict:
        """These options as :meth:`Detector.detect` keywords (the gates are skipped with
        :meth:`Detector.without_gates`)."""
        kwargs = {
            "reclassify": self.reclassify,
            "calibrated": self.calibrated,
            "keep_rejected": self.keep_rejected,
        }
        if self.threshold is not None:
            kwargs["threshold"] = self.threshold
        if self.max_detections is not None:
            kwargs["max_detections"] = self.max_detections
        return kwargs


#: No options: the detector as it was trained.
AS_TRAINED = DetectionOptions()


def detect_files(
    model: Path,
    scans: Sequence[Path],
    segment: bool = True,
    options: DetectionOptions = AS_TRAINED,
) -> list[dict]:
    """Run the detector saved at ``model`` on each scan file (any format ``read_scan``
    takes) with ``options``; one detection result (:func:`detect_scan`) per scan, with
    its ``scan`` path."""
    detector, name = load_named(model)
    results = []
    for path in scans:
        start = time.perf_counter()
        scan = read_scan(path)
        read_ms = (time.perf_counter() - start) * 1e3
        result = detect_scan(detector, name, scan, segment, options)
        result["timings_ms"]["image"] = round(result["timings_ms"]["image"] + read_ms, 1)
        results.append({"scan": str(path), **result})
    return results


def detect_scan(
    detector: Detector,
    name: str,
    scan: PolarScan,
    segment: bool = True,
    options: DetectionOptions = AS_TRAINED,
) -> dict:
    """One detection result (DESIGN.md) for ``scan``: ``image_size`` [width, height],
    ``detections``, ``detector`` (``name``), ``settings`` (what ran: ``threshold``, the
    ``gates`` applied (:meth:`Detector.applied_gates`: not the height gate where no
    floor was found), ``max_detections``, the detector's ``score_sigma`` and
    ``mirror_average``, ``reclassify``, ``calibrated`` and
    ``keep_rejected``, true only where the detector has that stage and ``options`` kept
    it) and ``timings_ms`` (``image``, ``detect``,
    ``segment``). With ``segment`` every detection also gets its object's points
    (:func:`~models.reclassify.foreground.segment_box`): ``points``, ``mask`` (COCO RLE),
    ``centroid`` and ``box3d`` in the sensor frame (metres)."""
    detector = detector.without_gates(options.skip_gates)
    start = time.perf_counter()
    # One floor serves the height gate and the height channel.
    floor = None
    if detector.height_gates is not None or "height" in channel_names(detector.image_kind):
        floor = scan_floor(scan)
    image, depth = detection_images(scan, detector.image_kind, floor)
    loaded = time.perf_counter()
    detections = detector.detect(image, depth, floor, **options.detect_kwargs())
    done = time.perf_counter()
    items = detector.detections_json(detections)
    timings = {
        "image": round((loaded - start) * 1e3, 1),
        "detect": round((done - loaded) * 1e3, 1),
    }
    if segment:
        points = organized_points(scan)
        background = background_mask(points)
        for item, detection in zip(items, detections, strict=True):
            found = segment_box(points, detection.box, background=background)
            item.update(segment_json(found))
        timings["segment"] = round((time.perf_counter() - done) * 1e3, 1)
    return {
        "image_size": list(depth.shape[::-1]),  # [width, height]: the image may have channels
        "detections": items,
        "detector": name,
        "settings": {
            **detector.run_settings(**options.detect_kwargs()),
            "gates": list(detector.applied_gates(depth, floor)),
        },
        "timings_ms": timings,
    }


#: ``scandet evaluate --protocol``: whole scans, the paper's cropped-and-scaled objects,
#: or those crops with the detector's gates applied in the scan; whether each runs the
#: detector's gates.
GATED_PROTOCOLS = {"full": True, "cropped": False, "cropped_gated": True}
PROTOCOLS = tuple(GATED_PROTOCOLS)


def check_protocol(protocol: str, options: DetectionOptions) -> None:
    """Raise ``ValueError`` naming what is wrong when ``protocol`` is not one of
    :data:`PROTOCOLS` or cannot run with ``options``: ``keep_rejected`` ranks rejected
    boxes below the threshold, and the cropped protocols have none unless given."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose from {', '.join(PROTOCOLS)}")
    keeps = options.keep_rejected and options.reclassify
    if protocol != "full" and keeps and options.threshold is None:
        raise ValueError(
            f"keep_rejected with the {protocol} protocol needs a threshold: the protocol "
            "scores every peak, and rejected boxes are ranked below the threshold"
        )


def evaluate_detector(
    model: Path,
    dataset: Path,
    out_dir: Path,
    split: str | None = None,
    progress: Progress | None = None,
    protocol: str = "full",
    options: DetectionOptions = AS_TRAINED,
) -> dict:
    """Detect on every scan of the ``dataset`` split (default ``test``), compare with its
    annotations by the paper's rule (:func:`evaluate_detections`) and write
    ``out_dir/report.json`` and ``out_dir/pr.png`` (per class; ``pr_views.png`` as well
    for a multiview detector); ``progress`` (:data:`models.progress.Progress`) hears
    of each scan loaded and evaluated. ``protocol``: ``"full"`` detects on whole scans
    (:func:`evaluate_on`), ``"cropped"`` on the paper's per-object crops
    (:func:`~models.detection.cropped.evaluate_cropped`), ``"cropped_gated"`` on those
    crops with the detector's gates applied in the scan. ``options`` change the
    detector's run as in :func:`detect_scan`; the report's ``gates`` lists those applied.
    Returns the report."""
    check_protocol(protocol, options)
    model, dataset, out_dir = Path(model), Path(dataset), Path(out_dir)
    detector, name = load_named(model)
    detector = detector.without_gates(options.skip_gates)
    overrides = options.detect_kwargs()
    split, names = split_names(dataset, split, "test")
    images = load_dataset(dataset, names, detector.classes, detector.image_kind, progress)
    if not images:
        raise ValueError(f"{dataset}: no NAME.json + NAME.npz pairs in split {split!r}")
    if protocol == "full":
        report = evaluate_on(detector, images, annotated_views(dataset), progress, **overrides)
    else:
        gated = GATED_PROTOCOLS[protocol]
        report = evaluate_cropped(
            detector, images, annotated_views(dataset), progress=progress, gated=gated, **overrides
        )
    gates = list(detector.gates) if GATED_PROTOCOLS[protocol] else []
    # The scans the height gate could not judge (no floor found): listed, not hidden.
    height_gated = "height" in gates
    floorless = sorted(item.name for item in images if item.floor is None) if height_gated else []
    report.update(
        {
            "detector": name,
            "gates": gates,
            "scans_without_floor": floorless,
            "dataset": {"path": str(dataset.resolve()), "split": split, "images": len(images)},
            "skipped_labels": images.skipped,
        }
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    plot_pr_curves(report, out_dir / "pr.png", title=f"{model.stem} on {dataset.name} ({split})")
    if detector.n_views is not None:
        plot_pr_curves(report, out_dir / "pr_views.png", views=True)
    return report
