"""Generalized Hough detection (paper 000, Sec. III-C) on synthetic textured objects."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy import ndimage

from models.detection.detector import DetectionSettings
from models.detection.fragments import (
    FragmentDictionary,
    centre_pixel,
    feature_maps,
    features_at,
    sample_fragments,
    training_examples,
)
from models.detection.hough import (
    Detection,
    boxes_at,
    detect,
    local_maxima,
    mirror_averaged,
    pyramid_level,
    score_maps,
    smoothed,
)
from models.detection.jointboost import JointBoostClassifier
from models.evaluation.boxes import iou, iou_matrix

#: (height, width) of the two synthetic classes; both fit 28 x 56 at scale 1.
SIZES = {1: (28, 28), 2: (28, 56)}
SHAPE = (110, 150)


def _textures(seed=7):
    rng = np.random.default_rng(seed)
    return {
        label: 0.55 + 0.4 * rng.random((h, w)).astype(np.float32) for label, (h, w) in SIZES.items()
    }


def _scene(rng, textures, objects, shape=SHAPE, zoom=1):
    """Dim noisy background with each ``(label, row, col)`` texture pasted (top-left at
    ``(row, col)``), ``zoom`` times its size (nearest neighbour). Returns image, boxes,
    labels."""
    image = (0.15 * rng.random(shape)).astype(np.float32)
    boxes, labels = [], []
    for label, row, col in objects:
        tex = np.kron(textures[label], np.ones((zoom, zoom), dtype=np.float32))
        noisy = tex + 0.03 * rng.standard_normal(tex.shape).astype(np.float32)
        h, w = tex.shape
        image[row : row + h, col : col + w] = noisy
        boxes.append([col, row, col + w, row + h])
        labels.append(label)
    return image, np.array(boxes, dtype=np.float64), np.array(labels)


TRAIN_LAYOUTS = (
    ((1, 10, 10), (2, 60, 80)),
    ((2, 15, 70), (1, 70, 20)),
    ((1, 40, 110), (2, 72, 20)),
    ((2, 8, 5), (1, 65, 100)),
)
BOX_SIZES = np.array([SIZES[1], SIZES[2]], dtype=np.float64)


@pytest.fixture(scope="module")
def trained():
    rng = np.random.default_rng(0)
    textures = _textures()
    scenes = [_scene(rng, textures, layout) for layout in TRAIN_LAYOUTS]
    windows, classes = [], []
    for image, boxes, labels in scenes[:2]:
        for (x0, y0, x1, y1), label in zip(boxes.astype(int), labels, strict=True):
            windows.append(image[y0:y1, x0:x1])
            classes.append(label)
    dictionary = sample_fragments(windows, classes, 80, rng)
    X, y = training_examples(
        [s[0] for s in scenes],
        [s[1] for s in scenes],
        [s[2] for s in scenes],
        dictionary,
        n_negatives=60,
        rng=rng,
    )
    model = JointBoostClassifier(n_rounds=25, n_thresholds=40).fit(X, y)
    return textures, dictionary, model


def test_score_maps_equal_decision_function_at_points(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(1)
    image, _, _ = _scene(rng, textures, ((1, 30, 30), (2, 70, 60)))
    maps = score_maps(image, dictionary, model)
    assert maps.shape == (2,) + SHAPE and maps.dtype == np.float32
    points = np.stack([rng.integers(0, SHAPE[0], 200), rng.integers(0, SHAPE[1], 200)], 1)
    points = np.concatenate([points, [[44, 44], [84, 88], [0, 0], [SHAPE[0] - 1, SHAPE[1] - 1]]])
    expected = model.decision_function(features_at(image, dictionary, points))
    np.testing.assert_allclose(maps[:, points[:, 0], points[:, 1]].T, expected, atol=1e-5)


def test_score_maps_with_a_vote_mask_equal_decision_function_at_points(trained):
    # A box mask takes score_maps' other path (placed, blurred maps, not raw NCC).
    textures, dictionary, _ = trained
    masked = FragmentDictionary.from_arrays({**dictionary.to_arrays(), "mask_radius": 1})
    rng = np.random.default_rng(3)
    scenes = [_scene(rng, textures, layout) for layout in TRAIN_LAYOUTS[:2]]
    X, y = training_examples(
        [s[0] for s in scenes], [s[1] for s in scenes], [s[2] for s in scenes], masked, rng=rng
    )
    model = JointBoostClassifier(n_rounds=15, n_thresholds=40).fit(X, y)
    image, _, _ = _scene(rng, textures, ((1, 30, 30), (2, 70, 60)))
    maps = score_maps(image, masked, model)
    points = np.stack([rng.integers(0, SHAPE[0], 200), rng.integers(0, SHAPE[1], 200)], 1)
    points = np.concatenate([points, [[0, 0], [SHAPE[0] - 1, SHAPE[1] - 1]]])
    expected = model.decision_function(features_at(image, masked, points))
    np.testing.assert_allclose(maps[:, points[:, 0], points[:, 1]].T, expected, atol=1e-5)


@pytest.mark.parametrize("radius", [0, 1])
@pytest.mark.parametrize("shape", [SHAPE, (15, 40), (9, 9)])
def test_score_maps_equal_the_stump_sum_for_any_threshold(trained, radius, shape):
    # Synthetic rounds whose thresholds sit where comparisons can flip: exact map values
    # and their float32 neighbours, 0, +-1, beyond +-1 and negatives (the fitted models
    # above have only positive thresholds). Small shapes leave fragments that do not fit.
    textures, dictionary, _ = trained
    dictionary = FragmentDictionary.from_arrays({**dictionary.to_arrays(), "mask_radius": radius})
    rng = np.random.default_rng(4)
    image, _, _ = _scene(rng, textures, ((1, 30, 30), (2, 70, 60)))
    image = image[: shape[0], : shape[1]]
    maps = feature_maps(image, dictionary).astype(np.float64)
    n_rounds, n_classes = 120, 3
    features = rng.integers(0, len(dictionary), n_rounds)
    picked = maps[
        features, rng.integers(0, shape[0], n_rounds), rng.integers(0, shape[1], n_rounds)
    ]
    special = np.array([0.0, -0.0, 1.0, -1.0, 1.5, -1.5, -0.3, -1e-30, 1e-30])
    thresholds = np.concatenate(
        [
            picked[:40],
            np.nextafter(picked[40:60].astype(np.float32), np.float32(-np.inf)),
            np.nextafter(picked[60:80].astype(np.float32), np.float32(np.inf)),
            rng.choice(special, 20),
            rng.uniform(-1, 1, 20),
        ]
    ).astype(np.float64)
    subsets = rng.random((n_rounds, n_classes)) < 0.5
    subsets[~subsets.any(axis=1), 0] = True
    model = SimpleNamespace(
        features_=features,
        n_classes_=n_classes,
        subsets_=subsets,
        k_=rng.uniform(-1, 1, (n_rounds, n_classes)),
        thresholds_=thresholds,
        a_=rng.uniform(-1, 1, n_rounds),
        b_=rng.uniform(-1, 1, n_rounds),
    )
    expected = np.zeros((n_classes,) + shape)
    for r in range(n_rounds):
        stump = np.where(maps[features[r]] > thresholds[r], model.a_[r], model.b_[r])
        for c in range(n_classes):
            expected[c] += stump if subsets[r, c] else model.k_[r, c]
    np.testing.assert_allclose(score_maps(image, dictionary, model), expected, atol=1e-4)


def test_score_maps_uses_only_selected_fragments(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(2)
    image, _, _ = _scene(rng, textures, ((1, 30, 30),))
    # Scramble every fragment the model does not use: the maps must not change.
    unused = np.setdiff1d(np.arange(len(dictionary)), model.selected_features_)
    patches = dictionary.patches.copy()
    patches[unused] = rng.random(patches[unused].shape)
    scrambled = type(dictionary)(
        patches,
        dictionary.sizes,
        dictionary.filter_index,
        dictionary.offset,
        dictionary.source_class,
    )
    np.testing.assert_array_equal(
        score_maps(image, dictionary, model), score_maps(image, scrambled, model)
    )


def _best(detections, label):
    found = [d for d in detections if d.label == label]
    assert found, f"no detection of class {label}"
    return max(found, key=lambda d: d.score)


def test_detect_finds_held_out_objects(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(3)
    image, boxes, labels = _scene(rng, textures, ((1, 50, 90), (2, 12, 20)))
    detections = detect(image, dictionary, model, BOX_SIZES, scales=(1.0,))
    assert all(isinstance(d, Detection) for d in detections)
    for box, label in zip(boxes, labels, strict=True):
        best = _best(detections, label)
        assert best.score > 0
        assert np.abs(np.subtract(centre_pixel(best.box), centre_pixel(box))).max() <= 2
        assert iou(best.box, box) > 0.5
        assert best.scale == 1.0


def test_boxes_map_back_from_a_pyramid_level(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(4)
    # Class 1 at twice its training size, at even pixels: level 0.5 is the texture again.
    image, boxes, _ = _scene(rng, textures, ((1, 40, 60),), shape=(160, 200), zoom=2)
    detections = detect(image, dictionary, model, BOX_SIZES, scales=(1.0, 0.5))
    best = _best(detections, 1)
    assert best.scale == 0.5
    x0, y0, x1, y1 = best.box
    assert (x1 - x0, y1 - y0) == (56.0, 56.0)
    assert iou(best.box, boxes[0]) > 0.5
    # At scale 1 alone the big object is no better than the background.
    alone = [d for d in detect(image, dictionary, model, BOX_SIZES, scales=(1.0,)) if d.label == 1]
    assert all(d.score < best.score for d in alone)


def test_pyramid_level_transform_is_exact():
    image = np.random.default_rng(5).random((361, 400)).astype(np.float32)
    level, transform = pyramid_level(image, 0.64)
    assert level.shape == (231, 256)
    box = boxes_at(np.array([[100, 120]]), 28, 56)[0]
    back = transform.to_source(box)
    np.testing.assert_allclose(transform.to_target(back), box)
    np.testing.assert_allclose(back[2] - back[0], 56 * 400 / 256)
    np.testing.assert_allclose(back[3] - back[1], 28 * 361 / 231)


def test_boxes_at_centre_on_peak():
    boxes = boxes_at(np.array([[10, 20], [0, 0]]), 28, 56)
    np.testing.assert_array_equal(boxes[0], [20.5 - 28, 10.5 - 14, 20.5 + 28, 10.5 + 14])
    assert centre_pixel(boxes[0]) == (10, 20)
    assert centre_pixel(boxes_at(np.array([[7, 9]]), 27, 55)[0]) == (7, 9)


def test_local_maxima():
    score = np.zeros((20, 20), dtype=np.float32)
    score[5, 5], score[5, 8], score[15, 15] = 3.0, 2.0, 1.0
    np.testing.assert_array_equal(local_maxima(score, 3, 0.5), [[5, 5], [15, 15]])
    np.testing.assert_array_equal(local_maxima(score, 2, 0.5), [[5, 5], [5, 8], [15, 15]])
    np.testing.assert_array_equal(local_maxima(score, 3, 1.0), [[5, 5]])


def test_low_confidence_band_is_exact(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(6)
    image, _, _ = _scene(rng, textures, ((1, 50, 90), (2, 12, 20)))
    plain = detect(image, dictionary, model, BOX_SIZES, scales=(1.0,), threshold=-np.inf)
    assert all(not d.low_confidence for d in plain)
    scores = np.unique([d.score for d in plain])
    assert len(scores) >= 4
    low, high = float(scores[len(scores) // 4]), float(scores[3 * len(scores) // 4])
    flagged = detect(
        image,
        dictionary,
        model,
        BOX_SIZES,
        scales=(1.0,),
        threshold=-np.inf,
        low_confidence=(low, high),
    )
    assert [d.score for d in flagged] == [d.score for d in plain]
    for d in flagged:
        assert d.low_confidence == (low <= d.score < high)
    assert any(d.low_confidence for d in flagged) and not all(d.low_confidence for d in flagged)
    assert any(d.score == low and d.low_confidence for d in flagged)
    assert any(d.score == high and not d.low_confidence for d in flagged)


def test_nms_removes_duplicates(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(3)
    image, boxes, _ = _scene(rng, textures, ((1, 50, 90), (2, 12, 20)))
    # min_distance=0: every pixel above the threshold is a peak; nms_iou=1 keeps them all.
    kwargs = dict(scales=(1.0,), min_distance=0, threshold=-14.0)
    everything = detect(image, dictionary, model, BOX_SIZES, nms_iou=1.0, **kwargs)
    merged = detect(image, dictionary, model, BOX_SIZES, nms_iou=0.5, **kwargs)
    near = [d for d in everything if d.label == 1 and iou(d.box, boxes[0]) > 0.5]
    near_kept = [d for d in merged if d.label == 1 and iou(d.box, boxes[0]) > 0.5]
    assert len(near) > 3
    assert 1 <= len(near_kept) < len(near)
    assert len(merged) < len(everything)
    for label in (1, 2):
        kept = np.array([d.box for d in merged if d.label == label]).reshape(-1, 4)
        overlaps = iou_matrix(kept, kept)
        np.fill_diagonal(overlaps, 0.0)
        assert overlaps.max(initial=0.0) <= 0.5
    # The strongest duplicate survives: the true detection.
    best = _best(merged, 1)
    assert best.score == max(d.score for d in near)
    assert centre_pixel(best.box) == centre_pixel(boxes[0])
    assert [d.score for d in merged] == sorted((d.score for d in merged), reverse=True)


def test_max_detections_keeps_the_best(trained):
    textures, dictionary, model = trained
    rng = np.random.default_rng(8)
    image, _, _ = _scene(rng, textures, ((1, 50, 90), (2, 12, 20)))
    kwargs = dict(scales=(1.0, 0.8), threshold=-np.inf)
    everything = detect(image, dictionary, model, BOX_SIZES, **kwargs)
    assert len(everything) > 10 and len({d.label for d in everything[:6]}) == 2
    for cap in (1, 6, len(everything), len(everything) + 1):
        capped = detect(image, dictionary, model, BOX_SIZES, max_detections=cap, **kwargs)
        assert [(d.label, d.score, d.box.tolist()) for d in capped] == [
            (d.label, d.score, d.box.tolist()) for d in everything[:cap]
        ]
    with pytest.raises(ValueError, match="max_detections"):
        detect(image, dictionary, model, BOX_SIZES, max_detections=0, **kwargs)


@pytest.mark.parametrize("cap", [0, -1, 2.5, "1000", True])
def test_detection_settings_refuse_a_bad_cap(cap):
    # A detector file with one would load and then fail on every scan.
    with pytest.raises(ValueError, match="max_detections must be an integer >= 1 or None"):
        DetectionSettings(max_detections=cap)
    assert DetectionSettings(max_detections=None).max_detections is None


def test_detect_validates_box_sizes(trained):
    _, dictionary, model = trained
    with pytest.raises(ValueError, match="box_sizes"):
        detect(np.zeros((40, 40)), dictionary, model, [(28, 28)])


@pytest.mark.parametrize("sigma", [0.7, 1.5, 3.0])
def test_smoothed_equals_scipys_gaussian_filter(sigma):
    score = np.random.default_rng(9).normal(size=(40, 57)).astype(np.float32)
    # OpenCV's kernel reaches round(4 sigma) px, scipy's int(4 sigma + 0.5): the same.
    expected = ndimage.gaussian_filter(score.astype(np.float64), sigma, mode="nearest")
    np.testing.assert_allclose(smoothed(score, sigma), expected, rtol=0, atol=1e-5)
    assert smoothed(score, 0.0) is score


def test_detect_takes_the_peaks_of_the_smoothed_maps(trained):
    """With ``score_sigma`` the peaks and scores are those of each class's score map
    convolved with the Gaussian (scipy's as the reference). (The toy objects here are
    exact textures, so their score is a one-pixel spike that smoothing flattens; the
    trained detectors of test_training find objects with the default smoothing.)"""
    textures, dictionary, model = trained
    rng = np.random.default_rng(3)
    image, _, _ = _scene(rng, textures, ((1, 50, 90), (2, 12, 20)))
    sigma = 1.5
    maps = score_maps(image, dictionary, model)
    found = detect(
        image, dictionary, model, BOX_SIZES, scales=(1.0,), threshold=-np.inf,
        nms_iou=1.0, score_sigma=sigma,
    )  # fmt: skip
    for label in (1, 2):
        reference = ndimage.gaussian_filter(
            maps[label - 1].astype(np.float64), sigma, mode="nearest"
        )
        mine = sorted((d for d in found if d.label == label), key=lambda d: centre_pixel(d.box))
        peaks = local_maxima(reference.astype(np.float32), 3, -np.inf)
        assert len(mine) > 5
        assert [centre_pixel(d.box) for d in mine] == sorted(map(tuple, peaks.tolist()))
        at_peaks = [reference[centre_pixel(d.box)] for d in mine]
        np.testing.assert_allclose([d.score for d in mine], at_peaks, rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="score_sigma"):
        detect(image, dictionary, model, BOX_SIZES, score_sigma=-1.0)
    with pytest.raises(ValueError, match="score_sigma"):
        DetectionSettings(score_sigma=float("nan"))


def test_mirror_averaged_maps_are_the_mean_with_the_mirrors_map_and_symmetric(trained):
    """``mirror_averaged`` is ``(F(I) + mirror(F(mirror(I)))) / 2``, so the map of the
    mirrored image is the mirror of the map; the plain map is not (the toy model was
    trained on unmirrored textures)."""
    textures, dictionary, model = trained
    image, _, _ = _scene(np.random.default_rng(4), textures, ((1, 50, 90), (2, 12, 20)))
    mirror = np.ascontiguousarray(image[:, ::-1])
    plain, of_mirror = score_maps(image, dictionary, model), score_maps(mirror, dictionary, model)
    averaged = mirror_averaged(image, dictionary, model)
    np.testing.assert_allclose(averaged, (plain + of_mirror[:, :, ::-1]) / 2, rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        mirror_averaged(mirror, dictionary, model), averaged[:, :, ::-1], rtol=0, atol=1e-5
    )
    assert np.abs(of_mirror - plain[:, :, ::-1]).max() > 1.0


def test_detect_with_mirror_average_is_mirror_equivariant(trained):
    """On the mirrored image a mirror-averaged detector finds the mirrored boxes with the
    same scores, at every level (150 px and 75 px wide levels: the area resize of a
    mirrored image is the mirrored resize). (The toy's random textures are not mirror
    symmetric as furniture is; test_training's detector finds objects with it.)"""
    textures, dictionary, model = trained
    image, _, _ = _scene(np.random.default_rng(5), textures, ((1, 50, 90), (2, 12, 20)))
    width = image.shape[1]
    options = dict(scales=(1.0, 0.5), threshold=-3.0, mirror_average=True)
    found = detect(image, dictionary, model, BOX_SIZES, **options)
    mirrored = detect(np.ascontiguousarray(image[:, ::-1]), dictionary, model, BOX_SIZES, **options)

    def by_box(detections, mirror):
        out = {}
        for d in detections:
            x0, y0, x1, y1 = d.box
            box = (width - x1, y0, width - x0, y1) if mirror else (x0, y0, x1, y1)
            out[(d.label, d.scale, *np.round(box, 6))] = d.score
        return out

    expected, got = by_box(found, mirror=True), by_box(mirrored, mirror=False)
    assert len(expected) > 2 and got.keys() == expected.keys()
    np.testing.assert_allclose([got[k] for k in expected], list(expected.values()), atol=1e-4)
