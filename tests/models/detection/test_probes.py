"""Metric probes: the height above the floor and depth steps at fixed offsets of the
normalised window, read from an image's metric channels (models.detection.fragments)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from models.detection.fragments import (
    DEPTH_STEP_LIMIT_M,
    DEPTH_STEP_PROBE,
    FRAGMENT,
    HEIGHT_PROBE,
    PROBE_COLS,
    PROBE_ROWS,
    SPATIAL_FILTERS,
    FragmentDictionary,
    feature_maps,
    features_at,
    fragment_response,
    metric_probes,
    sample_fragments,
    training_examples,
)
from models.detection.height_gate import Floor
from models.detection.hough import score_maps
from models.detection.images import HEIGHT_UNKNOWN_M, height_image
from models.detection.jointboost import JointBoostClassifier

N_FILTERS = len(SPATIAL_FILTERS)


def _probes(kinds, channels, offsets, n_channels=3) -> FragmentDictionary:
    n = len(kinds)
    return FragmentDictionary(
        patches=np.zeros((n, 1, 1), dtype=np.float32),
        sizes=np.ones(n, dtype=np.int64),
        filter_index=np.asarray(channels, dtype=np.int64) * N_FILTERS,
        offset=np.asarray(offsets, dtype=np.int64).reshape(n, 2),
        source_class=np.zeros(n, dtype=np.int64),
        n_channels=n_channels,
        kind=np.asarray(kinds, dtype=np.int64),
    )


def test_probes_read_the_channel_at_their_offset_by_hand():
    # A 3 x 4 image: channel 1 depth (0 = no return), channel 2 height above the floor.
    depth = np.array([[3.0, 3.5, 6.0, 0.0], [1.0, 3.0, 2.5, 3.0], [0.0, 3.2, 3.0, 3.0]])
    height = np.array([[1.2, 1.1, 1.0, -1.0], [0.6, 0.5, 0.4, 0.3], [-1.0, 0.1, 0.0, 0.05]])
    image = np.stack([np.zeros_like(depth), depth, height], -1).astype(np.float32)
    offsets = [(0, 1), (-1, 0), (-1, 1), (-1, 2), (0, -1), (1, -1), (0, 3), (-1, 0), (5, 0)]
    kinds = [DEPTH_STEP_PROBE] * 7 + [HEIGHT_PROBE] * 2
    dictionary = _probes(kinds, [1] * 7 + [2] * 2, offsets)
    centre = np.array([[1, 1]])  # depth 3.0
    got = features_at(image, dictionary, centre)[0]
    expected = [
        2.5 - 3.0,  # (1, 2): half a metre nearer
        3.5 - 3.0,  # (0, 1)
        DEPTH_STEP_LIMIT_M,  # (0, 2): 6.0 - 3.0, clipped
        DEPTH_STEP_LIMIT_M,  # (0, 3): no return reads as "farther"
        -DEPTH_STEP_LIMIT_M,  # (1, 0): 1.0 - 3.0, exactly at the limit
        DEPTH_STEP_LIMIT_M,  # (2, 0): no return
        DEPTH_STEP_LIMIT_M,  # (1, 4) lies beyond the image: as no return
        1.1,  # the height at (0, 1)
        HEIGHT_UNKNOWN_M,  # (6, 1) lies beyond the image: unknown
    ]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    # A centre without a return knows no step: 0 (but the height probes still read,
    # and beyond the image is beyond the image).
    hole = features_at(image, dictionary, np.array([[2, 0]]))[0]
    limit = DEPTH_STEP_LIMIT_M
    np.testing.assert_array_equal(hole[:7], [0, 0, 0, 0, limit, limit, 0])
    np.testing.assert_allclose(hole[7:], [0.6, HEIGHT_UNKNOWN_M], atol=1e-6)


def _metric_image(rng, shape=(40, 70)) -> np.ndarray:
    """BA-like noise, a depth with holes and steps, heights with the unknown value."""
    depth = rng.uniform(0.5, 8.0, shape).astype(np.float32)
    depth[rng.random(shape) < 0.1] = 0.0
    height = rng.uniform(-0.1, 2.5, shape).astype(np.float32)
    height[depth == 0] = HEIGHT_UNKNOWN_M
    ba = rng.uniform(0, np.pi, shape).astype(np.float32)
    return np.stack([ba, depth, height], -1)


def test_probe_maps_equal_probe_features_everywhere():
    rng = np.random.default_rng(0)
    image = _metric_image(rng)
    dictionary = metric_probes(3, height_channel=2, depth_channel=1)
    maps = feature_maps(image, dictionary)
    rows, cols = np.indices(image.shape[:2])
    points = np.stack([rows.ravel(), cols.ravel()], 1)
    np.testing.assert_array_equal(
        maps[:, rows.ravel(), cols.ravel()].T, features_at(image, dictionary, points)
    )
    for j in (0, len(dictionary) - 1):
        np.testing.assert_array_equal(fragment_response(image, dictionary, j), maps[j])


def test_the_probe_grid():
    dictionary = metric_probes(3, height_channel=2, depth_channel=1)
    n_grid = len(PROBE_ROWS) * len(PROBE_COLS)
    height = dictionary.kind == HEIGHT_PROBE
    step = dictionary.kind == DEPTH_STEP_PROBE
    assert height.sum() == n_grid and step.sum() == n_grid - 1  # no step at the centre
    assert len(dictionary) == dictionary.n_probes == 2 * n_grid - 1
    np.testing.assert_array_equal(dictionary.filter_index[height] // N_FILTERS, 2)
    np.testing.assert_array_equal(dictionary.filter_index[step] // N_FILTERS, 1)
    assert not np.any(np.all(dictionary.offset[step] == 0, axis=1))
    assert set(map(tuple, dictionary.offset[height])) == {
        (r, c) for r in PROBE_ROWS for c in PROBE_COLS
    }
    assert metric_probes(2, depth_channel=1).n_probes == n_grid - 1
    with pytest.raises(ValueError, match="need a height or a depth channel"):
        metric_probes(1)
    with pytest.raises(ValueError, match="probe channel 2 not in 0..1"):
        metric_probes(2, height_channel=2)


def _windows(rng, n=6):
    return [_metric_image(rng, (28, 40)) for _ in range(n)], np.arange(n) % 2 + 1


def test_probes_join_fragments_and_round_trip():
    rng = np.random.default_rng(1)
    windows, classes = _windows(rng)
    fragments = sample_fragments(windows, classes, 30, rng, channels=[0, 1])
    assert "kind" not in fragments.to_arrays()  # archives without probes keep their members
    joined = FragmentDictionary.concatenated([fragments, metric_probes(3, 2, 1)])
    assert len(joined) == 30 + joined.n_probes and joined.n_probes == 97
    np.testing.assert_array_equal(joined.kind[:30], FRAGMENT)
    loaded = FragmentDictionary.from_arrays(joined.to_arrays())
    for name in ("patches", "sizes", "filter_index", "offset", "source_class", "kind"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(joined, name))
    picked = joined.subset([3, 40, 7, 100])
    np.testing.assert_array_equal(picked.kind, joined.kind[[3, 40, 7, 100]])
    image = _metric_image(rng)
    points = np.array([[0, 0], [20, 35], [39, 69]])
    np.testing.assert_array_equal(
        features_at(image, picked, points), features_at(image, joined, points)[:, [3, 40, 7, 100]]
    )
    with pytest.raises(ValueError, match="a probe's size must be 1"):
        FragmentDictionary.from_arrays({**joined.to_arrays(), "kind": np.ones(len(joined))})


def test_fragments_are_cut_from_the_given_channels_only():
    rng = np.random.default_rng(2)
    windows = []
    for _ in range(6):
        depth = rng.uniform(0.5, 8.0, (28, 40)).astype(np.float32)
        ba = rng.uniform(0, np.pi, (28, 40)).astype(np.float32)
        height = rng.uniform(-0.1, 2.5, (28, 40)).astype(np.float32)
        windows.append(np.stack([ba, depth, height], -1))
    classes = np.arange(6) % 2 + 1
    appearance = sample_fragments(windows, classes, 200, np.random.default_rng(3), channels=[0, 1])
    assert set((appearance.filter_index // N_FILTERS).tolist()) == {0, 1}
    # All channels by default, drawn exactly as the code before the channels existed
    # (commit f4fa3bc) drew them from the same generator: old seeds keep their detectors.
    every = sample_fragments(windows, classes, 12, np.random.default_rng(4))
    assert every.filter_index.tolist() == [13, 1, 9, 13, 0, 11, 10, 2, 6, 2, 12, 5]
    assert every.sizes.tolist() == [17, 21, 11, 9, 11, 13, 21, 21, 11, 17, 13, 21]
    assert every.offset.tolist() == [
        [0, 9], [-1, 1], [4, 2], [-6, 1], [-1, 11], [6, 12],
        [2, 1], [-1, 1], [7, -9], [0, -1], [0, -4], [-2, -5],
    ]  # fmt: skip
    named = sample_fragments(windows, classes, 12, np.random.default_rng(4), channels=[0, 1, 2])
    np.testing.assert_array_equal(every.patches, named.patches)
    with pytest.raises(ValueError, match="fragment channels \\[3\\] not in 0..2"):
        sample_fragments(windows, classes, 5, rng, channels=[3])


def _scene(rng, shape=(90, 130)):
    """A wall 4 m away, boxes 2 m away standing on the floor; heights rise up the image."""
    image = _metric_image(rng, shape)
    image[..., 1] = 4.0
    image[..., 2] = np.linspace(2.0, 0.0, shape[0])[:, None]
    boxes, labels = [], []
    for label, (row, col) in ((1, (40, 10)), (2, (30, 70))):
        h, w = (28, 28) if label == 1 else (28, 56)
        row = row + int(rng.integers(-5, 6))
        image[row : row + h, col : col + w, 1] = 2.0 + 0.3 * label
        boxes.append([col, row, col + w, row + h])
        labels.append(label)
    return image, np.array(boxes, dtype=np.float64), np.array(labels)


def _trained_with_probes(rng, mask_radius=0, n_rounds=40):
    """A dictionary of fragments and probes and JointBoost fitted on it, on scenes where
    fragments, heights and depth steps all help (its rounds use all three kinds)."""
    scenes = [_scene(rng) for _ in range(4)]
    windows = [s[0][int(b[1]) : int(b[3]), int(b[0]) : int(b[2])] for s in scenes for b in s[1]]
    classes = [label for s in scenes for label in s[2]]
    fragments = sample_fragments(windows, classes, 40, rng, channels=[0, 1])
    probes = metric_probes(3, 2, 1)
    dictionary = FragmentDictionary.concatenated([fragments, probes])
    dictionary = FragmentDictionary.from_arrays(
        {**dictionary.to_arrays(), "mask_radius": mask_radius}
    )
    X, y = training_examples(
        [s[0] for s in scenes], [s[1] for s in scenes], [s[2] for s in scenes], dictionary, rng=rng
    )
    model = JointBoostClassifier(n_rounds=n_rounds, n_thresholds=32).fit(X, y)
    return dictionary, model


@pytest.mark.parametrize("mask_radius", [0, 1])
def test_score_maps_with_probes_equal_the_decision_function(mask_radius):
    # With a vote mask the fragments' votes are averaged over it and the probes are not,
    # in both computations.
    rng = np.random.default_rng(5)
    dictionary, model = _trained_with_probes(rng, mask_radius)
    # Its rounds use fragments, height and depth step probes.
    assert set(dictionary.kind[model.features_].tolist()) == {
        FRAGMENT,
        HEIGHT_PROBE,
        DEPTH_STEP_PROBE,
    }
    image, _, _ = _scene(rng)
    maps = score_maps(image, dictionary, model)
    points = np.stack([rng.integers(0, 90, 300), rng.integers(0, 130, 300)], 1)
    points = np.concatenate([points, [[0, 0], [89, 129], [0, 129], [89, 0]]])
    expected = model.decision_function(features_at(image, dictionary, points))
    np.testing.assert_allclose(maps[:, points[:, 0], points[:, 1]].T, expected, atol=1e-5)


def test_an_ensemble_with_probes_scores_the_mean_of_its_members():
    rng = np.random.default_rng(8)
    members = [_trained_with_probes(rng, n_rounds=15) for _ in range(2)]
    dictionary = FragmentDictionary.concatenated([d for d, _ in members])
    model = JointBoostClassifier.averaged([m for _, m in members])
    image, _, _ = _scene(rng)
    expected = np.mean([score_maps(image, d, m) for d, m in members], axis=0)
    np.testing.assert_allclose(score_maps(image, dictionary, model), expected, atol=1e-5)


def test_probe_rounds_compare_exactly_at_any_threshold():
    # Thresholds at exact probe values and their float32 neighbours, where a stump's
    # comparison flips: score_maps must compare the value itself, not a vote.
    rng = np.random.default_rng(6)
    image = _metric_image(rng)
    dictionary = FragmentDictionary.concatenated(
        [sample_fragments(*_windows(rng), 10, rng, channels=[0, 1]), metric_probes(3, 2, 1)]
    )
    maps = feature_maps(image, dictionary).astype(np.float64)
    n_rounds, n_classes = 90, 2
    features = rng.integers(0, len(dictionary), n_rounds)
    picked = maps[features, rng.integers(0, 40, n_rounds), rng.integers(0, 70, n_rounds)]
    thresholds = np.concatenate(
        [
            picked[:30],
            np.nextafter(picked[30:60].astype(np.float32), np.float32(-np.inf)),
            np.nextafter(picked[60:].astype(np.float32), np.float32(np.inf)),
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
    expected = np.zeros((n_classes,) + image.shape[:2])
    for r in range(n_rounds):
        stump = np.where(maps[features[r]] > thresholds[r], model.a_[r], model.b_[r])
        for c in range(n_classes):
            expected[c] += stump if subsets[r, c] else model.k_[r, c]
    np.testing.assert_allclose(score_maps(image, dictionary, model), expected, atol=1e-4)


def test_height_image_is_the_floor_height_at_each_return():
    # A level floor 0.8 m below the sensor, beams pointing down at varied slopes.
    rng = np.random.default_rng(7)
    per_metre = rng.uniform(-0.5, 0.5, (5, 6))
    floor = Floor(per_metre, np.full(6, 0.8), np.array([0.0, 0.0, 1.0]), 0.8)
    depth = rng.uniform(1, 5, (5, 6))
    depth[1, 2] = np.nan
    got = height_image(depth, floor)
    expected = 0.8 + depth * per_metre
    expected[1, 2] = HEIGHT_UNKNOWN_M
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected, atol=1e-6)
    np.testing.assert_array_equal(height_image(depth, None), HEIGHT_UNKNOWN_M)
