"""Bags of words: hue windows against a per-window loop and hand-worked colours; the
vocabulary against scikit-learn's k-means; SIFT inside a mask against OpenCV."""

import cv2
import numpy as np
import pytest
from sklearn.cluster import KMeans

from models.rgbd.bag_of_words import (
    HUE_BINS,
    Vocabulary,
    hue_descriptors,
    sift_features,
)


def _reference_hue(color, mask, window, step, bins):
    """Window by window, pixel by pixel, from OpenCV's HSV conversion."""
    hsv = cv2.cvtColor(color.astype(np.float32) / 255, cv2.COLOR_RGB2HSV)
    rows = []
    for top in range(0, color.shape[0] - window + 1, step):
        for left in range(0, color.shape[1] - window + 1, step):
            inside = mask[top : top + window, left : left + window]
            if inside.sum() < 0.5 * window * window:
                continue
            histogram = np.zeros(bins + 1)
            for h, s in hsv[top : top + window, left : left + window][inside][:, :2]:
                histogram[min(int(h * bins / 360), bins - 1)] += s
                histogram[bins] += 1 - s
            rows.append(histogram / histogram.sum())
    return np.array(rows)


def test_hue_windows_equal_a_direct_loop():
    rng = np.random.default_rng(0)
    color = rng.integers(0, 256, (45, 61, 3), dtype=np.uint8)
    mask = np.zeros((45, 61), bool)
    mask[5:40, 9:50] = True
    mask[20:30, 20:30] = False
    got = hue_descriptors(color, mask, window_px=8, step_px=4, bins=12)
    np.testing.assert_allclose(got, _reference_hue(color, mask, 8, 4, 12), atol=1e-5)


def test_pure_colours_fill_one_bin():
    color = np.zeros((16, 48, 3), np.uint8)
    color[:, :16] = (255, 0, 0)  # hue 0
    color[:, 16:32] = (0, 255, 0)  # hue 120 deg
    color[:, 32:] = (128, 128, 128)  # grey: achromatic
    rows = hue_descriptors(color, np.ones((16, 48), bool), window_px=16, step_px=16)
    expected = np.zeros((3, HUE_BINS + 1))
    expected[0, 0] = expected[1, 120 * HUE_BINS // 360] = expected[2, HUE_BINS] = 1
    np.testing.assert_allclose(rows, expected, atol=1e-6)


def test_an_empty_mask_has_no_windows():
    color = np.zeros((32, 32, 3), np.uint8)
    assert hue_descriptors(color, np.zeros((32, 32), bool)).shape == (0, HUE_BINS + 1)
    assert [a.shape for a in sift_features(color, np.zeros((32, 32), bool))] == [(0, 2), (0, 128)]


def test_sift_runs_on_the_grey_image_inside_the_mask():
    rng = np.random.default_rng(1)
    texture = cv2.resize(rng.integers(0, 256, (24, 32), dtype=np.uint8), (128, 96))
    color = np.repeat(texture[..., None], 3, axis=2)
    mask = np.zeros((96, 128), bool)
    mask[10:80, 20:70] = True
    keypoints, expected = cv2.SIFT_create().detectAndCompute(texture, mask.astype(np.uint8) * 255)
    assert len(keypoints) > 5
    positions, descriptors = sift_features(color, mask)
    np.testing.assert_array_equal(descriptors, expected)
    np.testing.assert_array_equal(positions, [[round(k.pt[1]), round(k.pt[0])] for k in keypoints])


def test_vocabulary_words_equal_kmeans_predict_and_histograms_count_them():
    rng = np.random.default_rng(2)
    descriptors = rng.normal(size=(600, 8)).astype(np.float32)
    vocabulary = Vocabulary.fit(descriptors, n_words=10, random_state=3)
    kmeans = KMeans(n_clusters=10, n_init=1, random_state=3).fit(descriptors)
    np.testing.assert_allclose(vocabulary.centres, kmeans.cluster_centers_, rtol=1e-5)
    queries = rng.normal(size=(200, 8)).astype(np.float32)
    np.testing.assert_array_equal(vocabulary.words(queries), kmeans.predict(queries))

    three = Vocabulary(np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]], np.float32))
    histogram = three.histogram(np.array([[1.0, 1.0], [9.0, 2.0], [8.0, -1.0], [0.5, 0.2]]))
    np.testing.assert_allclose(histogram, [0.5, 0.5, 0.0])
    assert three.histogram(np.zeros((0, 2))).tolist() == [0.0, 0.0, 0.0]


def test_too_few_descriptors_for_the_vocabulary():
    with pytest.raises(ValueError, match="cannot make a vocabulary of 100 words"):
        Vocabulary.fit(np.zeros((20, 4)))


@pytest.mark.parametrize("top, left, window, step", [(0, 0, 8, 4), (3, 5, 6, 2), (30, 41, 9, 3)])
def test_hue_windows_near_the_border_equal_a_direct_loop(top, left, window, step):
    rng = np.random.default_rng(top + left)
    color = rng.integers(0, 256, (45, 61, 3), dtype=np.uint8)
    mask = np.zeros((45, 61), bool)
    mask[top : top + 13, left : left + 17] = True
    got = hue_descriptors(color, mask, window_px=window, step_px=step, bins=12)
    np.testing.assert_allclose(got, _reference_hue(color, mask, window, step, 12), atol=1e-5)


def test_windows_must_tile_into_steps():
    with pytest.raises(ValueError, match="window_px 8 must be a multiple of step_px 3"):
        hue_descriptors(np.zeros((9, 9, 3), np.uint8), np.ones((9, 9), bool), 8, 3)
