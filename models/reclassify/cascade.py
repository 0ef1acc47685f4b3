"""The second stage of paper 000's voting-then-reclassification cascade (Section IV).

The voting detector runs with a low threshold so that it misses little; the boxes it is
unsure of are re-judged by a binary classifier of their class, trained with
RUS-SMOTEboost on HOG-LBP features of a normalised window at the class's average aspect
ratio (32 x 32 for chair, 28 x 56 for sofa). Only false positives are removed: a box the
reclassifier accepts keeps its voting score (so the ranking among kept boxes, and the
PR curve's shape, stay the voting stage's) and is marked ``stage="reclassified"``.
With ``keep_rejected`` the boxes it rejects stay too, marked ``stage="rejected"``, and
:func:`rank_rejected_last` moves their scores below every kept box: the second stage
then re-ranks instead of filtering (docs/RECLASSIFICATION.md, "Rejected boxes").

The band. A box of class ``c`` with voting score ``s`` is

* kept as it is (``stage="vote"``) when ``s >= precise_above[c]``: the score above which
  the voting stage was already precise on the training scans (:func:`precise_score`);
* passed to the reclassifier otherwise (it is above the detector's threshold, else it
  would not exist), and dropped when the reclassifier rejects it.

Training examples for a class (:func:`class_windows`): one positive per training object
(its annotated box) and ``n_background`` background windows per training scan (random
boxes of the class's sizes overlapping no object of the class, the paper's Table V), plus
what the reclassifier will actually see: the voting stage's own in-band detections on
the training scans, true positives as positives and false positives clear of every
object of the class (IoU < :data:`NEGATIVE_MAX_IOU`) as negatives.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from models.detection.hough import Detection
from models.detection.images import image_channels
from models.evaluation.boxes import iou_matrix
from models.evaluation.detection_metrics import FP, IGNORED, TP, match_detections
from models.progress import Progress, tracked
from models.reclassify.boosting import RUSSMOTEBoostClassifier
from models.reclassify.features import (
    FEATURE_SETS,
    feature_size,
    window_features,
    window_stack,
)

#: ``fit_cascade`` defaults: the paper's Section IV-B (300 rounds, RUS 80 %, logistic
#: regression), Table V's 20 background windows per image, and the band's precision.
CASCADE_DEFAULTS = {
    "n_rounds": 300,
    "majority_share": 0.8,
    "base": "logistic",
    "n_background": 20,
    "precision": 0.9,
    "detector_examples": True,
    "features": "hog_lbp_means",
}

#: The smallest window side: one 3 x 3 block of 8-pixel HOG cells.
MIN_WINDOW = 24

#: Background windows may overlap an object of their class by at most this IoU.
BACKGROUND_MAX_IOU = 0.2


def window_shape(boxes) -> tuple[int, int]:
    """The normalised window ``(rows, cols)`` for boxes ``(n, 4)`` of one class, at their
    median aspect ratio (clipped to [0.25, 4]): 32 rows (28 when the boxes are at least
    1.5 times wider than tall, as the paper's 28 x 56 sofa window), columns rounded to
    whole 8-pixel HOG cells
    and at least as many as rows (the paper's 32 x 32 chair window; a narrower window
    did worse on chairs: AUC 0.82 at 32 x 24 against 0.84)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if not len(boxes):
        raise ValueError("a window shape needs at least one box")
    width = boxes[:, 2] - boxes[:, 0]
    height = boxes[:, 3] - boxes[:, 1]
    # The median, clipped: one sliver of an annotation must not make a 28 x 1000 window.
    aspect = float(np.clip(np.median(width / np.maximum(height, 1e-9)), 0.25, 4.0))
    rows = 28 if aspect >= 1.5 else 32
    cols = max(rows, 8 * int(round(rows * aspect / 8)))
    return rows, cols


def background_boxes(
    image_shape: tuple[int, int], object_boxes, sizes, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` random boxes ``(n, 4)`` inside an image of ``image_shape`` (rows, cols), each
    of a (height, width) drawn from ``sizes`` ``(k, 2)``, overlapping none of
    ``object_boxes`` by more than :data:`BACKGROUND_MAX_IOU`. Fewer when the image has
    no room (up to ``20 n`` draws are tried)."""
    rows, cols = image_shape
    sizes = np.asarray(sizes, dtype=np.float64).reshape(-1, 2)
    sizes = sizes[(sizes[:, 0] < rows) & (sizes[:, 1] < cols)]
    object_boxes = np.asarray(object_boxes, dtype=np.float64).reshape(-1, 4)
    if n <= 0 or not len(sizes):
        return np.zeros((0, 4))
    draws = 20 * n
    height, width = sizes[rng.integers(0, len(sizes), draws)].T
    y0 = rng.random(draws) * (rows - height)
    x0 = rng.random(draws) * (cols - width)
    candidates = np.stack([x0, y0, x0 + width, y0 + height], axis=1)
    if len(object_boxes):
        overlap = iou_matrix(candidates, object_boxes).max(axis=1)
        candidates = candidates[overlap <= BACKGROUND_MAX_IOU]
    return candidates[:n]


def precise_score(scores, is_true, precision: float) -> float:
    """The lowest score ``s`` such that, over the training detections ``scores`` (with
    ``is_true`` the true positives), every threshold at or above ``s`` has precision at
    least ``precision``: above it the voting stage needs no second opinion. ``inf`` when
    even the best-scored detection is a false positive or there is none."""
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    is_true = np.asarray(is_true, dtype=bool).reshape(-1)
    order = np.argsort(-scores, kind="stable")
    hits = np.cumsum(is_true[order])
    prefix_precision = hits / np.arange(1, len(order) + 1)
    # Thresholds sit between distinct scores: judge each prefix at its last tie.
    last_of_tie = np.r_[scores[order][1:] != scores[order][:-1], True]
    ok = (prefix_precision >= precision) | ~last_of_tie
    failing = np.flatnonzero(~ok)
    end = failing[0] if len(failing) else len(order)
    ends = np.flatnonzero(last_of_tie[:end])
    return float(scores[order][ends[-1]]) if len(ends) else float("inf")


@dataclass(eq=False)
class Reclassifier:
    """One class's second stage.

    window : ``(rows, cols)`` normalised window of the features
    model : RUS-SMOTEboost on those features, label 1 = the class, 0 = not
    precise_above : voting score at and above which boxes skip the reclassifier
    features : the feature set (``models.reclassify.features.window_features``)
    n_channels : channels of the detector's image; the features of each are
        concatenated (a ``bearing_angle+depth`` detector's describe BA and depth)
    """

    window: tuple[int, int]
    model: RUSSMOTEBoostClassifier
    precise_above: float
    features: str = CASCADE_DEFAULTS["features"]
    n_channels: int = 1

    def describe(self, image: np.ndarray, boxes) -> np.ndarray:
        """The features ``(n, d)`` of ``boxes`` ``(n, 4)`` (pixel edges) in ``image``
        (the detector's float32 image: ``(rows, cols)`` BA radians or depth metres, or
        ``(rows, cols, C)`` of :attr:`n_channels` channels, BA and depth)."""
        if image_channels(image) != self.n_channels:
            raise ValueError(
                f"the reclassifier describes {self.n_channels}-channel images; got an image "
                f"of shape {np.shape(image)}"
            )
        return window_features(window_stack(image, boxes, self.window), self.features)

    def accepts(self, image: np.ndarray, boxes) -> np.ndarray:
        """bool ``(n,)``: the reclassifier takes each box for an object of its class."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if not len(boxes):
            return np.zeros(0, dtype=bool)
        return self.model.predict(self.describe(image, boxes)) == 1


@dataclass(eq=False)
class Cascade:
    """Reclassifiers per class index ``1..C`` (classes without one pass unchanged)."""

    reclassifiers: dict[int, Reclassifier] = field(default_factory=dict)
    config: dict = field(default_factory=dict)

    def apply(
        self,
        image: np.ndarray,
        detections: Sequence[Detection],
        label_classes,
        keep_rejected: bool = False,
    ) -> list[Detection]:
        """The voting stage's ``detections`` on ``image`` (the float32 image the detector
        saw, :meth:`Reclassifier.describe`; model labels, ``label_classes[label - 1]`` is
        the class)
        after reclassification. For a class with a reclassifier, boxes at or above its
        ``precise_above`` stay (``stage="vote"``, ``low_confidence=False``) and the others
        only when the reclassifier accepts them (``stage="reclassified"``,
        ``low_confidence=True``) or, with ``keep_rejected``, as ``stage="rejected"``
        (scores unchanged: :func:`rank_rejected_last` moves them). Boxes of other
        classes are returned unchanged. Order is preserved."""
        label_classes = np.asarray(label_classes, dtype=np.int64)
        classes = np.array([label_classes[d.label - 1] for d in detections], dtype=np.int64)
        covered = np.isin(classes, list(self.reclassifiers))
        verdict = np.ones(len(detections), dtype=bool)
        in_band = np.zeros(len(detections), dtype=bool)
        for c, reclassifier in self.reclassifiers.items():
            mine = np.flatnonzero(classes == c)
            band = mine[[detections[i].score < reclassifier.precise_above for i in mine]]
            if len(band):
                boxes = np.stack([detections[i].box for i in band])
                verdict[band] = reclassifier.accepts(image, boxes)
                in_band[band] = True
        out = []
        for d, keep, judged, flagged in zip(detections, verdict, covered, in_band, strict=True):
            if not judged:
                out.append(d)
            elif keep:
                stage = "reclassified" if flagged else "vote"
                out.append(replace(d, low_confidence=bool(flagged), stage=stage))
            elif keep_rejected:
                out.append(replace(d, low_confidence=True, stage="rejected"))
        return out

    # -- files ---------------------------------------------------------------------------

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat arrays (``CLASS/...`` keys, class index ``1..C``) for an .npz."""
        arrays = {}
        for c, reclassifier in sorted(self.reclassifiers.items()):
            arrays[f"{c}/window"] = np.asarray(reclassifier.window, dtype=np.int64)
            arrays[f"{c}/precise_above"] = np.asarray(reclassifier.precise_above)
            arrays[f"{c}/features"] = np.asarray(reclassifier.features)
            for key, value in reclassifier.model.to_arrays().items():
                arrays[f"{c}/model/{key}"] = value
        return arrays

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, np.ndarray], config: dict | None = None, n_channels: int = 1
    ) -> Cascade:
        """Inverse of :meth:`to_arrays`, for a detector whose images have ``n_channels``
        channels (not stored: the detector's). Raises ``ValueError`` naming the class whose
        arrays are missing or inconsistent (window, feature set, feature length)."""
        heads = {key.split("/", 1)[0] for key in arrays}
        if not all(head.isdigit() for head in heads):
            raise ValueError(f"reclassifier keys must start with a class index, got {heads}")
        reclassifiers = {}
        for c in sorted(int(head) for head in heads):
            prefix = f"{c}/model/"
            model = {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}
            try:
                window = tuple(int(v) for v in np.asarray(arrays[f"{c}/window"]).reshape(-1))
                features = str(arrays[f"{c}/features"])
                precise_above = float(arrays[f"{c}/precise_above"])
            except KeyError as error:
                raise ValueError(f"reclassifier {c}: missing {error}") from None
            if len(window) != 2 or min(window) < MIN_WINDOW:
                raise ValueError(
                    f"reclassifier {c}: window must be (rows, cols) of at least "
                    f"{MIN_WINDOW} px, got {window}"
                )
            if features not in FEATURE_SETS:
                raise ValueError(f"reclassifier {c}: unknown feature set {features!r}")
            try:
                fitted = RUSSMOTEBoostClassifier.from_arrays(model)
            except ValueError as error:
                raise ValueError(f"reclassifier {c}: {error}") from None
            expected = feature_size(window, features, n_channels)
            if fitted.n_features_in_ != expected:
                raise ValueError(
                    f"reclassifier {c}: its model takes {fitted.n_features_in_} features, "
                    f"{features} of a {window[0]} x {window[1]} window of {n_channels} "
                    f"channel(s) has {expected}"
                )
            reclassifiers[c] = Reclassifier(window, fitted, precise_above, features, n_channels)
        return cls(reclassifiers, dict(config or {}))

    def metadata(self, classes: Sequence[str]) -> dict:
        """The JSON description: per class name its window, band and rounds."""
        return {
            "config": self.config,
            "classes": {
                classes[c - 1]: {
                    "window": list(r.window),
                    "features": r.features,
                    "precise_above": None if not np.isfinite(r.precise_above) else r.precise_above,
                    "n_rounds": int(r.model.n_rounds_),
                }
                for c, r in sorted(self.reclassifiers.items())
            },
        }


def rank_rejected_last(
    detections: Sequence[Detection], floor: float, ceiling: float
) -> list[Detection]:
    """``detections`` best first, the ``stage="rejected"`` ones below all others.
    ``floor`` and ``ceiling`` bound every detection's score (the peak threshold and the
    highest score the detector can give, or their calibrated log-odds); a rejected box's
    score drops by ``ceiling - floor + 1``, so it lies at or below ``floor - 1``, under
    every kept box, and the rejected boxes keep their order and spacing. The voting score
    moves to ``vote_score``. A ranking pooled over scans (average precision) then puts
    every box the reclassifier accepts before every box it rejects, and a threshold at
    ``floor`` gives the filtered list."""
    if not (np.isfinite(floor) and np.isfinite(ceiling)):
        raise ValueError(
            f"ranking rejected boxes last needs a finite floor and ceiling, got "
            f"{floor} and {ceiling}"
        )
    drop = max(ceiling - floor, 0.0) + 1.0
    out = []
    for d in detections:
        if d.stage == "rejected":
            vote = d.score if d.vote_score is None else d.vote_score
            d = replace(d, score=d.score - drop, vote_score=vote)
        out.append(d)
    out.sort(key=lambda d: -d.score)
    return out


# -- training ----------------------------------------------------------------------------


def class_windows(
    images: Sequence,
    class_index: int,
    window: tuple[int, int],
    n_background: int,
    rng: np.random.Generator,
    extra: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The normalised windows of one class's examples, float32 ``(n, rows, cols)`` (``(n,
    rows, cols, C)`` from ``(H, W, C)`` images), and
    their labels ``(n,)`` (1 = the class), from labelled images (objects with ``.image``,
    ``.boxes``, ``.labels`` and ``.difficult``; see
    ``models.detection.training``): positives = the class's annotated boxes not flagged
    difficult, negatives = ``n_background`` background boxes per image
    (:func:`background_boxes`, sizes of the positives, clear of every box of the class).
    ``extra`` gives per image more ``(boxes (k, 4), y (k,))`` (e.g. the voting stage's
    detections)."""
    of_class = [item.labels == class_index for item in images]
    mine = [item.boxes[c & ~item.difficult] for item, c in zip(images, of_class, strict=True)]
    # (height, width) of the class's boxes, for the background windows.
    sizes = np.concatenate([np.zeros((0, 2))] + [b[:, [3, 2]] - b[:, [1, 0]] for b in mine])
    windows, y = [], []
    for index, (item, positives) in enumerate(zip(images, mine, strict=True)):
        avoid = item.boxes[of_class[index]]
        negatives = background_boxes(item.image.shape[:2], avoid, sizes, n_background, rng)
        boxes = [positives, negatives]
        labels = [np.ones(len(positives)), np.zeros(len(negatives))]
        if extra is not None:
            boxes.append(np.asarray(extra[index][0], dtype=np.float64).reshape(-1, 4))
            labels.append(np.asarray(extra[index][1], dtype=np.float64).reshape(-1))
        boxes = np.concatenate(boxes)
        if len(boxes):
            windows.append(window_stack(item.image, boxes, window))
            y.append(np.concatenate(labels))
    if not windows:
        raise ValueError(f"no examples of class {class_index}")
    return np.concatenate(windows), np.concatenate(y).astype(np.int64)


def fit_cascade(
    detector,
    images: Sequence,
    classes: Sequence[int] | None = None,
    n_rounds: int = CASCADE_DEFAULTS["n_rounds"],
    majority_share: float = CASCADE_DEFAULTS["majority_share"],
    base: str = CASCADE_DEFAULTS["base"],
    n_background: int = CASCADE_DEFAULTS["n_background"],
    precision: float = CASCADE_DEFAULTS["precision"],
    detector_examples: bool = CASCADE_DEFAULTS["detector_examples"],
    features: str = CASCADE_DEFAULTS["features"],
    rng: np.random.Generator | int | None = None,
    voted: Sequence | None = None,
    progress: Progress | None = None,
) -> Cascade:
    """Train the reclassifiers of ``detector`` (a ``models.detection.detector.Detector``,
    its cascade and score calibration ignored) on its training ``images``
    (``LabelledImage`` with depth).

    1. The voting stage runs on every training image; its detections of each class are
       matched to the annotations (the paper's rule, IoU > 0.5).
    2. ``precise_above`` per class: :func:`precise_score` at ``precision``.
    3. Examples: :func:`class_windows`, plus (``detector_examples``) the in-band
       detections as positives (true) or negatives (false).
    4. RUS-SMOTEboost (``n_rounds``, ``majority_share``, ``base``) per class on
       ``features`` (default: HOG-LBP and the cells' mean BA, our addition; of each
       channel of a two-channel detector's image).

    ``classes``: class indices ``1..C`` to train (default all with training objects).
    ``voted``: the voting stage's detections on each image when already computed
    (``detector.voting_detections(images)``). ``progress``
    (:data:`models.progress.Progress`) hears of each class.
    """
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    n_classes = len(detector.classes)
    classes = list(range(1, n_classes + 1)) if classes is None else [int(c) for c in classes]
    if voted is None:
        voted = detector.voting_detections(images)
    if len(voted) != len(images):
        raise ValueError(f"{len(voted)} voting results for {len(images)} images")
    per_image = []
    for detections in voted:  # one scan's detections, model labels
        labels = np.array([detector.label_classes[d.label - 1] for d in detections], dtype=int)
        per_image.append((detections, labels))
    config = {
        "n_rounds": n_rounds,
        "majority_share": majority_share,
        "base": base,
        "n_background": n_background,
        "precision": precision,
        "detector_examples": detector_examples,
        "features": features,
        "chance_rounds": RUSSMOTEBoostClassifier().chance_rounds,
        "images": len(images),
    }
    reclassifiers, examples, skipped = {}, {}, {}
    for c in tracked(classes, progress, "reclassifiers"):
        truths = [item.boxes[item.labels == c] for item in images]
        difficult = [item.difficult[item.labels == c] for item in images]
        positives = np.concatenate(
            [np.zeros((0, 4))] + [t[~d] for t, d in zip(truths, difficult, strict=True)]
        )
        if not len(positives):
            continue
        name = detector.classes[c - 1]
        judged = [
            _judged_detections(detections, labels == c, truth, hard)
            for (detections, labels), truth, hard in zip(per_image, truths, difficult, strict=True)
        ]
        # The band from the paper's matching rule; detections on ignored truths do not count.
        counted = np.concatenate([v.status != IGNORED for v in judged])
        threshold = precise_score(
            np.concatenate([v.scores for v in judged])[counted],
            np.concatenate([v.status == TP for v in judged])[counted],
            precision,
        )
        extra = None
        if detector_examples:
            extra = [v.examples(threshold) for v in judged]
        window = window_shape(positives)
        windows, y = class_windows(images, c, window, n_background, rng, extra)
        X = window_features(windows, features)
        examples[name] = {"positives": int(np.sum(y == 1)), "negatives": int(np.sum(y == 0))}
        if len(np.unique(y)) < 2:
            skipped[name] = "only one kind of example"
            continue
        model = RUSSMOTEBoostClassifier(
            n_rounds=n_rounds,
            majority_share=majority_share,
            base=base,
            random_state=int(rng.integers(2**31)),
        ).fit(X, y)
        if model.n_rounds_ == 0:  # it would reject every box of the class
            skipped[name] = "no boosting round better than chance"
            continue
        reclassifiers[c] = Reclassifier(
            window, model, threshold, features, detector.dictionary.n_channels
        )
    config["examples"] = examples
    config["skipped"] = skipped
    return Cascade(reclassifiers, config)


#: A false voting box becomes a negative example only when it overlaps no object of its
#: class by more than this IoU (boxes between this and the match IoU are ambiguous).
NEGATIVE_MAX_IOU = 0.3


@dataclass(frozen=True)
class _JudgedDetections:
    """One training scan's voting boxes ``(n, 4)`` of a class, their scores, their status
    by the paper's rule (TP / FP / IGNORED) and best IoU with a truth of the class."""

    boxes: np.ndarray
    scores: np.ndarray
    status: np.ndarray
    best_iou: np.ndarray

    def examples(self, threshold: float) -> tuple[np.ndarray, np.ndarray]:
        """In-band boxes (score < ``threshold``) as examples: true positives labelled 1,
        false ones clear of every object of the class labelled 0, the rest left out."""
        in_band = self.scores < threshold
        positive = in_band & (self.status == TP)
        negative = in_band & (self.status == FP) & (self.best_iou < NEGATIVE_MAX_IOU)
        keep = positive | negative
        return self.boxes[keep], positive[keep].astype(np.float64)


def _judged_detections(
    detections, mine: np.ndarray, truth: np.ndarray, difficult: np.ndarray | None = None
) -> _JudgedDetections:
    chosen = [d for d, is_mine in zip(detections, mine, strict=True) if is_mine]
    boxes = np.array([d.box for d in chosen], dtype=np.float64).reshape(-1, 4)
    scores = np.array([d.score for d in chosen], dtype=np.float64)
    status = match_detections(boxes, scores, truth, difficult).status
    best = np.zeros(len(boxes))
    if len(boxes) and len(truth):
        best = iou_matrix(boxes, truth).max(axis=1)
    return _JudgedDetections(boxes, scores, status, best)
