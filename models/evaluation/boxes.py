"""Axis-aligned pixel boxes: area, intersection-over-union and greedy NMS.

A box is ``[x0, y0, x1, y1]`` in pixel edges with exclusive ends (x = column, y = row):
``[0, 0, 10, 10]`` covers columns 0..9 and rows 0..9, area 100. Boxes with
``x1 <= x0`` or ``y1 <= y0`` are empty (area 0); the IoU of two empty boxes is 0.
"""

from __future__ import annotations

import numpy as np


def _as_boxes(boxes, name: str = "boxes") -> np.ndarray:
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(f"{name} must have shape (..., 4), got {arr.shape}")
    return arr


def box_area(boxes) -> np.ndarray:
    """Area of ``(..., 4)`` boxes (negative extents count as 0)."""
    b = _as_boxes(boxes)
    w = np.clip(b[..., 2] - b[..., 0], 0.0, None)
    h = np.clip(b[..., 3] - b[..., 1], 0.0, None)
    return w * h


def box_size(boxes) -> tuple[np.ndarray, np.ndarray]:
    """``(width, height)`` of ``(..., 4)`` boxes, clipped at 0."""
    b = _as_boxes(boxes)
    return np.clip(b[..., 2] - b[..., 0], 0.0, None), np.clip(b[..., 3] - b[..., 1], 0.0, None)


def intersection_area(a, b) -> np.ndarray:
    """Element-wise area of the overlap of boxes ``a`` and ``b`` (shapes broadcast over
    the leading axes; 0 where they do not overlap)."""
    a = _as_boxes(a, "a")
    b = _as_boxes(b, "b")
    iw = np.clip(np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]), 0.0, None)
    ih = np.clip(np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]), 0.0, None)
    return iw * ih


def iou(a, b) -> np.ndarray:
    """Element-wise IoU of boxes ``a`` and ``b`` (shapes broadcast over the leading axes).

    ``iou([0, 0, 10, 10], [5, 0, 15, 10]) == 50 / 150``.
    """
    a = _as_boxes(a, "a")
    b = _as_boxes(b, "b")
    inter = intersection_area(a, b)
    union = box_area(a) + box_area(b) - inter
    out = np.zeros(np.broadcast_shapes(inter.shape, union.shape), dtype=np.float64)
    np.divide(inter, union, out=out, where=union > 0)
    return out


def iou_matrix(boxes_a, boxes_b) -> np.ndarray:
    """Pairwise IoU, ``(n, 4)`` x ``(m, 4)`` -> ``(n, m)``."""
    a = _as_boxes(boxes_a, "boxes_a").reshape(-1, 4)
    b = _as_boxes(boxes_b, "boxes_b").reshape(-1, 4)
    return iou(a[:, None, :], b[None, :, :])


def nms(boxes, scores, iou_threshold: float = 0.5, max_kept: int | None = None) -> np.ndarray:
    """Greedy non-maximum suppression.

    Boxes are visited by decreasing score (ties keep input order); a box is kept unless
    its IoU with an already kept box is greater than ``iou_threshold``. Returns the kept
    indices (into ``boxes``) in visiting order, as an ``intp`` array; with ``max_kept``
    only the first ``max_kept`` of them (the search stops there, so its cost is
    ``O(max_kept * n)`` instead of ``O(kept * n)``).
    """
    b = _as_boxes(boxes).reshape(-1, 4)
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if s.shape[0] != b.shape[0]:
        raise ValueError(f"{b.shape[0]} boxes but {s.shape[0]} scores")
    if max_kept is not None and max_kept < 0:
        raise ValueError(f"max_kept must be >= 0, got {max_kept}")
    x0, y0, x1, y1 = (np.ascontiguousarray(b[:, k]) for k in range(4))
    area = box_area(b)
    # The boxes still in the running, best first: each kept box removes those it
    # suppresses, so later boxes are compared with fewer (``iou`` inlined for speed).
    order = np.argsort(-s, kind="stable")
    kept: list[int] = []
    while order.size and (max_kept is None or len(kept) < max_kept):
        i, rest = order[0], order[1:]
        kept.append(int(i))
        iw = np.minimum(x1[rest], x1[i]) - np.maximum(x0[rest], x0[i])
        ih = np.minimum(y1[rest], y1[i]) - np.maximum(y0[rest], y0[i])
        inter = np.clip(iw, 0.0, None) * np.clip(ih, 0.0, None)
        union = area[rest] + area[i] - inter
        overlap = np.zeros_like(inter)
        np.divide(inter, union, out=overlap, where=union > 0)
        order = rest[~(overlap > iou_threshold)]
    return np.asarray(kept, dtype=np.intp)
