"""Bag-of-words descriptors of an object hypothesis' image region (paper 001, Secs. 2.2.1
and 2.2.2): local descriptors (SIFT for texture, local hue histograms for colour) are
quantised against a vocabulary of k-means centres learnt on the training images, and
the object is described by the histogram of its words.

- :func:`sift_features`: OpenCV's SIFT keypoints and 128-d descriptors inside a mask.
- :func:`hue_descriptors`: hue histograms of square windows on a regular grid inside
  the mask. The paper follows its reference [15] without details; ours is the robust
  hue of van de Weijer and Schmid: each pixel votes for its hue bin with weight equal to
  its saturation, and with the rest (1 - saturation) for one extra *achromatic* bin, so
  grey, white and black regions have a description too. L1-normalised.
- :class:`Vocabulary`: k-means centres (scikit-learn's ``KMeans``) and the word
  histogram of a descriptor set, L1-normalised (all zeros for an empty set).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from sklearn.cluster import KMeans

#: Length of a SIFT descriptor.
SIFT_DIMS = 128
#: The paper's dictionary size for both bags of words.
DEFAULT_WORDS = 100
#: Hue histogram: chromatic bins over 360 degrees, plus the achromatic bin.
HUE_BINS = 36
HUE_WINDOW_PX, HUE_STEP_PX = 16, 8
#: A hue window counts when at least this share of its pixels is in the mask.
HUE_MIN_COVER = 0.5
#: k-means runs on at most this many descriptors (a seeded subset beyond it).
MAX_KMEANS_DESCRIPTORS = 50_000


def _mask_u8(mask: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(mask, dtype=np.uint8) * 255


def sift_features(color: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The keypoints OpenCV's SIFT finds inside ``mask`` (H, W) bool, on the grey image
    of ``color`` (H, W, 3) uint8 RGB: their pixels ``(row, col)`` (n, 2) int64 (the
    refined position, rounded and clipped to the image) and descriptors (n, 128)
    float32."""
    gray = cv2.cvtColor(np.ascontiguousarray(color), cv2.COLOR_RGB2GRAY)
    keypoints, descriptors = cv2.SIFT_create().detectAndCompute(gray, _mask_u8(mask))
    if descriptors is None or not keypoints:
        return np.zeros((0, 2), np.int64), np.zeros((0, SIFT_DIMS), np.float32)
    positions = np.rint([[k.pt[1], k.pt[0]] for k in keypoints]).astype(np.int64)
    positions = np.clip(positions, 0, np.array(gray.shape) - 1)
    return positions, descriptors


def hue_descriptors(
    color: np.ndarray,
    mask: np.ndarray,
    window_px: int = HUE_WINDOW_PX,
    step_px: int = HUE_STEP_PX,
    bins: int = HUE_BINS,
) -> np.ndarray:
    """Local hue histograms (n, bins + 1) float32 of ``color`` (H, W, 3) uint8 RGB: one
    per ``window_px`` square window on a ``step_px`` grid (``window_px`` a multiple of
    ``step_px``) whose pixels are at least half in ``mask`` (H, W) bool, counting masked
    pixels only; windows in row-major order. Columns ``0..bins-1``: hue bins of
    ``360 / bins`` degrees, each pixel weighted by its saturation; column ``bins``: the
    achromatic weight ``1 - saturation``. Rows sum to 1."""
    if window_px % step_px:
        raise ValueError(f"window_px {window_px} must be a multiple of step_px {step_px}")
    empty = np.zeros((0, bins + 1), np.float32)
    inside = np.asarray(mask, bool)
    # Only windows that overlap the mask's box can count: work on the grid-aligned crop
    # that holds them.
    crop = []
    for axis, size in enumerate(inside.shape):
        occupied = np.flatnonzero(inside.any(axis=1 - axis))
        if occupied.size == 0:
            return empty
        first = max(0, -(-(occupied[0] - window_px + 1) // step_px) * step_px)
        last = min(occupied[-1], size - window_px) // step_px * step_px
        if last < first:
            return empty
        crop.append(slice(first, last + window_px))
    inside = inside[tuple(crop)]
    rows, cols = np.nonzero(inside)
    rgb = color[tuple(crop)][rows, cols].astype(np.float32)[None] / 255.0
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[0]
    hue, saturation = hsv[:, 0], hsv[:, 1].astype(np.float64)  # degrees in [0, 360), [0, 1]
    index = np.minimum((hue * (bins / 360.0)).astype(np.int64), bins - 1)
    # Histograms of the step x step blocks the crop tiles into (one pass over the masked
    # pixels); a window is the sum of its k x k blocks.
    blocks = (inside.shape[0] // step_px, inside.shape[1] // step_px)
    block = (rows // step_px) * blocks[1] + cols // step_px
    n_cells = blocks[0] * blocks[1] * (bins + 1)
    sums = np.bincount(block * (bins + 1) + index, saturation, n_cells)
    sums += np.bincount(block * (bins + 1) + bins, 1.0 - saturation, n_cells)
    sums = sums.reshape(*blocks, bins + 1)
    cover = np.bincount(block, minlength=blocks[0] * blocks[1]).reshape(blocks)
    k = window_px // step_px
    windows = (blocks[0] - k + 1, blocks[1] - k + 1)
    window_sums = sum(
        sums[i : i + windows[0], j : j + windows[1]] for i in range(k) for j in range(k)
    )
    window_cover = sum(
        cover[i : i + windows[0], j : j + windows[1]] for i in range(k) for j in range(k)
    )
    histograms = window_sums[window_cover >= HUE_MIN_COVER * window_px * window_px]
    return (histograms / histograms.sum(axis=1, keepdims=True)).astype(np.float32)


@dataclass(frozen=True, eq=False)
class Vocabulary:
    """``centres`` (n_words, n_dims) float32: the visual words."""

    centres: np.ndarray

    @classmethod
    def fit(
        cls, descriptors: np.ndarray, n_words: int = DEFAULT_WORDS, random_state: int = 0
    ) -> Vocabulary:
        """k-means on ``descriptors`` (n, n_dims); at most ``MAX_KMEANS_DESCRIPTORS`` of
        them, a seeded subset, are clustered."""
        descriptors = np.asarray(descriptors, np.float32)
        if len(descriptors) < n_words:
            raise ValueError(
                f"{len(descriptors)} descriptors cannot make a vocabulary of {n_words} words"
            )
        if len(descriptors) > MAX_KMEANS_DESCRIPTORS:
            rng = np.random.default_rng(random_state)
            chosen = rng.choice(len(descriptors), MAX_KMEANS_DESCRIPTORS, replace=False)
            descriptors = descriptors[np.sort(chosen)]
        kmeans = KMeans(n_clusters=n_words, n_init=1, random_state=random_state)
        kmeans.fit(descriptors)
        return cls(kmeans.cluster_centers_.astype(np.float32))

    @property
    def n_words(self) -> int:
        return len(self.centres)

    def words(self, descriptors: np.ndarray) -> np.ndarray:
        """The nearest centre (Euclidean) of each descriptor, int64 (n,)."""
        descriptors = np.asarray(descriptors, np.float64)
        centres = self.centres.astype(np.float64)
        distances = (
            (descriptors**2).sum(axis=1, keepdims=True)
            - 2 * descriptors @ centres.T
            + (centres**2).sum(axis=1)
        )
        return np.argmin(distances, axis=1)

    def histogram(self, descriptors: np.ndarray) -> np.ndarray:
        """Word frequencies (n_words,) float64 summing to 1; zeros with no descriptor."""
        counts = np.bincount(self.words(descriptors), minlength=self.n_words).astype(np.float64)
        total = counts.sum()
        return counts / total if total else counts
