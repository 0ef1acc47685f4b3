"""Our reading of paper 000's test protocol: every test object cropped and scaled.

The paper's detectors are single-scale: "each testing BA image was cropped and scaled
before running object detectors" (Section III-C), "to 128 x 128 pixels before training
and testing" in its multiview experiment (Section III-D). It says no more - not where
the crop was put, how much context it had, or whether an image with several objects
gave one crop or several. We read it as follows (:func:`cropped_tests`):

* one crop per test object of each class (objects under 10 x 10 px, which the matching
  rule ignores anyway, and objects flagged ``difficult`` get none) - the paper's Table
  III counts test *images* (353 of the four classes), we count objects (1511 on the
  dut3d test split);
* the scan is scaled by the object's fit factor ``min(28 / h, 56 / w)`` - exactly how
  training scales an object (:func:`~models.detection.fragments.scaled_for_object`) -
  and a ``size`` x ``size`` window is cut from it, centred on the object up to a seeded
  uniform shift of +-``jitter`` px per axis (so the object is not always at the
  centre), moved inside the image where the image allows (near a border the object is
  off centre; a scaled scan smaller than the window is used whole). Scale and place
  therefore come from the annotation: the detector is told the object's scale and
  roughly where it is, which the full-scan protocol does not tell it;
* the detector runs at that one scale. The paper's detector has no gates, and by
  default none applies; with ``gated`` (protocol ``cropped_gated``) the detector's
  range and height gates judge each peak where its box lies in the scan, with the
  scan's ranges and floor, at the crop's scale. A crop at the object's scale still
  holds background at other ranges and heights, which the gates of the full-scan
  detector would remove;
* truths, in scan pixels: the object the crop was cut for, and the other objects of
  its class that are at least half inside the crop and within ``scale_tolerance`` of
  its scale (whole boxes, not clipped: detection boxes are not clipped either), unless
  flagged difficult. Other objects of the class in the crop are ``difficult`` - ignore
  regions: a single-scale detector is not asked to find them and is not penalised for
  firing on them;
* a crop contributes only to its class's precision-recall (the paper reports each
  class on its own test images, Table III): of its detections, those of that class.

The full-scan protocol (multiscale pyramid on the whole scan, range gate,
:func:`~models.detection.training.evaluate_on`) is the harder, deployment-like one;
docs/DETECTION.md reports both.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from models.detection.detector import Detector, view_group
from models.detection.fragments import scaled_for_object
from models.detection.training import fit_factors
from models.evaluation.boxes import box_area, intersection_area
from models.evaluation.detection_metrics import evaluate_detections, is_small
from models.progress import Progress, tracked
from models.scan.resample import PixelTransform, crop_and_scale

#: Crop side at the normalised scale, px (paper 000, Section III-D).
CROP_SIZE = 128
#: Largest shift of the crop centre from the object centre, px per axis.
CROP_JITTER = 20
#: Another object of the class counts as a truth of the crop when its fit factor is
#: within this ratio of the crop's (the pyramid step of the full-scan detector).
SCALE_TOLERANCE = 1.19


@dataclass(eq=False)
class CroppedTest:
    """One crop: ``image`` float32 (at most ``size`` x ``size``), ``label`` the class
    ``1..C`` it was cut for, ``region`` ``[x0, y0, x1, y1]`` its extent in scan pixels,
    ``transform`` scan -> crop pixels, ``truth`` the ``evaluate_detections`` truth
    items in scan pixels, ``source`` the scan's name."""

    image: np.ndarray = field(repr=False)
    label: int
    region: np.ndarray
    transform: PixelTransform = field(repr=False)
    truth: list[dict]
    source: str


def _crop_origin(centre: float, extent: int, size: int, shift: float) -> int:
    """Top-left of a ``size`` window on ``extent`` pixels centred at ``centre + shift``,
    inside the image when it fits."""
    return int(np.clip(round(centre - size / 2 + shift), 0, max(0, extent - size)))


def _inside_fraction(box: np.ndarray, region: np.ndarray) -> float:
    """Share of ``box``'s area inside ``region`` (both ``[x0, y0, x1, y1]``)."""
    area = float(box_area(box))
    return float(intersection_area(box, region)) / area if area > 0 else 0.0


def cropped_tests(
    images,
    classes: Sequence[str],
    size: int = CROP_SIZE,
    jitter: float = CROP_JITTER,
    scale_tolerance: float = SCALE_TOLERANCE,
    rng: np.random.Generator | int | None = 0,
    views: Sequence[np.ndarray] | None = None,
) -> list[CroppedTest]:
    """The crops of the module docstring for ``images``
    (:class:`~models.detection.training.LabelledImage`), in image and object order.
    ``views`` (one int array per image, -1 = none) are put on the truths, e.g. the
    detector's view groups; default none."""
    if size < 1:
        raise ValueError(f"crop size must be >= 1 px, got {size}")
    if jitter < 0:
        raise ValueError(f"crop jitter must be >= 0 px, got {jitter}")
    if scale_tolerance < 1:
        raise ValueError(f"scale_tolerance is a ratio >= 1, got {scale_tolerance}")
    rng = np.random.default_rng(rng)  # a Generator passes through unchanged
    tests = []
    for i, item in enumerate(images):
        boxes = np.asarray(item.boxes, dtype=np.float64).reshape(-1, 4)
        item_views = np.full(len(boxes), -1) if views is None else np.asarray(views[i])
        sized = ~is_small(boxes)
        factors = np.ones(len(boxes))
        factors[sized] = fit_factors(boxes[sized])
        candidates = np.flatnonzero(sized & ~item.difficult)
        for j in candidates:
            scaled, to_scaled = scaled_for_object(item.image, boxes[j])
            centre = to_scaled.to_target(boxes[j])
            shift = rng.uniform(-jitter, jitter, size=2)
            n_rows, n_cols = scaled.shape[:2]
            x0 = _crop_origin((centre[0] + centre[2]) / 2, n_cols, size, shift[0])
            y0 = _crop_origin((centre[1] + centre[3]) / 2, n_rows, size, shift[1])
            x1, y1 = min(n_cols, x0 + size), min(n_rows, y0 + size)
            crop, to_crop = crop_and_scale(scaled, (x0, y0, x1, y1), y1 - y0, x1 - x0)
            transform = to_scaled.then(to_crop)
            region = transform.to_source(np.array([0, 0, x1 - x0, y1 - y0], dtype=np.float64))
            truth = []
            for k in np.flatnonzero(item.labels == item.labels[j]):
                inside = _inside_fraction(boxes[k], region)
                if k != j and inside <= 0:
                    continue
                same_scale = abs(np.log(factors[k] / factors[j])) <= np.log(scale_tolerance)
                regular = k == j or (same_scale and inside >= 0.5 and not item.difficult[k])
                truth.append(
                    {
                        "label": classes[int(item.labels[k]) - 1],
                        "box": [float(v) for v in boxes[k]],
                        "difficult": not regular,
                        "view": None if item_views[k] < 0 else int(item_views[k]),
                    }
                )
            tests.append(
                CroppedTest(crop, int(item.labels[j]), region, transform, truth, item.name)
            )
    return tests


def evaluate_cropped(
    detector: Detector,
    images,
    source_views: int | None = None,
    size: int = CROP_SIZE,
    jitter: float = CROP_JITTER,
    scale_tolerance: float = SCALE_TOLERANCE,
    rng: np.random.Generator | int | None = 0,
    progress: Progress | None = None,
    gated: bool = False,
    **overrides,
) -> dict:
    """The cropped protocol: the detector at scale 1 on every :func:`cropped_tests`
    crop (``overrides`` replace the detection settings, e.g. ``reclassify=False``),
    each crop's detections of its class against its truths by the paper's rule. Every
    peak of a crop (a few hundred) enters the precision-recall curve unless
    ``threshold`` is given, so recall is not cut at the model's threshold.
    ``source_views`` (default the detector's) are the annotated views the detector's
    view groups were made from; ``progress`` (:data:`models.progress.Progress`) hears
    of each scan. With ``gated`` the detector's gates apply, in the scan
    (:meth:`Detector.detect`'s ``to_image``; the images need their ``depth`` and, for
    the height gate, their floor).

    Returns the ``evaluate_detections`` report with ``protocol`` (name, ``cropped`` or
    ``cropped_gated``, crop size, jitter, scale tolerance, :meth:`Detector.run_settings`
    - ``calibrated`` never - and crops per class) and ``detections_per_crop``.
    """
    if "scales" in overrides:
        raise ValueError("the cropped protocol detects at scale 1 only; do not pass scales")
    source = detector.source_views if source_views is None else source_views
    overrides = {"threshold": -np.inf, "max_detections": None, **overrides, "scales": (1.0,)}
    rng = np.random.default_rng(rng)  # a Generator passes through unchanged
    evaluated, crops = [], Counter()
    for item in tracked(images, progress, "detecting"):
        views = None
        if detector.n_views is not None:
            views = [view_group(item.views, source, detector.n_views)]
        tests = cropped_tests([item], detector.classes, size, jitter, scale_tolerance, rng, views)
        depth = item.depth if gated else None
        # The floor is fitted (~50 ms a scan) only for a gate that uses it.
        floor = item.floor if gated and detector.height_gates is not None and tests else None
        for test in tests:
            name = detector.classes[test.label - 1]
            to_image = test.transform if gated else None
            found = detector.detect(test.image, depth, floor, to_image=to_image, **overrides)
            found = detector.detections_json(found)
            detections = [d for d in found if d["label"] == name]
            for entry in detections:
                box = test.transform.to_source(np.asarray(entry["box"]))
                entry["box"] = [float(v) for v in box]
            evaluated.append({"detections": detections, "truth": test.truth})
            crops[name] += 1
    report = evaluate_detections(evaluated, detector.classes, n_views=detector.n_views)
    report["protocol"] = {
        "name": "cropped_gated" if gated else "cropped",
        "size": size,
        "jitter": jitter,
        "scale_tolerance": scale_tolerance,
        **detector.run_settings(**overrides),  # never calibrated: one scale
        "crops": {name: crops[name] for name in detector.classes},
    }
    counts = [len(e["detections"]) for e in evaluated]
    report["detections_per_crop"] = float(np.mean(counts)) if counts else 0.0
    return report
