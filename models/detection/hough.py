"""Generalized Hough voting detection with a JointBoost fragment model (paper 000,
Section III-C; Torralba, Murphy and Freeman, PAMI 2007).

Every Eq. (6) map of :mod:`models.detection.fragments` is already shifted by its
fragment's offset, so ``map_f[r, c]`` is the vote of fragment ``f`` for an object centred
at ``(r, c)``. Each boosting round (a shared regression stump on one fragment feature)
turns that vote into a score, and their sum is the strong classifier ``F(x, c)`` at
every pixel: the score map. Consistent hypotheses are local maxima of the score map.

Objects were normalised to fit 28 x 56 for training, so the model detects them only at
that normalised scale; other sizes are found by running the single-scale detector on an
image pyramid and mapping the boxes back to full-image pixels with the exact
:class:`~models.scan.resample.PixelTransform` of each pyramid level.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import cv2
import numpy as np

from models.detection.fragments import (
    FRAGMENT,
    FragmentDictionary,
    iter_shifted_votes,
    outside_values,
    shifted_overlap,
    vote_thresholds,
)
from models.detection.jointboost import JointBoostClassifier
from models.evaluation.boxes import nms
from models.scan.resample import PixelTransform, crop_and_scale

#: The pyramid scales of :func:`detect` by default (each level 0.8 of the previous).
DEFAULT_SCALES = (1.0, 0.8, 0.64)


def score_maps(
    image: np.ndarray,
    dictionary: FragmentDictionary,
    model: JointBoostClassifier,
    labels=None,
) -> np.ndarray:
    """``F(x, c)`` at every pixel: float32 ``(C, H, W)``, ``[c - 1]`` scoring class ``c``.

    Only the model's selected fragments are computed, streamed one map at a time with
    :func:`~models.detection.fragments.iter_shifted_votes` (``model.features_`` index the
    dictionary). Round ``r`` (feature ``f``, threshold ``t``, ``a``, ``b``, subset ``S``,
    constants ``k``) adds ``a if map_f > t else b`` to the classes in ``S`` and ``k[c]``
    to the others, as ``model.decision_function`` does on ``features_at`` rows. Written
    as ``constant[c] + sum_r (a_r - b_r) [map_f > t_r]``: one comparison per round, the
    rest folded into a per-class constant; float32 sums (differences ~1e-5 of float64).
    A map is constant where its entry cannot reach (0 for a fragment, a probe's
    :func:`~models.detection.fragments.outside_values`), so the comparison runs only on
    the part it reaches and ``[outside > t_r]`` is folded into the constant for the
    rest. With a delta
    vote mask the comparison is made on the NCC itself, against
    :func:`~models.detection.fragments.vote_thresholds` (exact, saves the exponent); a
    probe's map is compared as it is.
    Maps and thresholds are finite (NaN would compare differently in ``cv2.threshold``).

    labels : optional class indices ``1..C`` to score; the other maps stay 0 and rounds
        that touch none of them are skipped (with their fragments).
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W) or (H, W, C) image, got shape {image.shape}")
    features = np.asarray(model.features_, dtype=np.int64)
    n_classes = int(model.n_classes_)
    if len(features) and (features.min() < 0 or features.max() >= len(dictionary)):
        raise ValueError(
            f"model features {features.min()}..{features.max()} do not index the "
            f"{len(dictionary)}-fragment dictionary"
        )
    subsets = np.asarray(model.subsets_, dtype=bool).reshape(len(features), n_classes)
    ks = np.asarray(model.k_, dtype=np.float64).reshape(len(features), n_classes)
    thresholds = np.asarray(model.thresholds_, dtype=np.float64)
    a_s = np.asarray(model.a_, dtype=np.float64)
    b_s = np.asarray(model.b_, dtype=np.float64)
    wanted = np.ones(n_classes, dtype=bool)
    if labels is not None:
        wanted[:] = False
        wanted[np.asarray(labels, dtype=np.int64).reshape(-1) - 1] = True

    steps = a_s - b_s
    # Beyond its entry's reach round r adds [outside > t_r] * step_r.
    beyond = outside_values(dictionary, features) > thresholds
    constant = np.where(subsets, b_s[:, None] + (beyond * steps)[:, None], ks).sum(axis=0)
    rounds = np.flatnonzero((subsets & wanted[None, :]).any(axis=1))
    selected = np.unique(features[rounds])
    # Steps are summed per sharing pattern (the wanted classes of a round's subset), then
    # each pattern's sum is added to its classes: one addition per round, not one per
    # class it shares with.
    patterns, pattern_of = np.unique(subsets[rounds] & wanted, axis=0, return_inverse=True)
    pattern_of = dict(zip(rounds.tolist(), pattern_of.reshape(-1).tolist(), strict=True))
    sums = np.zeros((len(patterns),) + image.shape[:2], dtype=np.float32)
    raw = dictionary.mask_radius == 0
    probe_round = dictionary.kind[features] != FRAGMENT
    comparisons = np.where(
        probe_round, vote_thresholds(thresholds), vote_thresholds(thresholds, raw)
    )
    for k, source, row_shift, col_shift in iter_shifted_votes(image, dictionary, selected, raw):
        overlap = shifted_overlap(image.shape[:2], source.shape, row_shift, col_shift)
        if overlap is None:
            continue
        target, reached = overlap[0], source[overlap[1]]
        for r in rounds[features[rounds] == selected[k]]:
            # Inside the reach add step [map > t], or where the constant holds the step
            # already -step [map <= t]; cv2.threshold compares in float32 with
            # vote_thresholds' w.
            w = comparisons[r]
            if beyond[r]:
                step = cv2.threshold(reached, w, -steps[r], cv2.THRESH_BINARY_INV)[1]
            else:
                step = cv2.threshold(reached, w, steps[r], cv2.THRESH_BINARY)[1]
            total = sums[pattern_of[r]][target]
            cv2.add(total, step, dst=total)  # in place on the view; faster than numpy's +=
    scores = np.zeros((n_classes,) + image.shape[:2], dtype=np.float32)
    for c in np.flatnonzero(wanted):
        scores[c] = np.float32(constant[c])
        for p in np.flatnonzero(patterns[:, c]):
            scores[c] += sums[p]
    return scores


@dataclass(eq=False)
class Detection:
    """One detected object.

    label : class index ``1..C``
    score : ``F(x, label)`` at the peak
    box : ``[x0, y0, x1, y1]`` float64, pixel edges of the full (input) image
    scale : the pyramid scale it was found at (input pixels times ``scale``)
    low_confidence : the score lies in :func:`detect`'s ``low_confidence`` band (to be
        passed to the reclassifier)
    stage : ``"vote"``, or ``"reclassified"`` once a reclassifier has accepted it,
        ``"rejected"`` once it has rejected it and the box is kept
        (:mod:`models.reclassify.cascade`)
    vote_score : ``F(x, label)`` once ``score`` has been replaced by a calibrated
        log-odds (:mod:`models.detection.calibration`); None while ``score`` is it
    """

    label: int
    score: float
    box: np.ndarray = field(repr=False)
    scale: float
    low_confidence: bool = False
    stage: str = "vote"
    vote_score: float | None = None

    def __repr__(self) -> str:
        box = ", ".join(f"{v:.1f}" for v in self.box)
        return (
            f"Detection(label={self.label}, score={self.score:.3f}, box=[{box}], "
            f"scale={self.scale:g}, low_confidence={self.low_confidence}, stage={self.stage})"
        )


def smoothed(score_map: np.ndarray, sigma: float) -> np.ndarray:
    """``score_map`` convolved with a Gaussian of standard deviation ``sigma`` px (borders
    replicated); unchanged for ``sigma`` 0.

    Hough voting reads the density of consistent votes, and a Gaussian window is the
    usual estimate of it (Leibe et al.'s implicit shape model finds its maxima by mean
    shift with such a kernel): a peak then stands for a neighbourhood of high ``F(x, c)``
    rather than for one pixel, where single noisy stumps make spikes off the object's
    centre. The smoothed value at a peak is a weighted mean of ``F``, so it is lower than
    the unsmoothed maximum: thresholds are on the smoothed score.
    """
    if sigma == 0:
        return score_map
    return cv2.GaussianBlur(score_map, (0, 0), float(sigma), borderType=cv2.BORDER_REPLICATE)


def mirror_averaged(
    image: np.ndarray,
    dictionary: FragmentDictionary,
    model: JointBoostClassifier,
    labels=None,
) -> np.ndarray:
    """float32 ``(C, H, W)``: the mean of :func:`score_maps` of ``image`` and of its
    horizontal mirror, mirrored back, so ``F(x, c)`` asks every fragment and probe
    both for the object and for its mirror image. A scene's mirror is as likely a scene
    (a chair seen from its left as from its right), so the second map is a second,
    differently wrong opinion on the same image: test-time augmentation, a two-member
    ensemble of the model and its mirror at twice the correlations. The result is
    mirror-symmetric: the map of the mirrored image is this map mirrored. Only for
    labels without views (a view's mirror is another view)."""
    maps = score_maps(image, dictionary, model, labels)
    mirrored = score_maps(np.ascontiguousarray(image[:, ::-1]), dictionary, model, labels)
    maps += mirrored[:, :, ::-1]
    maps *= np.float32(0.5)
    return maps


def check_score_sigma(sigma) -> None:
    """Raise ``ValueError`` unless ``sigma`` is a finite number >= 0."""
    if isinstance(sigma, bool) or not isinstance(sigma, numbers.Real) or not 0 <= sigma < np.inf:
        raise ValueError(f"score_sigma must be a finite number >= 0 (px), got {sigma!r}")


def local_maxima(score_map: np.ndarray, min_distance: int, threshold: float) -> np.ndarray:
    """``(n, 2)`` (row, col) of the pixels equal to the maximum of their
    ``(2 * min_distance + 1)`` square neighbourhood (grey dilation) and ``> threshold``.

    A plateau gives all its pixels; the NMS of :func:`detect` merges them.
    """
    score_map = np.ascontiguousarray(score_map, dtype=np.float32)
    side = 2 * int(min_distance) + 1
    kernel = np.ones((side, side), dtype=np.uint8)
    dilated = cv2.dilate(score_map, kernel, borderType=cv2.BORDER_REPLICATE)
    peaks = (score_map == dilated) & (score_map > threshold)
    return np.argwhere(peaks)


def boxes_at(peaks: np.ndarray, height, width) -> np.ndarray:
    """Boxes ``(n, 4)`` of ``height`` x ``width`` (scalars, or one per peak) centred on
    the centres of the pixels ``peaks`` ((row, col));
    :func:`~models.detection.fragments.centre_pixel` of each box is its peak."""
    peaks = np.asarray(peaks, dtype=np.float64).reshape(-1, 2)
    cy, cx = peaks[:, 0] + 0.5, peaks[:, 1] + 0.5
    h = np.asarray(height, dtype=np.float64) / 2.0
    w = np.asarray(width, dtype=np.float64) / 2.0
    return np.stack([cx - w, cy - h, cx + w, cy + h], axis=1)


def pyramid_level(image: np.ndarray, scale: float) -> tuple[np.ndarray, PixelTransform]:
    """The image resized by ``scale`` (sizes rounded to whole pixels, at least 1; area
    interpolation when shrinking) and the exact transform from input to level pixels."""
    n_rows, n_cols = image.shape[:2]
    height = max(1, round(n_rows * float(scale)))
    width = max(1, round(n_cols * float(scale)))
    return crop_and_scale(np.ascontiguousarray(image, dtype=np.float32), None, height, width)


@dataclass(eq=False)
class LevelCandidates:
    """The peaks of one pyramid level before NMS.

    scale : the level's scale
    peaks : int64 ``(n, 2)`` (row, col) in the level image
    labels : int64 ``(n,)`` class ``1..C`` of each peak
    scores : float64 ``(n,)`` ``F(x, label)`` at the peak
    boxes : float64 ``(n, 4)`` the class's box around the peak, in input-image pixels
    level : the level image (float32) the peaks index
    """

    scale: float
    peaks: np.ndarray
    labels: np.ndarray
    scores: np.ndarray
    boxes: np.ndarray
    level: np.ndarray = field(repr=False)

    def subset(self, mask: np.ndarray) -> LevelCandidates:
        """The candidates where ``mask``."""
        return LevelCandidates(
            self.scale,
            self.peaks[mask],
            self.labels[mask],
            self.scores[mask],
            self.boxes[mask],
            self.level,
        )


def level_candidates(
    image: np.ndarray,
    scale: float,
    dictionary: FragmentDictionary,
    model: JointBoostClassifier,
    box_sizes: np.ndarray,
    min_distance: int,
    threshold: float,
    labels=None,
    score_sigma: float = 0.0,
    mirror_average: bool = False,
) -> LevelCandidates:
    """:func:`score_maps` (or with ``mirror_average`` :func:`mirror_averaged`) of the
    image resized by ``scale``, each class's map :func:`smoothed` by ``score_sigma``,
    then per class the :func:`local_maxima` above ``threshold`` and a ``box_sizes[c -
    1]`` box on each, mapped back to input pixels; ``labels`` (default all) restricts
    the classes."""
    if not float(scale) > 0:
        raise ValueError(f"pyramid scales must be positive, got {scale}")
    level, transform = pyramid_level(image, float(scale))
    n_classes = int(model.n_classes_)
    wanted = np.arange(1, n_classes + 1) if labels is None else np.asarray(labels).reshape(-1)
    maps = (mirror_averaged if mirror_average else score_maps)(level, dictionary, model, wanted)
    peaks, labels, scores, boxes = [], [], [], []
    for c in wanted - 1:
        maps[c] = smoothed(maps[c], score_sigma)
        found = local_maxima(maps[c], min_distance, threshold)
        peaks.append(found)
        labels.append(np.full(len(found), c + 1, dtype=np.int64))
        scores.append(maps[c][found[:, 0], found[:, 1]].astype(np.float64))
        boxes.append(transform.to_source(boxes_at(found, box_sizes[c, 0], box_sizes[c, 1])))
    return LevelCandidates(
        float(scale),
        np.concatenate(peaks).reshape(-1, 2).astype(np.int64),
        np.concatenate(labels),
        np.concatenate(scores),
        np.concatenate(boxes).reshape(-1, 4),
        level,
    )


def detect(
    image: np.ndarray,
    dictionary: FragmentDictionary,
    model: JointBoostClassifier,
    box_sizes,
    scales=DEFAULT_SCALES,
    threshold: float = 0.0,
    nms_iou: float = 0.5,
    min_distance: int = 3,
    low_confidence: tuple[float, float] | None = None,
    groups=None,
    active=None,
    keep=None,
    max_detections: int | None = None,
    score_sigma: float = 0.0,
    mirror_average: bool = False,
) -> list[Detection]:
    """Multiscale generalized Hough detection.

    image : float image ``(H, W)``, or ``(H, W, C)`` for a multi-channel dictionary
        (holes filled), in the pixels the boxes are reported in
    box_sizes : ``(C, 2)`` (height, width) of each class's box at the *normalised* scale
        (where objects fit 28 x 56, e.g. the mean training box after scaling); row
        ``c - 1`` for class ``c``
    scales : pyramid scales; level ``s`` is the image resized by ``s``, so an object
        ``1 / s`` times its normalised size is found at level ``s``
    threshold : a peak must score ``> threshold``
    nms_iou : greedy NMS over all levels (:func:`models.evaluation.boxes.nms`), per
        label or, with ``groups``, per group
    groups : int ``(C,)`` group of each label (e.g. the class of each (class, view)
        label of a multiview model): the labels of a group compete in one NMS, so of
        overlapping detections only the best label survives; None = one group per label
    active : bool ``(C, len(scales))``: label ``c`` is looked for at level ``s`` only
        where ``active[c - 1, s]`` (objects of a class occur at a range of sizes; the
        other levels cost time and give only false peaks); None = everywhere
    keep : optional ``keep(candidates: LevelCandidates) -> bool (n,)``: which peaks of a
        level survive before NMS (e.g. a range gate on the box sizes)
    min_distance : peaks are maxima of a ``(2 * min_distance + 1)`` square
    low_confidence : ``(low, high)``: detections with ``low <= score < high`` get
        ``low_confidence=True``; None flags nothing
    max_detections : at most this many detections, the best (None: all); it bounds the
        NMS's work at a low ``threshold``, where a scan has tens of thousands of peaks
    score_sigma : each level's score maps are :func:`smoothed` by a Gaussian of this
        standard deviation (level px, i.e. at the normalised scale) before the peaks are
        taken; peaks are scored by the smoothed map. 0: the maps as they are
    mirror_average : score each level by :func:`mirror_averaged` (the mean of the maps
        of the level and of its mirror; twice the work), for labels without views

    At each level :func:`level_candidates`: the score maps (smoothed), per class the local maxima
    and a box of ``box_sizes[c]`` on each, mapped back with ``PixelTransform.to_source``.
    Returns the kept detections by decreasing score.
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W) or (H, W, C) image, got shape {image.shape}")
    n_classes = int(model.n_classes_)
    sizes = np.asarray(box_sizes, dtype=np.float64)
    if sizes.shape != (n_classes, 2) or np.any(sizes <= 0):
        raise ValueError(
            f"box_sizes must be ({n_classes}, 2) positive (height, width), got {sizes.shape}"
        )
    if min_distance < 0:
        raise ValueError(f"min_distance must be >= 0, got {min_distance}")
    check_score_sigma(score_sigma)
    if max_detections is not None and max_detections < 1:
        raise ValueError(f"max_detections must be >= 1 or None, got {max_detections}")
    if low_confidence is not None:
        low, high = (float(v) for v in low_confidence)
        if low > high:
            raise ValueError(f"low_confidence band must be (low, high), got {low_confidence}")

    scales = tuple(scales)
    active = np.ones((n_classes, len(scales)), dtype=bool) if active is None else active
    active = np.asarray(active, dtype=bool)
    if active.shape != (n_classes, len(scales)):
        raise ValueError(f"active must be ({n_classes}, {len(scales)}), got {active.shape}")
    found = [
        level_candidates(
            image,
            float(scale),
            dictionary,
            model,
            sizes,
            min_distance,
            threshold,
            np.flatnonzero(active[:, i]) + 1,
            score_sigma,
            bool(mirror_average),
        )
        for i, scale in enumerate(scales)
        if active[:, i].any()
    ]
    if keep is not None:
        found = [c.subset(np.asarray(keep(c), dtype=bool)) for c in found]
    found = [c for c in found if len(c.scores)]
    if not found:
        return []
    all_boxes = np.concatenate([c.boxes for c in found])
    all_scores = np.concatenate([c.scores for c in found])
    all_labels = np.concatenate([c.labels for c in found])
    all_scales = np.concatenate([np.full(len(c.scores), c.scale) for c in found])

    group_of = np.arange(1, n_classes + 1) if groups is None else np.asarray(groups).reshape(-1)
    if len(group_of) != n_classes:
        raise ValueError(f"groups must give one group per label ({n_classes}), got {len(group_of)}")
    all_groups = group_of[all_labels - 1]
    detections: list[Detection] = []
    for group in np.unique(all_groups):
        members = np.flatnonzero(all_groups == group)
        # A group's best max_detections hold the best max_detections of all groups.
        kept = nms(all_boxes[members], all_scores[members], nms_iou, max_detections)
        for i in members[kept]:
            score = float(all_scores[i])
            flagged = low_confidence is not None and low <= score < high
            detections.append(
                Detection(
                    int(all_labels[i]), score, all_boxes[i].copy(), float(all_scales[i]), flagged
                )
            )
    detections.sort(key=lambda d: -d.score)
    return detections[:max_detections]
