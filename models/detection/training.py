"""Training the fragment / JointBoost / Hough detector of paper 000 on a LabelMe dataset.

A dataset folder (as written by ``models.sim.presets.generate``) holds ``NAME.npz`` scans
and ``NAME.json`` LabelMe annotations. :func:`load_dataset` turns each pair into a
:class:`LabelledImage`: the hole-filled bearing-angle (BA) image in radians, image layout
(or the depth image, or both: ``models.detection.images``), and the boxes, class indices
and views of the shapes whose label is one of ``classes``. :func:`fit_detector` samples
fragments from the training objects, fits a
:class:`~models.detection.jointboost.JointBoostClassifier` on Eq. (6) features and returns
a :class:`Detector` that runs :func:`models.detection.hough.detect` with box sizes and
pyramid scales derived from the training boxes.
"""

from __future__ import annotations

import numbers
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from models.dataset.labelme import read_annotation
from models.detection import hough
from models.detection.detector import (
    DEFAULT_SOURCE_VIEWS,
    DetectionSettings,
    Detector,
    check_mirror_views,
    view_group,
)
from models.detection.fragments import (
    OBJECT_WINDOW,
    FragmentDictionary,
    centre_pixel,
    features_at,
    metric_probes,
    object_window,
    sample_fragments,
    training_examples,
)
from models.detection.height_gate import Floor, box_edge_heights, fit_height_gates, scan_floor
from models.detection.images import (
    APPEARANCE_CHANNELS,
    channel_indices,
    channel_names,
    detection_images,
    image_channels,
    n_channels,
)
from models.detection.jointboost import JointBoostClassifier
from models.detection.range_gate import box_ranges, fit_gates
from models.evaluation.boxes import iou_matrix
from models.evaluation.detection_metrics import evaluate_detections
from models.progress import Progress, tracked
from models.scan.formats.npz import read_npz

#: The classes of paper 000's multiclass detector (label ``k + 1`` for ``classes[k]``).
DEFAULT_CLASSES = ("chair", "monitor", "desk", "sofa")

#: Training defaults (``scandet train``, the experiments): the paper's settings
#: (Section III-C) plus what detection on simulated scans needs (see fit_detector).
TRAINING_DEFAULTS = {
    "n_fragments": 2400,
    "n_rounds": 150,
    "n_thresholds": 400,
    "search": "exhaustive",
    "learning_rate": 1.0,
    "n_negatives": 30,
    "jitter": 1,
    "mask_radius": 0,
    "part_negatives": 30,
    "scale_step": 1.19,
    "scale_quantiles": (0.05, 0.95),
    "use_range": True,
    "use_height": True,
    "bootstrap_rounds": 0,
    "n_members": 1,
    "probes": False,
}

#: Quantiles of the training objects' scale factors used as pyramid levels by default.
DEFAULT_SCALE_QUANTILES = (0.1, 0.35, 0.65, 0.9)

#: Pyramid scales are clipped to this range: enlarging a whole scan more than twice costs
#: four times the pixels for objects that are barely resolved anyway.
SCALE_RANGE = (0.1, 2.0)


@dataclass(eq=False)
class LabelledImage:
    """One annotated scan.

    name : file stem (``NAME.npz`` / ``NAME.json``)
    image : float32 ``(n_beam, n_rot)`` BA radians (or depth metres, or ``(n_beam, n_rot,
        2)`` both: :func:`~models.detection.images.detection_images`), hole-filled, image
        layout; any NaN left by the hole filling (e.g. no return at all in a region) is
        set to 0
    boxes : float64 ``(n, 4)`` ``[x0, y0, x1, y1]`` pixel edges
    labels : int64 ``(n,)`` class indices ``1..C`` (``classes[label - 1]``)
    views : int64 ``(n,)`` the annotated view, -1 when unknown
    skipped : label -> count of the shapes of this image whose label is not a class
    depth : float32 ``(n_beam, n_rot)`` hole-filled range in metres (NaN: no return), for
        the range gate (:mod:`models.detection.range_gate`)
    floor_of : returns the scan's floor (:func:`load_image`'s fits it once, on first use)
    difficult : bool ``(n,)``, the objects flagged ``difficult`` in the annotation (none
        by default): ignore regions for evaluation, left out of training
        (:meth:`without_difficult`)
    """

    name: str
    image: np.ndarray = field(repr=False)
    boxes: np.ndarray
    labels: np.ndarray
    views: np.ndarray
    skipped: dict[str, int] = field(default_factory=dict)
    depth: np.ndarray | None = field(default=None, repr=False)
    floor_of: Callable[[], Floor | None] | None = field(default=None, repr=False)
    difficult: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.labels)
        flags = np.zeros(n, dtype=bool) if self.difficult is None else self.difficult
        self.difficult = np.asarray(flags, dtype=bool).reshape(-1)
        if len(self.difficult) != n:
            raise ValueError(f"{self.name}: {n} objects but {len(self.difficult)} difficult flags")

    def without_difficult(self) -> LabelledImage:
        """This image with only the objects not flagged ``difficult``: what training
        learns from (its examples still keep clear of the difficult ones,
        :func:`~models.detection.fragments.training_examples`)."""
        if not self.difficult.any():
            return self
        keep = ~self.difficult
        return replace(
            self,
            boxes=self.boxes[keep],
            labels=self.labels[keep],
            views=self.views[keep],
            difficult=self.difficult[keep],
        )

    def mirrored(self, source_views: int) -> LabelledImage:
        """This scan of the mirror-image scene, as if the platform had turned the other way
        (``x -> -x`` in the scan frame, Eq. 1 with ``phi -> -phi`` and ``epsilon ->
        -epsilon``): every image column reversed (the BA, depth and height images of the
        mirrored scan are these images mirrored: BA runs along columns), each box
        ``[x0, x1] -> [W - x1, W - x0]``, the floor :meth:`Floor.mirrored`, and each
        annotated view ``K -> -K mod source_views`` (views count round from the one facing
        the sensor, docs/FORMATS.md; a mirror turns the object the other way). Named
        ``NAME:mirrored``."""
        width = self.image.shape[1]
        boxes = self.boxes.copy()
        boxes[:, [0, 2]] = width - self.boxes[:, [2, 0]]
        return replace(
            self,
            name=f"{self.name}:mirrored",
            image=np.ascontiguousarray(self.image[:, ::-1]),
            boxes=boxes,
            views=np.where(self.views < 0, -1, -self.views % source_views),
            depth=None if self.depth is None else np.ascontiguousarray(self.depth[:, ::-1]),
            floor_of=None if self.floor_of is None else _MirroredFloor(self.floor_of),
        )

    @property
    def floor(self) -> Floor | None:
        """The scan's floor (:func:`models.detection.height_gate.scan_floor`, None when
        not found or without ``floor_of``), for the height gate. Fitted on first use: it
        costs ~50 ms per scan, and only the height gate needs it."""
        return None if self.floor_of is None else self.floor_of()


class LabelledDataset(list):
    """A ``list[LabelledImage]`` with the dataset-wide ``skipped`` report (label -> count
    of shapes whose label is not in ``classes``) and the ``classes`` used."""

    def __init__(self, items=(), skipped=None, classes=()):
        super().__init__(items)
        self.skipped: dict[str, int] = dict(skipped or {})
        self.classes: tuple[str, ...] = tuple(classes)


def _names_in(folder: Path) -> list[str]:
    return sorted(p.stem for p in folder.glob("*.json") if (folder / f"{p.stem}.npz").exists())


def load_image(
    folder, name: str, classes: Sequence[str] = DEFAULT_CLASSES, image_kind: str = "bearing_angle"
) -> LabelledImage:
    """Load ``NAME.npz`` + ``NAME.json`` of ``folder`` (see :func:`load_dataset`)."""
    folder = Path(folder)
    classes = tuple(classes)
    json_path = folder / f"{name}.json"
    annotation = read_annotation(json_path)
    scan = read_npz(folder / f"{name}.npz")
    floor_of, floor = _FloorOfFile(folder / f"{name}.npz"), None
    if "height" in channel_names(image_kind):  # fitted once for the channel and the gate
        floor = floor_of.floor = scan_floor(scan)
    image, depth = detection_images(scan, image_kind, floor)
    n_rows, n_cols = image.shape[:2]
    if (annotation.image_height, annotation.image_width) != (n_rows, n_cols):
        raise ValueError(
            f"{json_path}: imageHeight x imageWidth {annotation.image_height}x"
            f"{annotation.image_width} differs from the scan image {n_rows}x{n_cols}"
        )
    boxes, labels, views, difficult = [], [], [], []
    skipped: Counter[str] = Counter()
    for index, obj in enumerate(annotation.objects):
        if obj.label not in classes:
            skipped[obj.label] += 1
            continue
        x0, y0, x1, y1 = obj.box
        if x0 < 0 or y0 < 0 or x1 > n_cols or y1 > n_rows:
            raise ValueError(
                f"{json_path}: shapes[{index}] ({obj.label!r}) box "
                f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}] is outside the {n_cols}x{n_rows} image"
            )
        boxes.append(obj.box)
        labels.append(classes.index(obj.label) + 1)
        views.append(-1 if obj.view is None else int(obj.view))
        difficult.append(obj.difficult)
    return LabelledImage(
        name=name,
        image=image,
        boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
        labels=np.asarray(labels, dtype=np.int64),
        views=np.asarray(views, dtype=np.int64),
        skipped=dict(skipped),
        depth=depth,
        floor_of=floor_of,
        difficult=np.asarray(difficult, dtype=bool),
    )


@dataclass(eq=False)
class _FloorOfFile:
    """The floor of the scan file ``path``, fitted once: the copies of a
    :class:`LabelledImage` (``dataclasses.replace``) share it."""

    path: Path

    def __call__(self) -> Floor | None:
        if not hasattr(self, "floor"):
            self.floor = scan_floor(read_npz(self.path))
        return self.floor


@dataclass(eq=False)
class _MirroredFloor:
    """The mirror image of the floor ``floor_of`` gives (None stays None)."""

    floor_of: Callable[[], Floor | None]

    def __call__(self) -> Floor | None:
        floor = self.floor_of()
        return None if floor is None else floor.mirrored()


def with_mirror_images(images: LabelledDataset, source_views: int) -> LabelledDataset:
    """``images`` followed by their :meth:`LabelledImage.mirrored` copies: a training set
    twice as large from the same annotations (``scandet train --mirror-scans``). The
    ``skipped`` report is the originals'."""
    mirrored = [item.mirrored(source_views) for item in images]
    return LabelledDataset([*images, *mirrored], images.skipped, images.classes)


def load_dataset(
    folder,
    names: Sequence[str] | None = None,
    classes: Sequence[str] = DEFAULT_CLASSES,
    image_kind: str = "bearing_angle",
    progress: Progress | None = None,
) -> LabelledDataset:
    """The :class:`LabelledImage` of each name (default: every ``NAME.json`` with a
    ``NAME.npz`` beside it, sorted), as a :class:`LabelledDataset`; ``image_kind``
    chooses the image (:func:`detection_images`); ``progress``
    (:data:`models.progress.Progress`) hears of each scan.

    Shapes whose label is not in ``classes`` are not loaded; they are counted per label
    in each image's and the dataset's ``skipped``. A box not inside the image (``x0, y0 >=
    0``, ``x1 <= width``, ``y1 <= height``) raises ``ValueError`` naming the file and the
    shape.
    """
    folder = Path(folder)
    names = _names_in(folder) if names is None else [str(n).strip() for n in names]
    total: Counter[str] = Counter()
    items = []
    for name in tracked(names, progress, "loading scans"):
        item = load_image(folder, name, classes, image_kind)
        total.update(item.skipped)
        items.append(item)
    return LabelledDataset(items, dict(total), classes)


def read_split(folder, split: str) -> list[str]:
    """The names listed in ``folder/split.txt`` (e.g. ``train`` or ``test``)."""
    text = (Path(folder) / f"{split}.txt").read_text()
    return [line.strip() for line in text.splitlines() if line.strip()]


def fit_factors(boxes) -> np.ndarray:
    """``min(28 / h, 56 / w)`` of each box: the factor ``scale_to_fit`` (and
    ``training_examples``) scales it by to fit :data:`OBJECT_WINDOW`."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    h = boxes[:, 3] - boxes[:, 1]
    w = boxes[:, 2] - boxes[:, 0]
    return np.minimum(OBJECT_WINDOW[0] / h, OBJECT_WINDOW[1] / w)


def object_windows(images: Sequence[LabelledImage]) -> tuple[list[np.ndarray], np.ndarray]:
    """Every object's normalised window (:func:`~models.detection.fragments.object_window`,
    fitting 28 x 56) and its class index."""
    windows, classes = [], []
    for item in images:
        for box, label in zip(item.boxes, item.labels, strict=True):
            windows.append(object_window(item.image, box))
            classes.append(int(label))
    return windows, np.asarray(classes, dtype=np.int64)


def box_sizes_for(images: Sequence[LabelledImage], n_classes: int) -> np.ndarray:
    """``(C, 2)`` per-class median (height, width) of the training boxes after scaling
    each by its own :func:`fit_factors` factor (so one side is 28 or 56): the box
    :func:`~models.detection.hough.detect` draws around a peak at the normalised scale.
    A class without training boxes gets the whole :data:`OBJECT_WINDOW`."""
    sizes = np.tile(np.asarray(OBJECT_WINDOW, dtype=np.float64), (n_classes, 1))
    boxes = np.concatenate([item.boxes for item in images]) if images else np.zeros((0, 4))
    labels = np.concatenate([item.labels for item in images]) if images else np.zeros(0)
    factors = fit_factors(boxes)
    hw = np.stack([boxes[:, 3] - boxes[:, 1], boxes[:, 2] - boxes[:, 0]], axis=1)
    scaled = hw * factors[:, None]
    for c in range(1, n_classes + 1):
        if np.any(labels == c):
            sizes[c - 1] = np.median(scaled[labels == c], axis=0)
    return sizes


def pyramid_scales(
    boxes,
    quantiles: Sequence[float] = DEFAULT_SCALE_QUANTILES,
    scale_range=SCALE_RANGE,
    step: float | None = None,
) -> tuple[float, ...]:
    """Pyramid levels covering the training objects (an object of :func:`fit_factors`
    factor ``s`` is at its normalised size in the image resized by ``s``).

    Without ``step``: the ``quantiles`` of the factors. With ``step`` (> 1): a geometric
    ladder ``hi, hi / step, hi / step^2, ...`` from the largest to the smallest quantile,
    so no object is more than ``sqrt(step)`` off a level. Clipped to ``scale_range``,
    rounded to 3 decimals, duplicates removed, largest first."""
    factors = fit_factors(boxes)
    if len(factors) == 0:
        return hough.DEFAULT_SCALES
    levels = np.clip(np.quantile(factors, np.asarray(quantiles, dtype=np.float64)), *scale_range)
    if step is not None:
        if not step > 1:
            raise ValueError(f"the pyramid step must exceed 1, got {step}")
        lo, hi = float(levels.min()), float(levels.max())
        count = int(np.floor(np.log(hi / lo) / np.log(step) + 0.5)) + 1
        levels = hi / step ** np.arange(count)
    return tuple(sorted({round(float(s), 3) for s in levels}, reverse=True))


def truth_json(item: LabelledImage, classes: Sequence[str], views=None) -> list[dict]:
    """The truth items of an image for ``evaluate_detections``; ``views`` replaces the
    annotated views (e.g. their :func:`~models.detection.detector.view_group`)."""
    views = item.views if views is None else np.asarray(views)
    return [
        {
            "label": classes[int(label) - 1],
            "box": [float(v) for v in box],
            "view": None if view < 0 else int(view),
            "difficult": bool(difficult),
        }
        for box, label, view, difficult in zip(
            item.boxes, item.labels, views, item.difficult, strict=True
        )
    ]


def active_levels(
    boxes, labels, n_labels: int, scales: Sequence[float], quantiles=(0.02, 0.98)
) -> np.ndarray:
    """bool ``(n_labels, len(scales))``: label ``k`` is active at a level when the
    ``quantiles`` range of its objects' :func:`fit_factors` meets the level's share of
    the (log) scale axis, the half-way points to its neighbours (the end levels reach
    as far again outwards)."""
    logs = np.log(np.asarray(scales, dtype=np.float64))
    order = np.argsort(-logs)
    sorted_logs = logs[order]
    gaps = np.abs(np.diff(sorted_logs)) / 2 if len(logs) > 1 else np.array([np.inf])
    upper = sorted_logs + np.r_[gaps[0], gaps]
    lower = sorted_logs - np.r_[gaps, gaps[-1]]
    factors = np.log(fit_factors(boxes))
    labels = np.asarray(labels).reshape(-1)
    active = np.ones((n_labels, len(logs)), dtype=bool)
    for k in range(1, n_labels + 1):
        mine = factors[labels == k]
        if len(mine) == 0:
            continue
        lo, hi = np.quantile(mine, quantiles)
        active[k - 1, order] = (upper >= lo) & (lower <= hi)
    return active


def hard_negatives(
    detector: Detector,
    images: Sequence[LabelledImage],
    per_image: int,
    max_iou: float = 0.4,
    min_distance: int = 3,
    progress: Progress | None = None,
) -> np.ndarray:
    """Bootstrapping (hard-negative mining): the Eq. (6) features, all fragments of the
    dictionary, of each image's ``per_image`` highest-scoring false peaks.

    A peak of label ``k`` at any pyramid level is false when its box overlaps every
    annotated object of label ``k`` by IoU < ``max_iou`` - this includes peaks on an
    object's parts and on objects of other labels, the confusions the voting stage
    makes - unless it sits almost exactly (IoU > 0.7) on an object of another label,
    where the pixel may be that label's positive. Returns float32
    ``(n, len(dictionary))`` rows to be added as background examples. ``progress``
    (:data:`models.progress.Progress`) hears of each image.
    """
    rows = []
    for item in tracked(images, progress, "mining hard negatives"):
        levels = [
            hough.level_candidates(
                item.image,
                s,
                detector.dictionary,
                detector.model,
                detector.box_sizes,
                min_distance,
                -np.inf,
                np.flatnonzero(detector.label_levels[:, i]) + 1,
                detector.settings.score_sigma,
                detector.settings.mirror_average,
            )
            for i, s in enumerate(detector.scales)
        ]
        # Only the best few per level can be among the image's top false peaks: gating
        # and testing those is enough (a level has tens of thousands of peaks).
        levels = [found.subset(np.argsort(-found.scores)[: 4 * per_image]) for found in levels]
        keep = detector.keep(item.depth, item.floor)
        if keep is not None:
            levels = [found.subset(keep(found)) for found in levels]
        scores, level_of, index = [], [], []
        for k, found in enumerate(levels):
            false = np.ones(len(found.scores), dtype=bool)
            if len(item.boxes) and len(found.scores):
                overlap = iou_matrix(found.boxes, item.boxes)
                same = found.labels[:, None] == item.labels[None, :]
                false = (np.where(same, overlap, 0.0).max(axis=1) < max_iou) & (
                    np.where(same, 0.0, overlap).max(axis=1) <= 0.7
                )
            false_peaks = np.flatnonzero(false)
            scores.append(found.scores[false_peaks])
            level_of.append(np.full(len(false_peaks), k))
            index.append(false_peaks)
        scores, level_of, index = (np.concatenate(v) for v in (scores, level_of, index))
        top = np.argsort(-scores, kind="stable")[:per_image]
        for k in np.unique(level_of[top]):
            chosen = index[top[level_of[top] == k]]
            rows.append(features_at(levels[k].level, detector.dictionary, levels[k].peaks[chosen]))
    if not rows:
        return np.zeros((0, len(detector.dictionary)), dtype=np.float32)
    return np.concatenate(rows)


def evaluate_on(
    detector: Detector,
    images: Sequence[LabelledImage],
    source_views: int = DEFAULT_SOURCE_VIEWS,
    progress: Progress | None = None,
    **overrides,
) -> dict:
    """Detect on each image (with its depth and floor: the range and height gates;
    ``overrides`` replace the detection settings) and compare with its annotations by
    the paper's rule (``evaluate_detections``; truth views grouped like the detector's);
    ``progress`` (:data:`models.progress.Progress`) hears of each image. Returns the
    report, with ``protocol`` (name "full" and :meth:`Detector.run_settings`: the peak
    threshold in voting units, ``max_detections``, the detector's ``score_sigma`` and
    ``mirror_average``, whether the second stage ran, the scores were ``calibrated`` and
    rejected boxes kept), ``detections_per_image``
    and ``detect_ms_median`` added."""
    evaluated, seconds = [], []
    for item in tracked(images, progress, "detecting"):
        start = time.perf_counter()
        detections = detector.detect(item.image, item.depth, item.floor, **overrides)
        seconds.append(time.perf_counter() - start)
        views = None
        if detector.n_views is not None:
            views = view_group(item.views, source_views, detector.n_views)
        evaluated.append(
            {
                "detections": detector.detections_json(detections),
                "truth": truth_json(item, detector.classes, views),
            }
        )
    report = evaluate_detections(evaluated, detector.classes, n_views=detector.n_views)
    report["protocol"] = {"name": "full", **detector.run_settings(**overrides)}
    report["detections_per_image"] = float(np.mean([len(e["detections"]) for e in evaluated]))
    report["detect_ms_median"] = round(float(np.median(seconds)) * 1e3, 1)
    return report


def view_labelled(
    images: Sequence[LabelledImage], n_classes: int, n_views: int | None, source_views: int
) -> tuple[list[LabelledImage], np.ndarray, np.ndarray]:
    """The images with model labels, and ``label_classes`` / ``label_views``.

    Single view (``n_views`` None): labels are the classes. Multiview: object of class
    ``c`` in view group ``g`` (:func:`~models.detection.detector.view_group`) gets label
    ``(c - 1) * n_views + g + 1``; an object without a view annotation is an error (it
    could be given no label), unless it is flagged difficult: training leaves it out, so
    it gets its class's first view label.
    """
    if n_views is None:
        labels = np.arange(1, n_classes + 1, dtype=np.int64)
        return list(images), labels, np.full(n_classes, -1, dtype=np.int64)
    relabelled = []
    for item in images:
        unknown = (item.views < 0) & ~item.difficult
        if np.any(unknown):
            raise ValueError(
                f"{item.name}: {int(np.sum(unknown))} objects have no view=K "
                f"annotation; a {n_views}-view detector needs every object's view"
            )
        groups = np.maximum(view_group(item.views, source_views, n_views), 0)
        relabelled.append(replace(item, labels=(item.labels - 1) * n_views + groups + 1))
    label_classes = np.repeat(np.arange(1, n_classes + 1, dtype=np.int64), n_views)
    label_views = np.tile(np.arange(n_views, dtype=np.int64), n_classes)
    return relabelled, label_classes, label_views


def check_probe_options(image_kind: str, probes: bool) -> None:
    """Raise ``ValueError`` unless ``image_kind`` (:data:`~models.detection.images.IMAGE_KINDS`)
    and ``probes`` go together: probes read a depth or height channel, and the height
    channel is there for the probes (fragments are not cut from it)."""
    names = channel_names(image_kind)
    if "height" in names and not probes:
        raise ValueError(f"the height channel of {image_kind} images is there for probes")
    if probes and not {"depth", "height"} & set(names):
        raise ValueError(f"probes read depth or height channels; {image_kind} images have none")


def fit_detector(
    images: Sequence[LabelledImage],
    classes: Sequence[str] = DEFAULT_CLASSES,
    n_fragments: int = 600,
    n_rounds: int = 60,
    n_thresholds: int = 200,
    search: str = "exhaustive",
    n_negatives: int = 30,
    rng: np.random.Generator | int | None = None,
    scale_quantiles: Sequence[float] = DEFAULT_SCALE_QUANTILES,
    bootstrap_rounds: int = 0,
    mined_per_image: int = 100,
    jitter: int = 0,
    part_negatives: int = 0,
    mask_radius: int = 0,
    scale_step: float | None = None,
    use_range: bool = True,
    use_height: bool = True,
    n_views: int | None = None,
    source_views: int = DEFAULT_SOURCE_VIEWS,
    settings: DetectionSettings | None = None,
    image_kind: str = "bearing_angle",
    learning_rate: float = 1.0,
    n_members: int = 1,
    probes: bool = False,
    progress: Progress | None = None,
) -> Detector:
    """Train a :class:`~models.detection.detector.Detector` on labelled BA images.

    0. Multiview (``n_views``): every (class, view group) pair becomes a label of its
       own (:func:`view_labelled`); the rest treats labels as classes. Objects flagged
       ``difficult`` are left out of every step below (no fragments, examples, box
       sizes, levels or gates); no background negative or mined peak of their own label
       is taken on them.
    1. Every object's window, in the image scaled so it fits 28 x 56
       (:func:`~models.detection.fragments.object_window`), and ``n_fragments``
       fragments cut from these windows (``sample_fragments``; from the BA and depth
       channels only), each voting through a ``(2 mask_radius + 1)`` square mask (Eq.
       6's ``w_j``). With ``probes`` (not in the paper) the dictionary adds the metric
       probes of the image's depth and height channels (``metric_probes``).
    2. ``training_examples``: per object one positive at its centre in that image (and
       its neighbours within ``jitter``), ``n_negatives`` background pixels and
       ``part_negatives`` pixels on objects of other scales; Eq. (6) features of all
       fragments.
    3. JointBoost with ``n_rounds`` shared stumps, ``n_thresholds``, ``search`` and
       the shrinkage ``learning_rate`` (1 = the paper's). With ``n_members`` > 1 (not in
       the paper) steps 1-3 run that many times, each with its own fragments and
       negatives from the one ``rng``, and the detector scores the mean of the members'
       ``F(x, c)`` (:meth:`JointBoostClassifier.averaged`; the fragment dictionaries end
       to end): an ensemble, one model in the file.
    4. ``box_sizes``: :func:`box_sizes_for` (per-label median normalised box);
       ``scales``: :func:`pyramid_scales` over all training boxes (``scale_quantiles``,
       ``scale_step``); ``label_levels``: :func:`active_levels`.
    5. ``bootstrap_rounds`` times: :func:`hard_negatives` (``mined_per_image`` false
       peaks per training image) are added to the background examples and JointBoost is
       refitted from scratch on the grown set.
    6. ``use_range``: the range gate (:mod:`models.detection.range_gate`) is fitted on
       the training boxes and applied when the detector is given the scan's depth;
       ``use_height``: the height gate (:mod:`models.detection.height_gate`), on the
       :func:`ideal_boxes` of the objects of the scans whose floor was found, applied
       when the detector is given the scan's depth and floor.

    ``image_kind`` names the images given (:func:`detection_images`), recorded so the
    detector is run on the same kind. The returned detector is
    :meth:`~models.detection.detector.Detector.compacted` (only the fragments its stumps
    use) and records the settings in ``training``. ``progress``
    (:data:`models.progress.Progress`) hears of the examples, each boosting round and
    any hard-negative mining.
    """
    # JointBoost checks its parameters too, but only after the features are computed.
    JointBoostClassifier(n_rounds, n_thresholds, search, learning_rate)._check_params(1)
    integral = isinstance(n_members, numbers.Integral) and not isinstance(n_members, bool)
    if not integral or n_members < 1:
        raise ValueError(f"n_members must be a whole number >= 1, got {n_members!r}")
    if n_members > 1 and bootstrap_rounds:
        # Mined negatives are features of one dictionary; the members have their own.
        raise ValueError("bootstrap_rounds needs n_members = 1")
    check_probe_options(image_kind, probes)
    check_mirror_views(settings is not None and settings.mirror_average, n_views)
    names = channel_names(image_kind)
    classes = tuple(classes)
    config = {
        "classes": list(classes),
        "n_fragments": n_fragments,
        "n_rounds": n_rounds,
        "n_thresholds": n_thresholds,
        "search": search,
        "learning_rate": learning_rate,
        "n_members": n_members,
        "probes": probes,
        "n_negatives": n_negatives,
        "scale_quantiles": list(scale_quantiles),
        "bootstrap_rounds": bootstrap_rounds,
        "mined_per_image": mined_per_image,
        "jitter": jitter,
        "part_negatives": part_negatives,
        "mask_radius": mask_radius,
        "scale_step": scale_step,
        "use_range": use_range,
        "use_height": use_height,
        "n_views": n_views,
        "source_views": source_views,
        "images": len(images),
        "image_kind": image_kind,
    }
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    images, label_classes, label_views = view_labelled(images, len(classes), n_views, source_views)
    # What the detector learns from: every object not flagged difficult. The difficult
    # ones stay in ``images`` as places where no negative example is drawn.
    trained = [item.without_difficult() for item in images]
    n_labels = len(label_classes)
    windows, window_classes = object_windows(trained)
    if not windows:
        raise ValueError(f"no training objects of the classes {classes}")
    present = set(window_classes.tolist())
    missing = [
        _label_name(k, classes, label_classes, label_views)
        for k in range(1, n_labels + 1)
        if k not in present
    ]
    if missing:
        raise ValueError(f"no training objects of {missing}")
    channels = {image_channels(item.image) for item in images}
    if channels - {n_channels(image_kind)}:
        raise ValueError(
            f"{image_kind} images have {n_channels(image_kind)} channel(s); the training "
            f"images have {sorted(channels)}"
        )

    def dictionary_of_member() -> FragmentDictionary:
        fragments = sample_fragments(
            windows,
            window_classes,
            n_fragments,
            rng,
            mask_radius=mask_radius,
            channels=channel_indices(image_kind, APPEARANCE_CHANNELS),
        )
        if not probes:
            return fragments
        metric = metric_probes(
            len(names),
            names.index("height") if "height" in names else None,
            names.index("depth") if "depth" in names else None,
            mask_radius,
        )
        return FragmentDictionary.concatenated([fragments, metric])

    def boost(X, y) -> JointBoostClassifier:
        model = JointBoostClassifier(
            n_rounds=n_rounds,
            n_thresholds=n_thresholds,
            search=search,
            learning_rate=learning_rate,
            random_state=int(rng.integers(2**31)),
        )
        return model.fit(X, y, progress=progress)

    members, n_negatives_seen = [], 0
    for _ in range(n_members):
        dictionary = dictionary_of_member()
        X, y = training_examples(
            [item.image for item in images],
            [item.boxes for item in images],
            [item.labels for item in images],
            dictionary,
            n_negatives=n_negatives,
            rng=rng,
            jitter=jitter,
            part_negatives=part_negatives,
            progress=progress,
            difficult_per_image=[item.difficult for item in images],
        )
        members.append((dictionary, boost(X, y)))
        n_negatives_seen += int(np.sum(y == 0))
    if n_members > 1:
        dictionary = FragmentDictionary.concatenated([d for d, _ in members])
        model = JointBoostClassifier.averaged([m for _, m in members])
    else:
        ((dictionary, model),) = members

    all_boxes = np.concatenate([item.boxes for item in trained])
    all_labels = np.concatenate([item.labels for item in trained])
    scales = pyramid_scales(all_boxes, scale_quantiles, step=scale_step)
    box_sizes = box_sizes_for(trained, n_labels)
    height_gates = None
    if use_height:
        height_gates = _height_gates(trained, label_classes, box_sizes, scales)
    detector = Detector(
        dictionary=dictionary,
        model=model,
        classes=classes,
        label_classes=label_classes,
        label_views=label_views,
        box_sizes=box_sizes,
        scales=scales,
        label_levels=active_levels(all_boxes, all_labels, n_labels, scales),
        range_gates=_range_gates(trained, n_labels) if use_range else None,
        height_gates=height_gates,
        n_views=n_views,
        source_views=source_views,
        image_kind=image_kind,
        settings=settings or DetectionSettings(),
        training=config,
    )
    if int(detector.model.n_classes_) != n_labels:
        raise ValueError(f"model has {detector.model.n_classes_} labels, expected {n_labels}")
    for _ in range(bootstrap_rounds):
        mined = hard_negatives(detector, images, mined_per_image, progress=progress)
        X = np.concatenate([X, mined])
        y = np.concatenate([y, np.zeros(len(mined), dtype=y.dtype)])
        detector.model = boost(X, y)
        n_negatives_seen += len(mined)
    # Every member has the same positives and negatives of its own: all are counted.
    config["examples"] = {"positives": int(np.sum(y > 0)), "negatives": n_negatives_seen}
    return detector.compacted()


def _range_gates(images: Sequence[LabelledImage], n_labels: int) -> np.ndarray | None:
    if any(item.depth is None for item in images):
        return None
    factors = np.concatenate([fit_factors(item.boxes) for item in images])
    ranges = np.concatenate([box_ranges(item.boxes, item.depth) for item in images])
    labels = np.concatenate([item.labels for item in images])
    return fit_gates(factors, ranges, labels, n_labels)


def _height_gates(
    images: Sequence[LabelledImage], label_classes, box_sizes: np.ndarray, scales
) -> np.ndarray | None:
    """:func:`fit_height_gates` on the boxes the detector would draw around the objects
    of the images with a depth and a floor (:func:`ideal_boxes`: the gate judges those,
    not the annotations); None (no gate) when there are none."""
    measured = [item for item in images if item.depth is not None and item.floor is not None]
    if not any(len(item.boxes) for item in measured):
        return None
    heights = []
    for item in measured:
        boxes = ideal_boxes(item.boxes, item.labels, box_sizes, scales)
        heights.append(box_edge_heights(boxes, item.depth, item.floor))
    labels = np.concatenate([item.labels for item in measured])
    return fit_height_gates(np.concatenate(heights), labels, label_classes)


def ideal_boxes(boxes, labels, box_sizes: np.ndarray, scales) -> np.ndarray:
    """The box a perfect detection of each object would get: its label's
    ``box_sizes`` row at the pyramid level nearest its :func:`fit_factors` factor,
    mapped back to image pixels, drawn by :func:`~models.detection.hough.boxes_at` on
    the pixel holding the object's centre. float64 ``(n, 4)``."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    levels = np.asarray(scales, dtype=np.float64)
    nearest = np.argmin(np.abs(np.log(levels[None, :] / fit_factors(boxes)[:, None])), axis=1)
    size = box_sizes[np.asarray(labels, dtype=np.int64) - 1] / levels[nearest][:, None]
    peaks = np.array([centre_pixel(box) for box in boxes], dtype=np.int64).reshape(-1, 2)
    return hough.boxes_at(peaks, size[:, 0], size[:, 1])


def _label_name(label: int, classes, label_classes, label_views) -> str:
    name = classes[int(label_classes[label - 1]) - 1]
    view = int(label_views[label - 1])
    return name if view < 0 else f"{name} view {view}"
