"""The test protocol of paper 000: every test object cropped and scaled.

The paper's detectors are single-scale: "each testing BA image was cropped and scaled
before running object detectors" (Section III-C), "to 128 x 128 pixels" in its
multiview experiment (Section III-D). It does not say how the crops were placed, so we
read it as follows (:func:`cropped_tests`):

* one crop per test object of each class (objects under 10 x 10 px, which the matching
  rule ignores anyway, get none);
* the scan is scaled by the object's fit factor ``min(28 / h, 56 / w)`` - exactly how
  training scales an object (:func:`~models.detection.fragments.scaled_for_object`) -
  and a ``size`` x ``size`` window is cut from it, centred on the object up to a seeded
  uniform shift of +-``jitter`` px per axis (so the object is not always at the centre),
  moved inside the image where the image allows (near a border the object is off
  centre; a scaled scan smaller than the window is used whole);
* the detector runs at that one scale, without the range gate (the paper has none);
* truths, in scan pixels, clipped to the crop: the object the crop was cut for, and
  the other objects of its class that are at least half inside and within
  ``scale_tolerance`` of its scale. Other objects of the class in the crop are
  ``difficult`` - ignore regions: a single-scale detector is not asked to find them
  and is not penalised for firing on them;
* a crop contributes only to its class's precision-recall (the paper reports each
  class on its own test images, Table III): of its detections, those of that class.

The full-scan protocol (multiscale pyramid on the whole scan, range gate,
:func:`~models.detection.training.evaluate_on`) is the harder, deployment-like one;
docs/DETECTION.md reports both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from models.detection.detector import DEFAULT_SOURCE_VIEWS, Detector, view_group
from models.detection.fragments import scaled_for_object
from models.evaluation.detection_metrics import evaluate_detections, is_small
from models.scan.resample import crop_and_scale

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
    transform: object = field(repr=False)
    truth: list[dict]
    source: str


def _crop_origin(centre: float, extent: int, size: int, shift: float) -> int:
    """Top-left of a ``size`` window on ``extent`` pixels centred at ``centre + shift``,
    inside the image when it fits."""
    return int(np.clip(round(centre - size / 2 + shift), 0, max(0, extent - size)))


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
    if size < 1 or jitter < 0 or scale_tolerance < 1:
        raise ValueError(
            f"need size >= 1, jitter >= 0, scale_tolerance >= 1; got {size}, {jitter}, "
            f"{scale_tolerance}"
        )
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    tests = []
    for i, item in enumerate(images):
        boxes = np.asarray(item.boxes, dtype=np.float64).reshape(-1, 4)
        item_views = np.full(len(boxes), -1) if views is None else np.asarray(views[i])
        factors = np.minimum(28.0 / (boxes[:, 3] - boxes[:, 1]), 56.0 / (boxes[:, 2] - boxes[:, 0]))
        for j in np.flatnonzero(~is_small(boxes)):
            scaled, to_scaled = scaled_for_object(item.image, boxes[j])
            centre = to_scaled.to_target(boxes[j])
            shift = rng.uniform(-jitter, jitter, size=2)
            n_rows, n_cols = scaled.shape
            x0 = _crop_origin((centre[0] + centre[2]) / 2, n_cols, size, shift[0])
            y0 = _crop_origin((centre[1] + centre[3]) / 2, n_rows, size, shift[1])
            x1, y1 = min(n_cols, x0 + size), min(n_rows, y0 + size)
            crop, to_crop = crop_and_scale(scaled, (x0, y0, x1, y1), y1 - y0, x1 - x0)
            transform = to_scaled.then(to_crop)
            region = transform.to_source(np.array([0, 0, x1 - x0, y1 - y0], dtype=np.float64))
            truth = []
            for k in np.flatnonzero(item.labels == item.labels[j]):
                clipped = np.r_[
                    np.maximum(boxes[k, :2], region[:2]), np.minimum(boxes[k, 2:], region[2:])
                ]
                inside = np.prod(np.clip(clipped[2:] - clipped[:2], 0, None))
                if inside <= 0:
                    continue
                area = np.prod(boxes[k, 2:] - boxes[k, :2])
                same_scale = abs(np.log(factors[k] / factors[j])) <= np.log(scale_tolerance)
                regular = k == j or (same_scale and inside >= 0.5 * area)
                truth.append(
                    {
                        "label": classes[int(item.labels[k]) - 1],
                        "box": [float(v) for v in clipped],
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
    source_views: int = DEFAULT_SOURCE_VIEWS,
    size: int = CROP_SIZE,
    jitter: float = CROP_JITTER,
    rng: np.random.Generator | int | None = 0,
    reclassify: bool = True,
    **overrides,
) -> dict:
    """The paper's protocol: the detector at scale 1 on every :func:`cropped_tests`
    crop (no range gate; ``overrides`` replace the detection settings), each crop's
    detections of its class against its truths by the paper's rule. Every peak of a
    crop (a few hundred) enters the precision-recall curve unless ``threshold`` is
    given, so recall is not cut at the model's threshold. Returns the
    ``evaluate_detections`` report with ``protocol`` (name, crop size, jitter, crops
    per class) and ``detections_per_image`` (per crop) added."""
    views = None
    if detector.n_views is not None:
        views = [view_group(item.views, source_views, detector.n_views) for item in images]
    tests = cropped_tests(images, detector.classes, size, jitter, rng=rng, views=views)
    overrides = {"threshold": -np.inf, **overrides, "scales": (1.0,)}
    evaluated = []
    for test in tests:
        found = detector.detect(test.image, None, reclassify=reclassify, **overrides)
        name = detector.classes[test.label - 1]
        items = detector.detections_json(found)
        for entry in items:
            entry["box"] = [float(v) for v in test.transform.to_source(np.asarray(entry["box"]))]
        evaluated.append(
            {"detections": [d for d in items if d["label"] == name], "truth": test.truth}
        )
    report = evaluate_detections(evaluated, detector.classes, n_views=detector.n_views)
    per_class = {
        c: sum(detector.classes[t.label - 1] == c for t in tests) for c in detector.classes
    }
    report["protocol"] = {"name": "cropped", "size": size, "jitter": jitter, "crops": per_class}
    report["detections_per_image"] = float(np.mean([len(e["detections"]) for e in evaluated]))
    return report
