"""Bag-of-words descriptors of an object hypothesis' image region (paper 001, Secs. 2.2.1
and 2.2.2): local descriptors (SIFT for texture, local hue histograms for colour) are
quantised against a vocabulary of k-means centres learnt on the training images, and
the object is described by the histogram of its words.

- :func:`sift_descriptors`: OpenCV's SIFT keypoints and 128-d descriptors inside the
  mask.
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


def sift_descriptors(color: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """SIFT descriptors (n, 128) float32 of the keypoints OpenCV finds inside ``mask``
    (H, W) bool, on the grey image of ``color`` (H, W, 3) uint8 RGB."""
    gray = cv2.cvtColor(np.ascontiguousarray(color), cv2.COLOR_RGB2GRAY)
    _, descriptors = cv2.SIFT_create().detectAndCompute(gray, _mask_u8(mask))
    return np.zeros((0, 128), np.float32) if descriptors is None else descriptors


def hue_descriptors(
    color: np.ndarray,
    mask: np.ndarray,
    window_px: int = HUE_WINDOW_PX,
    step_px: int = HUE_STEP_PX,
    bins: int = HUE_BINS,
) -> np.ndarray:
    """Local hue histograms (n, bins + 1) float32 of ``color`` (H, W, 3) uint8 RGB: one
    per ``window_px`` square window on a ``step_px`` grid whose pixels are at least half
    in ``mask`` (H, W) bool, counting masked pixels only. Columns ``0..bins-1``: hue bins
    of ``360 / bins`` degrees, each pixel weighted by its saturation; column ``bins``:
    the achromatic weight ``1 - saturation``. Rows sum to 1."""
    hsv = cv2.cvtColor(np.ascontiguousarray(color).astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    hue, saturation = hsv[..., 0], hsv[..., 1]  # degrees in [0, 360), [0, 1]
    inside = np.asarray(mask, bool)
    index = np.minimum((hue * (bins / 360.0)).astype(np.int64), bins - 1)
    # Per-bin weight maps, then window sums by box filters: O(pixels x bins).
    weights = np.zeros(inside.shape + (bins + 1,), np.float32)
    rows, cols = np.nonzero(inside)
    weights[rows, cols, index[rows, cols]] = saturation[rows, cols]
    weights[rows, cols, bins] = 1.0 - saturation[rows, cols]
    size = (window_px, window_px)
    sums = np.stack(
        [
            cv2.boxFilter(weights[..., b], -1, size, normalize=False, anchor=(0, 0))
            for b in range(bins + 1)
        ],
        axis=-1,
    )
    cover = cv2.boxFilter(inside.astype(np.float32), -1, size, normalize=False, anchor=(0, 0))
    height, width = inside.shape
    top = np.arange(0, height - window_px + 1, step_px)
    left = np.arange(0, width - window_px + 1, step_px)
    grid = np.ix_(top, left)
    keep = cover[grid] >= HUE_MIN_COVER * window_px * window_px
    histograms = sums[grid][keep]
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
