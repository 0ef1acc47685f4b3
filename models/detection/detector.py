"""A trained multiclass / multiview detector: what it detects, how, and its file.

The JointBoost model knows only labels ``1..L``. In a single-view detector label ``k``
is class ``k``; in a multiview detector (paper 000, Section III-D) every (class, view)
pair is a label of its own, ``label_classes[k - 1]`` and ``label_views[k - 1]`` say which,
and the |V| view classifiers of a class are trained jointly with all the others. At
detection time all labels vote; detections of one class overlapping by more than the
NMS IoU (0.5) are merged whatever their view, and the highest-scoring one is kept, so
the reported view is ``argmax_v F(x, v | c)``.

Views: annotations carry the view index ``K`` of ``source_views`` views evenly spaced
over 360 degrees (12 in DUT-3-D, 30 degrees apart). :func:`view_group` merges
neighbouring source views into ``n_views`` groups, as the paper's label maps (1,1,2,2,...)
for 6, (1,1,1,2,2,2,...) for 4 and (1 x 6, 2 x 6) for 2 views.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from models.detection import artifact, height_gate, hough, range_gate
from models.detection.calibration import ScoreCalibration
from models.detection.fragments import FragmentDictionary
from models.detection.images import IMAGE_KINDS, channel_names, n_channels
from models.detection.jointboost import JointBoostClassifier
from models.progress import Progress, tracked
from models.reclassify.cascade import Cascade, rank_rejected_last
from models.scan.resample import PixelTransform

#: Views of a DUT-3-D object annotation (the simulator's ``view=K``, K in 0..11).
DEFAULT_SOURCE_VIEWS = 12

#: The gates a detector may carry (:meth:`Detector.without_gates`), by name.
GATES = ("range", "height")


def view_group(views, source_views: int, n_views: int) -> np.ndarray:
    """The group ``0..n_views-1`` of each source view ``0..source_views-1``:
    ``view * n_views // source_views``, i.e. runs of ``source_views / n_views``
    neighbouring views (``n_views`` must divide ``source_views``). -1 stays -1."""
    if source_views < 1 or n_views < 1 or source_views % n_views:
        raise ValueError(f"{n_views} views must divide the {source_views} annotated views")
    views = np.asarray(views, dtype=np.int64)
    if np.any((views < -1) | (views >= source_views)):
        raise ValueError(f"views must be -1 or in 0..{source_views - 1}, got {views.tolist()}")
    return np.where(views < 0, -1, views * n_views // source_views)


def _in_scan(candidates: hough.LevelCandidates, to_image: PixelTransform):
    """``candidates`` of an image that ``to_image`` maps the scan to, as the gates see
    them in the scan: boxes in scan pixels, the scale their level has on the scan."""
    scale = candidates.scale * float(np.sqrt(to_image.scale_x * to_image.scale_y))
    return replace(candidates, scale=scale, boxes=to_image.to_source(candidates.boxes))


def _check_scan_inputs(image_shape, depth, floor, to_image: PixelTransform | None) -> None:
    """Raise ``ValueError`` naming what is wrong when the scan's ``depth`` and ``floor``
    cannot be the image's (``to_image`` None: the same shape) or the scan the image was
    cut from (``to_image``: a 2-D depth holding the image's whole extent)."""
    scan = tuple(image_shape)
    if depth is not None:
        if np.ndim(depth) != 2:
            raise ValueError(f"depth must be (rows, columns), got shape {np.shape(depth)}")
        if to_image is None and np.shape(depth) != scan:
            raise ValueError(f"depth {np.shape(depth)} and image {scan} differ in shape")
        if to_image is not None:
            region = to_image.to_source(np.array([0.0, 0.0, scan[1], scan[0]]))
            slack = 1.0 / min(to_image.scale_x, to_image.scale_y)  # the scaled size is rounded
            n_rows, n_cols = np.shape(depth)
            left, top, right, bottom = region
            if min(left, top) < -slack or right > n_cols + slack or bottom > n_rows + slack:
                raise ValueError(
                    f"the image ({scan[1]} x {scan[0]} px) maps to scan pixels "
                    f"{np.round(region, 1).tolist()}, outside the depth {np.shape(depth)}: "
                    "depth and floor must be the whole scan's"
                )
        scan = np.shape(depth)
    elif to_image is not None:
        return  # nothing to judge in the scan: no gate applies
    if floor is not None and (floor.per_metre.shape != scan or floor.at_zero.shape != scan[1:]):
        raise ValueError(f"floor {floor.per_metre.shape} and scan {scan} differ in shape")


def _height_bounds(gates, n_labels: int) -> np.ndarray:
    """``gates`` as float64 ``(n_labels, 4)`` low <= high pairs (infinite = open), or a
    ValueError naming what is wrong (a crafted file must not load as a gate that drops
    every detection)."""
    gates = np.asarray(gates)
    if not (np.issubdtype(gates.dtype, np.integer) or np.issubdtype(gates.dtype, np.floating)):
        raise ValueError(f"height_gates must be real numbers, got dtype {gates.dtype}")
    gates = gates.astype(np.float64)
    if gates.shape != (n_labels, 4):
        raise ValueError(f"height_gates must have shape ({n_labels}, 4), got {gates.shape}")
    if np.isnan(gates).any() or np.any(gates[:, [0, 2]] > gates[:, [1, 3]]):
        raise ValueError("height_gates must be (low, high, low, high) bounds, low <= high")
    return gates


def _version_of(arrays) -> int:
    """The detector format version (:mod:`models.detection.artifact`) that an archive
    with these members carries: the version :meth:`Detector.save` writes for them."""
    if "fragments/kind" in arrays:
        return 6
    if "fragments/n_channels" in arrays:
        return 5
    if "height_gates" in arrays:
        return 4
    if any(name.startswith("calibration/") for name in arrays):
        return 3
    return 2 if "fragments/mask_radius" in arrays else 1


#: The score maps' smoothing of a new detector (:func:`models.detection.hough.smoothed`,
#: px at the normalised scale) and its peak threshold on the smoothed score (smoothing
#: lowers the peaks: at threshold 0 it costs recall). Measured in docs/DETECTION.md
#: ("Smoothed score maps").
SCORE_SIGMA = 1.5
PEAK_THRESHOLD = -2.0


@dataclass
class DetectionSettings:
    """Defaults of :meth:`Detector.detect`: peak ``threshold``, per-class ``nms_iou``,
    peak ``min_distance`` (px), the ``low_confidence`` band ``(low, high)`` (or None)
    whose detections are flagged for the reclassifier, ``max_detections``, how many
    of the voting stage's best detections (by voting score, before the second stage and
    calibration) go on (None: all), ``score_sigma``, the Gaussian that smooths the
    score maps before their peaks are taken (0: none; a detector saved before it
    existed has 0), and ``mirror_average``, whether each map is the mean of the image's
    and its mirror's (:func:`models.detection.hough.mirror_averaged`; twice the work;
    False in files saved before it existed). On dut3d a gated scan had 20-130 peaks
    above threshold 0 unsmoothed and up to ~700 above -5, and 700-1100 above 0 with both
    gates skipped; smoothed, the service's default keeps about 50 above -2
    (docs/DETECTION.md); the cap only bounds the work at much lower thresholds."""

    threshold: float = PEAK_THRESHOLD
    nms_iou: float = 0.5
    min_distance: int = 3
    low_confidence: tuple[float, float] | None = None
    max_detections: int | None = 3000
    score_sigma: float = SCORE_SIGMA
    mirror_average: bool = False

    def __post_init__(self) -> None:
        check_max_detections(self.max_detections)
        hough.check_score_sigma(self.score_sigma)
        if not isinstance(self.mirror_average, bool | np.bool_):
            raise ValueError(f"mirror_average must be true or false, got {self.mirror_average!r}")
        self.mirror_average = bool(self.mirror_average)


def mirrors_cleanly(n_views: int | None) -> bool:
    """Whether a detector of ``n_views`` view groups can average its maps with the
    mirrored image's: without views, or with one group of every view (a view's mirror
    image is another view)."""
    return n_views in (None, 1)


def check_mirror_views(mirror_average: bool, n_views: int | None) -> None:
    """Raise ``ValueError`` for ``mirror_average`` where :func:`mirrors_cleanly` says
    no."""
    if mirror_average and not mirrors_cleanly(n_views):
        raise ValueError(
            f"mirror_average needs a detector without views (got {n_views}): a view's "
            "mirror image is another view"
        )


def check_max_detections(cap) -> None:
    """Raise ``ValueError`` unless ``cap`` (``max_detections``) is None or an int >= 1."""
    if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or cap < 1):
        raise ValueError(f"max_detections must be an integer >= 1 or None, got {cap!r}")


@dataclass(eq=False)
class Detector:
    """A trained detector.

    dictionary : the fragments the model uses (and only those)
    model : JointBoost with labels ``1..L``
    classes : the class names, ``classes[c - 1]`` for class ``c``
    label_classes : int64 ``(L,)`` class ``1..C`` of each model label
    label_views : int64 ``(L,)`` view group of each label, -1 in a single-view detector
    n_views : view groups per class (None: single view)
    source_views : views of the annotations the groups were made from
    box_sizes : float64 ``(L, 2)`` (height, width) box of each label at the normalised
        scale (objects fit 28 x 56)
    scales : pyramid scales
    label_levels : bool ``(L, len(scales))``, where each label is looked for (the levels
        its training objects' sizes reach); None = every label at every level
    range_gates : float64 ``(L, 2)`` low/high of scale factor over range (1/m) per
        label (:mod:`models.detection.range_gate`); None = no range gate
    height_gates : float64 ``(L, 4)`` low/high bottom-edge and top-edge heights above
        the floor (m) per label (:mod:`models.detection.height_gate`); None = no height
        gate
    image_kind : the image it detects on, one of
        :data:`models.detection.images.IMAGE_KINDS` (``"bearing_angle"``, ``"depth"`` or
        both as two channels, :func:`~models.detection.images.detection_images`); its
        channel count is the dictionary's
    settings : detection defaults
    training : JSON-able description of how it was trained (config, dataset hash, ...)
    cascade : the reclassifiers of the second stage (:mod:`models.reclassify.cascade`),
        None for a voting-only detector
    calibration : per-(label, level) score calibration
        (:mod:`models.detection.calibration`), None to rank by the voting score
    """

    dictionary: FragmentDictionary
    model: JointBoostClassifier
    classes: tuple[str, ...]
    label_classes: np.ndarray
    label_views: np.ndarray
    box_sizes: np.ndarray
    scales: tuple[float, ...]
    label_levels: np.ndarray | None = None
    range_gates: np.ndarray | None = None
    height_gates: np.ndarray | None = None
    n_views: int | None = None
    source_views: int = DEFAULT_SOURCE_VIEWS
    image_kind: str = "bearing_angle"
    settings: DetectionSettings = field(default_factory=DetectionSettings)
    training: dict = field(default_factory=dict)
    cascade: Cascade | None = None
    calibration: ScoreCalibration | None = None

    def __post_init__(self) -> None:
        self.classes = tuple(self.classes)
        self.label_classes = np.asarray(self.label_classes, dtype=np.int64).reshape(-1)
        self.label_views = np.asarray(self.label_views, dtype=np.int64).reshape(-1)
        self.box_sizes = np.asarray(self.box_sizes, dtype=np.float64).reshape(-1, 2)
        self.scales = tuple(float(s) for s in self.scales)
        if len(set(self.scales)) != len(self.scales):
            raise ValueError(f"pyramid scales must be distinct, got {self.scales}")
        if n_channels(self.image_kind) != self.dictionary.n_channels:
            raise ValueError(
                f"{self.image_kind} images have {n_channels(self.image_kind)} channel(s); the "
                f"fragments are cut from {self.dictionary.n_channels}"
            )
        self.dictionary.check_probes(channel_names(self.image_kind))
        for c, reclassifier in (self.cascade.reclassifiers if self.cascade else {}).items():
            if reclassifier.n_channels != self.dictionary.n_channels:
                raise ValueError(
                    f"the reclassifier of {self.classes[c - 1]} describes "
                    f"{reclassifier.n_channels}-channel images; the fragments are cut from "
                    f"{self.dictionary.n_channels}"
                )
        n_labels = len(self.label_classes)
        if self.label_levels is None:
            self.label_levels = np.ones((n_labels, len(self.scales)), dtype=bool)
        self.label_levels = np.asarray(self.label_levels, dtype=bool)
        if self.label_levels.shape != (n_labels, len(self.scales)):
            raise ValueError(f"label_levels must be ({n_labels}, {len(self.scales)})")
        if not (len(self.label_views) == len(self.box_sizes) == n_labels):
            raise ValueError("label_classes, label_views and box_sizes differ in length")
        check_mirror_views(self.settings.mirror_average, self.n_views)
        if self.range_gates is not None:
            self.range_gates = np.asarray(self.range_gates, dtype=np.float64).reshape(n_labels, 2)
        if self.height_gates is not None:
            self.height_gates = _height_bounds(self.height_gates, n_labels)
        levels = (n_labels, len(self.scales))
        if self.calibration is not None and self.calibration.intercept.shape != levels:
            raise ValueError(f"calibration must be for {levels[0]} labels x {levels[1]} levels")
        if n_labels and (
            self.label_classes.min() < 1 or self.label_classes.max() > len(self.classes)
        ):
            raise ValueError(f"label_classes must lie in 1..{len(self.classes)}")

    def keep(
        self,
        depth: np.ndarray | None,
        floor: height_gate.Floor | None = None,
        to_image: PixelTransform | None = None,
    ):
        """The ``keep`` of :func:`models.detection.hough.detect` for a scan with this
        depth (metres) and floor: the range gate (with a depth) and the height gate (with
        a depth and a floor) that the detector has; None when neither applies. With
        ``to_image`` (scan pixels -> the detected image's: a crop, scaled) the gates
        judge each box where it lies in the scan, at its level's scale times the
        transform's."""
        applied = self.applied_gates(depth, floor)
        gates = []
        if "range" in applied:
            margin = range_gate.pyramid_margin(self.scales)
            gates.append(range_gate.gate(self.range_gates, depth, margin))
        if "height" in applied:
            gates.append(height_gate.gate(self.height_gates, depth, floor))
        if not gates:
            return None

        def keep(candidates) -> np.ndarray:
            if to_image is not None:
                candidates = _in_scan(candidates, to_image)
            # Both gates judge a box at its range: take it once, and ask the second gate
            # only about the boxes the first kept.
            ranges = range_gate.box_ranges(candidates.boxes, depth)
            kept = np.ones(len(candidates.scores), dtype=bool)
            for one in gates:
                alive = kept.copy()
                kept[alive] = one(candidates.subset(alive), ranges[alive])
            return kept

        return keep

    def applied_gates(
        self, depth: np.ndarray | None, floor: height_gate.Floor | None = None
    ) -> tuple[str, ...]:
        """The gates (:data:`GATES`) :meth:`keep` applies to a scan with this depth and
        floor: each one the detector has, the range gate with a depth, the height gate
        with a depth and a floor (a scan whose floor was not found is not height-gated)."""
        usable = {"range": depth is not None, "height": depth is not None and floor is not None}
        return tuple(name for name in self.gates if usable[name])

    def detect(
        self,
        image: np.ndarray,
        depth: np.ndarray | None = None,
        floor: height_gate.Floor | None = None,
        reclassify: bool = True,
        calibrated: bool = True,
        keep_rejected: bool = False,
        to_image: PixelTransform | None = None,
        **overrides,
    ) -> list[hough.Detection]:
        """:func:`models.detection.hough.detect` on a hole-filled BA image (image layout)
        with :attr:`settings`, any of which ``overrides`` replaces; NMS merges the labels
        (views) of one class. With the scan's ``depth`` (metres, same layout) the range
        gate applies, with its depth and ``floor`` the height gate. Then, with a
        :attr:`cascade` and ``reclassify``, the boxes below their class's precise score
        are re-judged (:meth:`Cascade.apply`; its per-class band replaces
        ``settings.low_confidence`` for the classes it covers). Last, with a
        :attr:`calibration` and ``calibrated`` (and the trained ``scales``), every score
        becomes its calibrated log-odds (the voting score moves to ``vote_score``) and
        the detections are re-ranked by it. With ``keep_rejected`` the boxes the second
        stage rejects stay, as ``stage="rejected"``, scored at least 1 below every kept
        box (:func:`~models.reclassify.cascade.rank_rejected_last`; it needs a finite
        threshold). ``image`` may be part of the scan, scaled (a crop of the cropped
        protocol): ``to_image`` maps the scan's pixels, those of ``depth`` and ``floor``,
        to it, and the gates judge each box in the scan (:meth:`keep`).
        ``Detection.label`` is the model label: see :meth:`detections_json` for class and
        view."""
        _check_scan_inputs(np.shape(image)[:2], depth, floor, to_image)
        for fixed in ("score_sigma", "mirror_average"):
            if fixed in overrides:
                # The calibration and the second stage's band were fitted on its scores.
                raise ValueError(f"{fixed} is fixed when a detector is trained; train another")
        options = {"scales": self.scales, "groups": self.label_classes}
        options["keep"] = self.keep(depth, floor, to_image)
        # Other scales than the trained ones: every label at every level.
        options["active"] = self.label_levels if "scales" not in overrides else None
        options.update(vars(self.settings), **overrides)
        threshold = float(options["threshold"])
        keep_rejected = self.keeps_rejected(reclassify, keep_rejected)
        if keep_rejected and not np.isfinite(threshold):
            raise ValueError(
                f"keep_rejected ranks rejected boxes below the peak threshold, so it needs "
                f"a finite threshold; got {threshold}"
            )
        detections = hough.detect(image, self.dictionary, self.model, self.box_sizes, **options)
        if self.reclassifies(reclassify):
            detections = self.cascade.apply(image, detections, self.label_classes, keep_rejected)
        calibrates = self.calibrates(calibrated, overrides)
        if calibrates:
            detections = self._calibrated(detections)
        if keep_rejected:
            # Every voting score lies between the threshold and the most the stumps give.
            highest = self.model.max_decision_  # (L,), one per model label
            if calibrates:
                bounds = self.calibration.log_odds_range(threshold, highest)
            else:
                bounds = (threshold, float(highest.max()))
            detections = rank_rejected_last(detections, *bounds)
        return detections

    def keeps_rejected(self, reclassify: bool = True, keep_rejected: bool = False) -> bool:
        """Whether :meth:`detect` with these arguments keeps the boxes the second stage
        rejects: only when it runs (:meth:`reclassifies`)."""
        return bool(keep_rejected) and self.reclassifies(reclassify)

    def reclassifies(self, reclassify: bool = True) -> bool:
        """Whether :meth:`detect` with ``reclassify`` runs the second stage: only with a
        :attr:`cascade`."""
        return reclassify and self.cascade is not None

    def calibrates(self, calibrated: bool = True, overrides=()) -> bool:
        """Whether :meth:`detect` with ``calibrated`` and ``overrides`` calibrates: only
        with a calibration, and at the trained pyramid levels."""
        return calibrated and self.calibration is not None and "scales" not in overrides

    def run_settings(
        self,
        reclassify: bool = True,
        calibrated: bool = True,
        keep_rejected: bool = False,
        **overrides,
    ) -> dict:
        """What :meth:`detect` with these arguments runs with: the peak ``threshold``
        (float), ``max_detections``, the detector's ``score_sigma`` and
        ``mirror_average`` (fixed at training), and whether it ``reclassify``-es, its
        scores are ``calibrated`` (:meth:`reclassifies`, :meth:`calibrates`) and it keeps
        the boxes the second stage rejects (``keep_rejected``). Reports record it."""
        return {
            "threshold": float(overrides.get("threshold", self.settings.threshold)),
            "max_detections": overrides.get("max_detections", self.settings.max_detections),
            "score_sigma": float(self.settings.score_sigma),
            "mirror_average": self.settings.mirror_average,
            "reclassify": self.reclassifies(reclassify),
            "calibrated": self.calibrates(calibrated, overrides),
            "keep_rejected": self.keeps_rejected(reclassify, keep_rejected),
        }

    def voting_detections(
        self, images, progress: Progress | None = None
    ) -> list[list[hough.Detection]]:
        """The voting stage alone (no reclassifier, no calibration) on each of ``images``
        (``LabelledImage``, with depth and floor): what the second stage and the
        calibration are fitted on. ``progress``: :data:`models.progress.Progress`."""
        return [
            self.detect(item.image, item.depth, item.floor, reclassify=False, calibrated=False)
            for item in tracked(images, progress, "voting on the training scans")
        ]

    def _calibrated(self, detections: Sequence[hough.Detection]) -> list[hough.Detection]:
        """``detections`` (voting scores, at the trained levels) with calibrated scores,
        best first."""
        if not detections:
            return []
        scores = np.array([d.score for d in detections])
        log_odds = self.calibration.log_odds(
            [d.label for d in detections], self.level_indices(detections), scores
        )
        out = [
            replace(d, score=float(value), vote_score=float(d.score))
            for d, value in zip(detections, log_odds, strict=True)
        ]
        out.sort(key=lambda d: -d.score)
        return out

    def level_indices(self, detections: Sequence[hough.Detection]) -> np.ndarray:
        """int64 index into :attr:`scales` of each detection's pyramid level."""
        index = {scale: i for i, scale in enumerate(self.scales)}
        return np.array([index[d.scale] for d in detections], dtype=np.int64)

    def detections_json(self, detections: Sequence[hough.Detection]) -> list[dict]:
        """The detection JSON items (DESIGN.md): ``label`` (class name), ``view`` (group
        or None), ``score`` (what detections are ranked by: the calibrated log-odds of a
        calibrated detector, else the voting score), ``vote_score`` (the voting score
        ``F(x, c)``), ``box``, ``stage`` ("vote", "reclassified" or "rejected"),
        ``low_confidence``."""
        out = []
        for d in detections:
            view = int(self.label_views[d.label - 1])
            out.append(
                {
                    "label": self.classes[int(self.label_classes[d.label - 1]) - 1],
                    "view": None if view < 0 else view,
                    "score": float(d.score),
                    "vote_score": float(d.score if d.vote_score is None else d.vote_score),
                    "box": [float(v) for v in d.box],
                    "stage": d.stage,
                    "low_confidence": bool(d.low_confidence),
                }
            )
        return out

    @property
    def gates(self) -> tuple[str, ...]:
        """The names (:data:`GATES`) of the gates this detector has."""
        have = {"range": self.range_gates, "height": self.height_gates}
        return tuple(name for name in GATES if have[name] is not None)

    def without_gates(self, names: Sequence[str]) -> Detector:
        """The same detector without the gates ``names`` (of :data:`GATES`): to see what
        a gate keeps out, or to run a detector on scans its gates do not suit (a sensor
        mounted upside down, a floor that is not the one the objects stand on)."""
        unknown = sorted(set(names) - set(GATES))
        if unknown:
            raise ValueError(f"unknown gates {unknown}; choose from {', '.join(GATES)}")
        return replace(
            self,
            range_gates=None if "range" in names else self.range_gates,
            height_gates=None if "height" in names else self.height_gates,
        )

    def compacted(self) -> Detector:
        """The same detector keeping only the fragments the model uses (the model's
        feature indices renumbered): what is saved and deployed."""
        used = np.unique(self.model.features_)
        model = JointBoostClassifier.from_arrays(self.model.to_arrays())
        model.features_ = np.searchsorted(used, self.model.features_).astype(np.int64)
        model.n_features_in_ = len(used)
        return Detector(
            **{**vars(self), "dictionary": self.dictionary.subset(used), "model": model}
        )

    # -- files ---------------------------------------------------------------------------

    def metadata(self) -> dict:
        """The JSON half of the artifact."""
        return {
            "classes": list(self.classes),
            "n_views": self.n_views,
            "source_views": self.source_views,
            "image_kind": self.image_kind,
            "labels": [
                {"class": self.classes[int(c) - 1], "view": None if v < 0 else int(v)}
                for c, v in zip(self.label_classes, self.label_views, strict=True)
            ],
            "scales": list(self.scales),
            "n_fragments": len(self.dictionary) - self.dictionary.n_probes,
            "n_probes": self.dictionary.n_probes,
            "n_rounds": len(self.model.features_),
            "detection": {
                **vars(self.settings),
                "low_confidence": None
                if self.settings.low_confidence is None
                else list(self.settings.low_confidence),
            },
            "training": self.training,
            "reclassification": None
            if self.cascade is None
            else self.cascade.metadata(self.classes),
            "calibration": None
            if self.calibration is None
            else {"training_detections": self._calibration_examples()},
        }

    def _calibration_examples(self) -> list[dict]:
        """Per label, the (true, false) training detections its calibration was fitted on."""
        return [
            {
                "class": self.classes[int(c) - 1],
                "view": None if v < 0 else int(v),
                "true": int(t),
                "false": int(f),
            }
            for c, v, (t, f) in zip(
                self.label_classes, self.label_views, self.calibration.examples, strict=True
            )
        ]

    def save(self, path) -> str:
        """Write ``MODEL.npz`` + ``MODEL.json`` (:mod:`models.detection.artifact`);
        returns the archive's SHA-256."""
        arrays = {
            **artifact.prefixed(self.dictionary.to_arrays(), "fragments"),
            **artifact.prefixed(self.model.to_arrays(), "jointboost"),
            "label_classes": self.label_classes,
            "label_views": self.label_views,
            "box_sizes": self.box_sizes,
            "scales": np.asarray(self.scales, dtype=np.float64),
            "label_levels": self.label_levels,
            "range_gates": np.zeros((0, 2)) if self.range_gates is None else self.range_gates,
        }
        if self.height_gates is not None:
            arrays["height_gates"] = self.height_gates
        if self.cascade is not None:
            arrays.update(artifact.prefixed(self.cascade.to_arrays(), "reclassify"))
        if self.calibration is not None:
            arrays.update(artifact.prefixed(self.calibration.to_arrays(), "calibration"))
        # The oldest version whose readers understand every member (an older reader
        # would ignore a member it does not know, and detect differently).
        return artifact.write_artifact(path, arrays, self.metadata(), _version_of(arrays))

    @classmethod
    def load(cls, path) -> Detector:
        """The detector saved at ``path`` (SHA-256 checked against ``MODEL.json``)."""
        arrays, meta = artifact.read_artifact(path)
        version, members = meta["format_version"], _version_of(arrays)
        # Some files of version 3 were written without calibration, before save() gave
        # them version 2: what they hold reads the same.
        if version != members and (version, members) != (3, 2):
            raise artifact.ArtifactError(
                f"{Path(path)}: format version {version} but members of version {members} "
                "(a crafted or damaged file)"
            )
        classes = meta.get("classes")
        if not (isinstance(classes, list) and classes and all(isinstance(c, str) for c in classes)):
            raise artifact.ArtifactError(f"{Path(path)}: classes must be a list of names")
        if meta.get("image_kind") not in IMAGE_KINDS:
            raise artifact.ArtifactError(
                f"{Path(path)} detects on {meta.get('image_kind')!r} images; this scandet "
                f"makes {', '.join(IMAGE_KINDS)}"
            )
        try:
            band = meta["detection"]["low_confidence"]
            dictionary = FragmentDictionary.from_arrays(artifact.unprefixed(arrays, "fragments"))
            cascade = None
            if meta.get("reclassification") is not None:
                cascade = Cascade.from_arrays(
                    artifact.unprefixed(arrays, "reclassify"),
                    meta["reclassification"].get("config", {}),
                    dictionary.n_channels,
                )
            calibration = None
            if meta.get("calibration") is not None:
                calibration = ScoreCalibration.from_arrays(
                    artifact.unprefixed(arrays, "calibration")
                )
            detection = {
                # Files written before these existed were neither smoothed nor mirrored.
                "score_sigma": 0.0,
                "mirror_average": False,
                **meta["detection"],
                "low_confidence": None if band is None else tuple(band),
            }
            return cls(
                dictionary=dictionary,
                model=JointBoostClassifier.from_arrays(artifact.unprefixed(arrays, "jointboost")),
                classes=tuple(meta["classes"]),
                label_classes=arrays["label_classes"],
                label_views=arrays["label_views"],
                box_sizes=arrays["box_sizes"],
                scales=tuple(arrays["scales"].tolist()),
                label_levels=arrays["label_levels"],
                range_gates=arrays["range_gates"] if len(arrays["range_gates"]) else None,
                height_gates=arrays.get("height_gates"),
                n_views=meta["n_views"],
                source_views=int(meta["source_views"]),
                image_kind=str(meta["image_kind"]),
                settings=DetectionSettings(**detection),
                training=meta.get("training", {}),
                cascade=cascade,
                calibration=calibration,
            )
        except (KeyError, TypeError) as error:
            raise artifact.ArtifactError(f"{Path(path)}: incomplete detector ({error!r})") from None
        except ValueError as error:
            raise artifact.ArtifactError(f"{Path(path)}: invalid detector: {error}") from None
