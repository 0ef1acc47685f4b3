"""A HOG + linear SVM sliding-window detector (Dalal and Triggs, CVPR 2005): the baseline
a practitioner would write for paper 000's task, to compare our fragment / JointBoost /
Hough detector against in ``bench/bench_detection_peers.py``. It is a benchmark peer,
not part of the product.

Per class ``c``:

* a window ``window_height`` pixels high, as wide as the class's median training aspect
  ratio (width / height) says, rounded to a multiple of 8 (at least 16);
* descriptor: ``skimage.feature.hog`` (``orientations`` bins, square cells of ``cell``
  pixels, 2 x 2-cell blocks, L2-Hys) of the window, i.e. the window's block grid
  flattened in skimage's order, so it equals ``hog(window, feature_vector=True)``;
* a :class:`sklearn.svm.LinearSVC` trained on positives (each training object's box,
  grown about its centre to the window's aspect ratio and scaled onto the window, as
  Dalal and Triggs cut theirs, and its horizontal mirror) against random background
  windows (IoU < ``background_iou`` with every object), then refitted once with the
  hard negatives: windows of the training images scoring above ``hard_score`` whose IoU
  with every object of the class is below ``background_iou``.

Detection runs over an image pyramid. HOG is computed once per pyramid level over the
whole level image (``feature_vector=False``, shape ``(block rows, block cols, 2, 2,
orientations)``), and every class's window slides over that block grid one cell at a
time: the window whose top-left cell is ``(i, j)`` is the block slice ``[i : i + bh, j :
j + bw]`` with ``bh = window cells - 1``. Its score is the SVM decision value; windows
above ``threshold`` are mapped back to image pixels with the level's exact
:class:`~models.scan.resample.PixelTransform`, and each class gets a greedy NMS.

Pyramid scales: an object of box ``h x w`` fills its class's ``H x W`` window (the
box grown to the window's aspect) in the image resized by ``min(H / h, W / w)``. The
levels are a geometric series with ratio ``scale_step`` from the ``low`` to the
``high`` quantile of the training objects' factors, clipped to
:data:`models.detection.training.SCALE_RANGE` (the same clip our detector's
:func:`~models.detection.training.pyramid_scales` applies).

Positives are cut with a one-cell margin around the window and their HOG sliced the way
the detector slices the level grid, so the gradients at the window border are computed
from real neighbouring pixels in training exactly as at detection time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from skimage.feature import hog
from sklearn.svm import LinearSVC

from models.detection.hough import pyramid_level
from models.evaluation.boxes import iou_matrix, nms
from models.scan.resample import crop_and_scale

#: skimage's block size in cells (Dalal and Triggs' default 2 x 2).
BLOCK = 2


def hog_grid(image: np.ndarray, cell: int = 4, orientations: int = 9) -> np.ndarray:
    """HOG of a whole 2-D image as a block grid: float ``(block rows, block cols, 2, 2,
    orientations)`` (``skimage.feature.hog`` with ``feature_vector=False``)."""
    return hog(
        np.asarray(image, dtype=np.float32),
        orientations=orientations,
        pixels_per_cell=(cell, cell),
        cells_per_block=(BLOCK, BLOCK),
        block_norm="L2-Hys",
        feature_vector=False,
        channel_axis=None,
    )


def window_blocks(window_hw: tuple[int, int], cell: int) -> tuple[int, int]:
    """``(rows, cols)`` of blocks of a window of ``window_hw`` pixels (multiples of
    ``cell``)."""
    return window_hw[0] // cell - BLOCK + 1, window_hw[1] // cell - BLOCK + 1


def window_descriptor(grid: np.ndarray, row: int, col: int, blocks: tuple[int, int]):
    """The flattened descriptor of the window whose top-left block is ``(row, col)``."""
    return grid[row : row + blocks[0], col : col + blocks[1]].reshape(-1)


def score_grid(grid: np.ndarray, weights: np.ndarray, bias: float) -> np.ndarray:
    """The linear score of every window position of a block grid: ``(rows - bh + 1, cols
    - bw + 1)`` for ``weights`` shaped ``(bh, bw, 2, 2, orientations)``."""
    bh, bw = weights.shape[:2]
    n_rows, n_cols = grid.shape[0] - bh + 1, grid.shape[1] - bw + 1
    if n_rows <= 0 or n_cols <= 0:
        return np.zeros((0, 0), dtype=np.float64)
    flat = grid.reshape(grid.shape[0], grid.shape[1], -1).astype(np.float64)
    w = weights.reshape(bh, bw, -1)
    scores = np.full((n_rows, n_cols), float(bias))
    for a in range(bh):
        for b in range(bw):
            scores += flat[a : a + n_rows, b : b + n_cols] @ w[a, b]
    return scores


def aspect_box(box, window_hw: tuple[int, int]) -> tuple[float, float, float, float]:
    """``box`` ``[x0, y0, x1, y1]`` grown about its centre, in width or in height, to the
    window's aspect ratio: the region a positive is cut from. Stretching the box itself
    onto the window would train on objects squeezed or widened unlike any window the
    detector slides over an unstretched pyramid level."""
    x0, y0, x1, y1 = (float(v) for v in box)
    height, width = max(y1 - y0, 1.0), max(x1 - x0, 1.0)
    aspect = window_hw[1] / window_hw[0]
    height, width = max(height, width / aspect), max(width, height * aspect)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - width / 2, cy - height / 2, cx + width / 2, cy + height / 2


def _window_boxes(rows, cols, window_hw, cell) -> np.ndarray:
    """Level-pixel boxes ``[x0, y0, x1, y1]`` of the windows with top-left blocks
    ``(rows, cols)``."""
    x0 = np.asarray(cols, dtype=np.float64) * cell
    y0 = np.asarray(rows, dtype=np.float64) * cell
    return np.stack([x0, y0, x0 + window_hw[1], y0 + window_hw[0]], axis=-1).reshape(-1, 4)


@dataclass(eq=False)
class HogDetection:
    """One detection: class index ``1..C``, SVM score, full-image box, pyramid scale."""

    label: int
    score: float
    box: np.ndarray = field(repr=False)
    scale: float


@dataclass(eq=False)
class HogSvmDetector:
    """HOG + linear SVM sliding-window detector; see the module docstring.

    classes : class names, label ``k + 1`` for ``classes[k]``
    window_height : window height in pixels (a multiple of ``cell``)
    cell, orientations : HOG cell size (pixels) and orientation bins
    C : LinearSVC regularisation (Dalal and Triggs: 0.01)
    n_random_negatives : random background windows per training image and class
    n_hard_negatives : cap of hard negatives per training image and class
    hard_score : a training window scoring above this is a hard negative candidate
    background_iou : negatives overlap objects by less than this IoU
    scale_step, scale_quantiles : pyramid ratio and the quantile range it spans
    max_candidates : per class and image, the best-scoring windows kept before NMS
    """

    classes: tuple[str, ...]
    window_height: int = 32
    cell: int = 4
    orientations: int = 9
    C: float = 0.01
    n_random_negatives: int = 20
    n_hard_negatives: int = 20
    hard_score: float = -1.0
    background_iou: float = 0.3
    scale_step: float = 2 ** (1 / 3)
    scale_quantiles: tuple[float, float] = (0.05, 0.95)
    scale_range: tuple[float, float] = (0.1, 2.0)
    max_candidates: int = 300
    windows_: list[tuple[int, int]] = field(default_factory=list, repr=False)
    weights_: list[np.ndarray] = field(default_factory=list, repr=False)
    biases_: list[float] = field(default_factory=list, repr=False)
    scales_: tuple[float, ...] = ()

    # --- training ---------------------------------------------------------------------

    def _window_for(self, aspect: float) -> tuple[int, int]:
        width = max(16, int(round(self.window_height * aspect / 8.0)) * 8)
        return self.window_height, width

    def _positive(self, image: np.ndarray, box, window_hw, flip: bool) -> np.ndarray:
        """The descriptor of ``box`` (:func:`aspect_box`) scaled onto ``window_hw``,
        computed on a patch with a one-cell margin (replicated beyond the image) and
        sliced like a level."""
        height, width = window_hw
        margin = self.cell
        x0, y0, x1, y1 = aspect_box(box, window_hw)
        sx, sy = width / (x1 - x0), height / (y1 - y0)
        n_rows, n_cols = image.shape[:2]
        beyond = max(-x0, -y0, x1 - n_cols, y1 - n_rows, 0.0)
        pad = int(np.ceil(beyond + max(margin / sx, margin / sy))) + 2
        padded = cv2.copyMakeBorder(
            np.ascontiguousarray(image, dtype=np.float32), pad, pad, pad, pad,
            cv2.BORDER_REPLICATE,
        )  # fmt: skip
        crop = [
            round(x0 - margin / sx) + pad,
            round(y0 - margin / sy) + pad,
            round(x1 + margin / sx) + pad,
            round(y1 + margin / sy) + pad,
        ]
        crop[2], crop[3] = max(crop[2], crop[0] + 1), max(crop[3], crop[1] + 1)
        patch, _ = crop_and_scale(padded, tuple(crop), height + 2 * margin, width + 2 * margin)
        if flip:
            patch = np.ascontiguousarray(patch[:, ::-1])
        grid = hog_grid(patch, self.cell, self.orientations)
        return window_descriptor(grid, 1, 1, window_blocks(window_hw, self.cell))

    def _levels(self, image: np.ndarray):
        """``(scale, hog grid, PixelTransform)`` of every pyramid level at least as large
        as the smallest window."""
        min_h = min(h for h, _ in self.windows_)
        min_w = min(w for _, w in self.windows_)
        for scale in self.scales_:
            level, transform = pyramid_level(image, scale)
            if level.shape[0] < min_h or level.shape[1] < min_w:
                continue
            yield scale, hog_grid(level, self.cell, self.orientations), transform

    def fit(
        self,
        images: Sequence[np.ndarray],
        boxes_per_image: Sequence[np.ndarray],
        labels_per_image: Sequence[np.ndarray],
        rng: np.random.Generator | int | None = None,
    ) -> HogSvmDetector:
        """Train every class's window and SVM (labels ``1..C``), then mine hard
        negatives once on the same images and refit."""
        rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
        images = [np.asarray(im, dtype=np.float32) for im in images]
        boxes_per_image = [np.asarray(b, dtype=np.float64).reshape(-1, 4) for b in boxes_per_image]
        labels_per_image = [np.asarray(lb, dtype=np.int64).reshape(-1) for lb in labels_per_image]
        all_boxes = np.concatenate(boxes_per_image)
        all_labels = np.concatenate(labels_per_image)
        n_classes = len(self.classes)
        heights = np.maximum(all_boxes[:, 3] - all_boxes[:, 1], 1.0)
        widths = np.maximum(all_boxes[:, 2] - all_boxes[:, 0], 1.0)
        self.windows_ = []
        for c in range(1, n_classes + 1):
            if not np.any(all_labels == c):
                raise ValueError(f"no training objects of class {self.classes[c - 1]!r}")
            self.windows_.append(
                self._window_for(float(np.median((widths / heights)[all_labels == c])))
            )
        window_h = np.array([self.windows_[c - 1][0] for c in all_labels], dtype=np.float64)
        window_w = np.array([self.windows_[c - 1][1] for c in all_labels], dtype=np.float64)
        factors = np.minimum(window_h / heights, window_w / widths)
        low, high = np.clip(np.quantile(factors, self.scale_quantiles), *self.scale_range)
        n_levels = int(np.floor(np.log(high / low) / np.log(self.scale_step) + 1e-9)) + 1
        self.scales_ = tuple(
            sorted(
                {round(float(high / self.scale_step**k), 3) for k in range(n_levels)}, reverse=True
            )
        )

        positives: list[list[np.ndarray]] = [[] for _ in range(n_classes)]
        negatives: list[list[np.ndarray]] = [[] for _ in range(n_classes)]
        for image, boxes, labels in zip(images, boxes_per_image, labels_per_image, strict=True):
            for box, label in zip(boxes, labels, strict=True):
                for flip in (False, True):
                    window = self.windows_[label - 1]
                    positives[label - 1].append(self._positive(image, box, window, flip))
            levels = list(self._levels(image))
            for c in range(n_classes):
                negatives[c].extend(self._random_negatives(levels, boxes, c, rng))
        self._fit_svms(positives, negatives)

        for image, boxes, labels in zip(images, boxes_per_image, labels_per_image, strict=True):
            for c, found in enumerate(self._hard_negatives(image, boxes, labels)):
                negatives[c].extend(found)
        self._fit_svms(positives, negatives)
        return self

    def _random_negatives(self, levels, boxes, c: int, rng) -> list[np.ndarray]:
        """Up to ``n_random_negatives`` windows of class ``c``'s size at random levels and
        positions whose IoU with every object is below ``background_iou``."""
        window = self.windows_[c]
        blocks = window_blocks(window, self.cell)
        usable = [
            lv for lv in levels if lv[1].shape[0] >= blocks[0] and lv[1].shape[1] >= blocks[1]
        ]
        found: list[np.ndarray] = []
        if not usable:
            return found
        for _ in range(20 * self.n_random_negatives):
            if len(found) == self.n_random_negatives:
                break
            _, grid, transform = usable[int(rng.integers(len(usable)))]
            row = int(rng.integers(grid.shape[0] - blocks[0] + 1))
            col = int(rng.integers(grid.shape[1] - blocks[1] + 1))
            box = transform.to_source(_window_boxes([row], [col], window, self.cell))
            if len(boxes) and iou_matrix(box, boxes).max() >= self.background_iou:
                continue
            found.append(window_descriptor(grid, row, col, blocks))
        return found

    def _fit_svms(self, positives, negatives) -> None:
        self.weights_, self.biases_ = [], []
        for c, window in enumerate(self.windows_):
            X = np.concatenate([np.stack(positives[c]), np.stack(negatives[c])])
            y = np.r_[np.ones(len(positives[c])), np.zeros(len(negatives[c]))]
            svm = LinearSVC(C=self.C, max_iter=5000).fit(X, y)
            bh, bw = window_blocks(window, self.cell)
            self.weights_.append(svm.coef_.reshape(bh, bw, BLOCK, BLOCK, self.orientations))
            self.biases_.append(float(svm.intercept_[0]))

    def _hard_negatives(self, image, boxes, labels) -> list[list[np.ndarray]]:
        """Per class, the descriptors of the best-scoring (after NMS) windows above
        ``hard_score`` that overlap no object of the class (IoU < ``background_iou``)."""
        found: list[list[np.ndarray]] = []
        levels = list(self._levels(image))
        for c, window in enumerate(self.windows_):
            own = boxes[labels == c + 1]
            candidates = []  # (score, level index, row, col, source box)
            blocks = window_blocks(window, self.cell)
            for k, (_, grid, transform) in enumerate(levels):
                scores = score_grid(grid, self.weights_[c], self.biases_[c])
                rows, cols = np.nonzero(scores > self.hard_score)
                if len(rows) == 0:
                    continue
                source = transform.to_source(_window_boxes(rows, cols, window, self.cell))
                free = np.ones(len(rows), dtype=bool)
                if len(own):
                    free = iou_matrix(source, own).max(axis=1) < self.background_iou
                candidates.append(
                    (scores[rows, cols][free], k, rows[free], cols[free], source[free])
                )
            if not candidates:
                found.append([])
                continue
            scores = np.concatenate([part[0] for part in candidates])
            where = np.concatenate(
                [np.stack([np.full(len(p[2]), p[1]), p[2], p[3]], axis=1) for p in candidates]
            )
            source = np.concatenate([part[4] for part in candidates])
            best = np.argsort(-scores, kind="stable")[: self.max_candidates]
            kept = best[nms(source[best], scores[best], 0.5)][: self.n_hard_negatives]
            found.append([window_descriptor(levels[k][1], r, q, blocks) for k, r, q in where[kept]])
        return found

    # --- detection --------------------------------------------------------------------

    def detect(self, image: np.ndarray, threshold: float = -1.0, nms_iou: float = 0.5):
        """Sliding-window detections scoring above ``threshold`` (at most
        ``max_candidates`` per class before NMS), by decreasing score."""
        image = np.asarray(image, dtype=np.float32)
        per_class: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [
            [] for _ in self.windows_
        ]
        for scale, grid, transform in self._levels(image):
            for c, window in enumerate(self.windows_):
                scores = score_grid(grid, self.weights_[c], self.biases_[c])
                rows, cols = np.nonzero(scores > threshold)
                if len(rows) == 0:
                    continue
                boxes = transform.to_source(_window_boxes(rows, cols, window, self.cell))
                per_class[c].append((boxes, scores[rows, cols], np.full(len(rows), scale)))
        detections: list[HogDetection] = []
        for c, parts in enumerate(per_class):
            if not parts:
                continue
            boxes = np.concatenate([p[0] for p in parts])
            scores = np.concatenate([p[1] for p in parts])
            scales = np.concatenate([p[2] for p in parts])
            best = np.argsort(-scores, kind="stable")[: self.max_candidates]
            for i in best[nms(boxes[best], scores[best], nms_iou)]:
                detections.append(HogDetection(c + 1, float(scores[i]), boxes[i], float(scales[i])))
        detections.sort(key=lambda d: -d.score)
        return detections

    def detections_json(self, detections: Sequence[HogDetection]) -> list[dict]:
        """``[{"label", "score", "box", "view": None}]`` for ``evaluate_detections``."""
        return [
            {
                "label": self.classes[d.label - 1],
                "score": float(d.score),
                "box": [float(v) for v in d.box],
                "view": None,
            }
            for d in detections
        ]
