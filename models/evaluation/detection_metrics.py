"""Detection evaluation of paper 000, Section III: matching, PR curves, AP, reports.

Matching rule (one image, one class), :func:`match_detections`
------------------------------------------------------------------
* A ground truth is **ignored** when it is marked ``difficult`` or when it is smaller
  than ``min_size`` x ``min_size`` pixels, i.e. its width < ``min_size`` *or* its
  height < ``min_size``. Ignored truths do not count in the recall denominator.
* Detections are visited by decreasing score (ties keep input order). For each one:

  1. among the **non-ignored truths not yet matched** with IoU > ``iou_threshold``
     (strictly greater: "overlaps by more than 50 %"), take the one with the highest
     IoU (ties: lowest truth index): the detection is a **TP** and that truth is now
     matched -- each truth is matched at most once;
  2. otherwise, if the detection has IoU > ``iou_threshold`` with any **ignored** truth,
     it is **ignored** (neither TP nor FP). Ignored truths are ignore regions: they
     may absorb any number of detections;
  3. otherwise, if the detection itself is smaller than ``min_size`` x ``min_size``
     (width or height < ``min_size``), it is **ignored** ("too small, not penalised");
  4. otherwise it is a **FP**. In particular a second detection on an already matched
     truth is a FP (duplicate), unless rule 3 applies.

Precision/recall (:func:`precision_recall`) pools the non-ignored detections of all
images, sorts them by decreasing score and emits one point per *distinct* score (tied
detections enter together, so the curve does not depend on their order).

Per-view evaluation (:func:`evaluate_detections`): for view ``v`` the matching above is
re-run per image with only the detections *predicted* as view ``v`` against only the
truths *annotated* as view ``v``; ignored truths (small/difficult) of every view stay as
ignore regions. A detection therefore counts as a TP for view ``v`` iff its predicted
view is ``v`` and it matches a view-``v`` truth; a detection predicted ``v`` lying on a
truth of another view is a FP for view ``v``, and that truth is a miss for its own view
(the "AVP" convention). Detections or truths without a view take no part in per-view AP.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .boxes import box_size, iou_matrix

TP = 1
FP = 0
IGNORED = -1


@dataclass(frozen=True)
class ImageMatch:
    """Outcome of :func:`match_detections` for one image (and one class).

    ``status[i]`` is ``TP`` (1), ``FP`` (0) or ``IGNORED`` (-1) for detection ``i`` (input
    order); ``matched[i]`` the index of the truth it matched (TP) or lay on (ignored
    truth), else -1; ``n_truth`` the number of non-ignored truths (recall denominator).
    """

    scores: np.ndarray
    status: np.ndarray
    matched: np.ndarray
    n_truth: int
    n_ignored_truth: int = 0


def _boxes(arr, name: str) -> np.ndarray:
    a = np.asarray(arr, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 4:
        raise ValueError(f"{name} must have shape (n, 4), got {a.shape}")
    return a


def is_small(boxes, min_size: float = 10) -> np.ndarray:
    """True for boxes whose width or height is below ``min_size`` pixels."""
    w, h = box_size(_boxes(boxes, "boxes"))
    return (w < min_size) | (h < min_size)


def match_detections(
    detections,
    scores,
    ground_truth,
    difficult=None,
    iou_threshold: float = 0.5,
    min_size: float = 10,
) -> ImageMatch:
    """Match one image's detections ``(n, 4)`` + ``scores (n,)`` to truths ``(m, 4)``.

    ``difficult`` is an optional ``(m,)`` bool mask of truths to ignore in addition to the
    small ones. See the module docstring for the exact rule.
    """
    det = _boxes(detections, "detections")
    sc = np.asarray(scores, dtype=np.float64).reshape(-1)
    if sc.shape[0] != det.shape[0]:
        raise ValueError(f"{det.shape[0]} detections but {sc.shape[0]} scores")
    gt = _boxes(ground_truth, "ground_truth")
    ignored_gt = is_small(gt, min_size)
    if difficult is not None:
        diff = np.asarray(difficult, dtype=bool).reshape(-1)
        if diff.shape[0] != gt.shape[0]:
            raise ValueError(f"{gt.shape[0]} truths but {diff.shape[0]} difficult flags")
        ignored_gt = ignored_gt | diff
    small_det = is_small(det, min_size)

    status = np.full(det.shape[0], FP, dtype=np.int8)
    matched = np.full(det.shape[0], -1, dtype=np.intp)
    taken = np.zeros(gt.shape[0], dtype=bool)
    overlaps = iou_matrix(det, gt) if det.shape[0] and gt.shape[0] else None
    for i in np.argsort(-sc, kind="stable"):
        if overlaps is not None:
            row = overlaps[i]
            ok = (row > iou_threshold) & ~ignored_gt & ~taken
            if ok.any():
                j = int(np.argmax(np.where(ok, row, -1.0)))
                status[i], matched[i] = TP, j
                taken[j] = True
                continue
            on_ignored = (row > iou_threshold) & ignored_gt
            if on_ignored.any():
                status[i] = IGNORED
                matched[i] = int(np.argmax(np.where(on_ignored, row, -1.0)))
                continue
        if small_det[i]:
            status[i] = IGNORED
    return ImageMatch(
        scores=sc,
        status=status,
        matched=matched,
        n_truth=int((~ignored_gt).sum()),
        n_ignored_truth=int(ignored_gt.sum()),
    )


def precision_recall(
    per_image_results: Iterable[ImageMatch],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pooled PR curve: ``(precision, recall, thresholds)``, one point per distinct score.

    Point ``k`` counts every non-ignored detection with score >= ``thresholds[k]``
    (thresholds decreasing). Recall is 0 everywhere when there is no truth.
    """
    results = list(per_image_results)
    n_truth = sum(r.n_truth for r in results)
    if results:
        scores = np.concatenate([r.scores for r in results])
        status = np.concatenate([r.status for r in results])
    else:
        scores, status = np.zeros(0), np.zeros(0, dtype=np.int8)
    keep = status != IGNORED
    scores, status = scores[keep], status[keep]
    order = np.argsort(-scores, kind="stable")
    scores, is_tp = scores[order], status[order] == TP
    tp = np.cumsum(is_tp)
    fp = np.cumsum(~is_tp)
    # last index of each run of equal scores
    last = np.flatnonzero(np.r_[scores[1:] != scores[:-1], True]) if scores.size else order
    tp, fp = tp[last].astype(np.float64), fp[last].astype(np.float64)
    precision = tp / np.maximum(tp + fp, 1.0)
    recall = tp / n_truth if n_truth else np.zeros_like(tp)
    return precision, recall, scores[last]


def average_precision(precision, recall, method: str = "all_points") -> float:
    """Average precision of a PR curve (points ordered by increasing recall).

    ``"all_points"``: VOC 2010+ -- precision is made monotone (``p(r) = max p(r' >= r)``)
    and integrated exactly over recall: ``sum (r_k - r_{k-1}) * p_interp(r_k)``.
    ``"11point"``: VOC 2007 -- mean over ``t in {0, 0.1, ..., 1}`` of the maximum
    precision at recall >= ``t`` (0 when that recall is never reached).
    """
    p = np.asarray(precision, dtype=np.float64).reshape(-1)
    r = np.asarray(recall, dtype=np.float64).reshape(-1)
    if p.shape != r.shape:
        raise ValueError("precision and recall must have the same length")
    if method == "all_points":
        mrec = np.concatenate([[0.0], r, [1.0]])
        mpre = np.concatenate([[0.0], p, [0.0]])
        mpre = np.maximum.accumulate(mpre[::-1])[::-1]
        steps = np.flatnonzero(mrec[1:] != mrec[:-1])
        return float(np.sum((mrec[steps + 1] - mrec[steps]) * mpre[steps + 1]))
    if method == "11point":
        total = 0.0
        for t in np.linspace(0.0, 1.0, 11):
            reached = r >= t - 1e-12
            total += float(p[reached].max()) if reached.any() else 0.0
        return total / 11.0
    raise ValueError(f"unknown AP method {method!r}; use 'all_points' or '11point'")


def _split(
    items: Sequence[dict], label: str, view=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes, scores (0 for truths) and difficult flags of the items of one label/view."""
    chosen = [
        it for it in items if it.get("label") == label and (view is None or _view(it) == view)
    ]
    boxes = np.asarray([it["box"] for it in chosen], dtype=np.float64).reshape(-1, 4)
    scores = np.asarray([float(it.get("score", 0.0)) for it in chosen], dtype=np.float64)
    difficult = np.asarray([bool(it.get("difficult", False)) for it in chosen], dtype=bool)
    return boxes, scores, difficult


def _view(item: dict) -> int | None:
    v = item.get("view")
    return None if v is None else int(v)


def _curve_entry(results: list[ImageMatch], method: str) -> dict:
    precision, recall, thresholds = precision_recall(results)
    n_truth = sum(r.n_truth for r in results)
    status = np.concatenate([r.status for r in results]) if results else np.zeros(0)
    return {
        "ap": average_precision(precision, recall, method) if n_truth else None,
        "precision": precision.tolist(),
        "recall": recall.tolist(),
        "thresholds": thresholds.tolist(),
        "n_truth": int(n_truth),
        "n_ignored_truth": int(sum(r.n_ignored_truth for r in results)),
        "n_tp": int((status == TP).sum()),
        "n_fp": int((status == FP).sum()),
        "n_ignored": int((status == IGNORED).sum()),
    }


def evaluate_detections(
    images: Sequence[dict],
    classes: Sequence[str],
    n_views: int | None = None,
    iou_threshold: float = 0.5,
    min_size: float = 10,
    method: str = "all_points",
) -> dict:
    """Per-class (and per-view) PR curves and AP over a set of images.

    ``images[k] = {"detections": [{"label", "view", "score", "box"}], "truth": [{"label",
    "view", "box", "difficult"?}]}``. Items whose label is not in ``classes`` are skipped.
    Views reported: ``0..n_views-1`` when ``n_views`` is given, else the views present in
    the truth. Returns a JSON-ready dict::

        {"map": mean AP over classes with truth (None if none),
         "classes": {label: {"ap", "precision", "recall", "thresholds", "n_truth",
                             "n_ignored_truth" (small or difficult; per view,
                             those annotated with the view), "n_tp", "n_fp",
                             "n_ignored",
                             "views": {"0": {same keys except "views"}, ...}}},
         "iou_threshold", "min_size", "method"}

    ``ap`` is None when there is no (non-ignored) truth of that class/view.
    """
    if n_views is None:
        views = sorted(
            {
                _view(t)
                for im in images
                for t in im.get("truth", [])
                if t.get("label") in classes and _view(t) is not None
            }
        )
    else:
        views = list(range(int(n_views)))
    report: dict = {"classes": {}}
    for label in classes:
        results = []
        for im in images:
            d_boxes, d_scores, _ = _split(im.get("detections", []), label)
            t_boxes, _, t_diff = _split(im.get("truth", []), label)
            results.append(
                match_detections(d_boxes, d_scores, t_boxes, t_diff, iou_threshold, min_size)
            )
        entry = _curve_entry(results, method)
        entry["views"] = {}
        for v in views:
            v_results, n_ignored_truth = [], 0
            for im in images:
                d_boxes, d_scores, _ = _split(im.get("detections", []), label, view=v)
                t_all, _, diff_all = _split(im.get("truth", []), label)
                t_view = [_view(t) for t in im.get("truth", []) if t.get("label") == label]
                ignore_region = is_small(t_all, min_size) | diff_all
                in_view = np.asarray([tv == v for tv in t_view], dtype=bool)
                keep = in_view | ignore_region
                # Every view's ignore regions are this view's too; count only its own.
                n_ignored_truth += int(np.sum(ignore_region & in_view))
                v_results.append(
                    match_detections(
                        d_boxes,
                        d_scores,
                        t_all[keep],
                        ignore_region[keep],
                        iou_threshold,
                        min_size,
                    )
                )
            entry["views"][str(v)] = _curve_entry(v_results, method)
            entry["views"][str(v)]["n_ignored_truth"] = n_ignored_truth
        report["classes"][label] = entry
    aps = [e["ap"] for e in report["classes"].values() if e["ap"] is not None]
    report["map"] = float(np.mean(aps)) if aps else None
    report["iou_threshold"] = float(iou_threshold)
    report["min_size"] = float(min_size)
    report["method"] = method
    return report
