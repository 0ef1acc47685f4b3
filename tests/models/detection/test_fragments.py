"""Fragment features, Eq. (6) of paper 000: checked against an independent computation
(scipy filter + cv2.matchTemplate + cube + shift), and for self-consistency."""

from __future__ import annotations

import dataclasses
import io

import cv2
import numpy as np
import pytest
from scipy import ndimage

from models.detection.fragments import (
    SPATIAL_FILTERS,
    FragmentDictionary,
    apply_filter,
    centre_pixel,
    feature_maps,
    features_at,
    fragment_response,
    iter_feature_maps,
    sample_fragments,
    training_examples,
    vote_thresholds,
)
from models.scan.resample import scale_to_fit


def textured(rng: np.random.Generator, n_rows: int, n_cols: int) -> np.ndarray:
    """Smooth random texture in about [0, pi], like a BA image."""
    noise = rng.random((n_rows, n_cols)).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), 1.5)
    smooth = (smooth - smooth.min()) / (smooth.max() - smooth.min())
    return (smooth * np.pi).astype(np.float32)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20070)


@pytest.fixture
def dictionary(rng) -> FragmentDictionary:
    windows = [
        textured(rng, int(rng.integers(12, 29)), int(rng.integers(20, 57))) for _ in range(12)
    ]
    return sample_fragments(windows, rng.integers(1, 5, len(windows)), 120, rng)


def reference_response(image: np.ndarray, dictionary: FragmentDictionary, j: int) -> np.ndarray:
    """Eq. (6) written out independently of the module."""
    kernel = SPATIAL_FILTERS[int(dictionary.filter_index[j])][1].astype(np.float64)
    filtered = np.abs(ndimage.correlate(image.astype(np.float64), kernel, mode="nearest"))
    size = int(dictionary.sizes[j])
    fragment = dictionary.patches[j, :size, :size]
    valid = cv2.matchTemplate(filtered.astype(np.float32), fragment, cv2.TM_CCOEFF_NORMED)
    half = size // 2
    ncc = np.zeros(image.shape)
    ncc[half : half + valid.shape[0], half : half + valid.shape[1]] = valid
    cubed = ncc**3
    out = np.zeros(image.shape)
    dr, dc = dictionary.offset[j]
    for r in range(image.shape[0]):
        for c in range(image.shape[1]):
            if 0 <= r + dr < image.shape[0] and 0 <= c + dc < image.shape[1]:
                out[r, c] = cubed[r + dr, c + dc]
    return out


def direct_ncc(filtered: np.ndarray, fragment: np.ndarray, row: int, col: int) -> float:
    """Textbook NCC of the fragment centred at (row, col)."""
    half = fragment.shape[0] // 2
    patch = filtered[row - half : row + half + 1, col - half : col + half + 1].astype(np.float64)
    a = patch - patch.mean()
    b = fragment.astype(np.float64) - fragment.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def test_delta_filter_leaves_the_image(rng):
    image = textured(rng, 20, 30)
    np.testing.assert_array_equal(apply_filter(image, 0), image)
    np.testing.assert_array_equal(apply_filter(-image, 0), image)  # absolute value


@pytest.mark.parametrize("index", range(1, len(SPATIAL_FILTERS)))
def test_filters_of_a_constant(index):
    constant = np.full((9, 11), 2.5, dtype=np.float32)
    out = apply_filter(constant, index)
    assert out.dtype == np.float32 and out.shape == constant.shape
    expected = 2.5 if SPATIAL_FILTERS[index][0] == "box" else 0.0
    np.testing.assert_allclose(out, expected, atol=1e-6)


def test_derivative_filters_see_their_edges():
    ramp_cols = np.tile(np.arange(10, dtype=np.float32), (8, 1))  # changes along columns
    names = [name for name, _ in SPATIAL_FILTERS]
    assert np.all(apply_filter(ramp_cols, names.index("sobel_col"))[1:-1, 1:-1] == 8)
    assert np.all(apply_filter(ramp_cols, names.index("sobel_row")) == 0)
    assert np.all(apply_filter(ramp_cols, names.index("laplacian"))[:, 1:-1] == 0)
    with pytest.raises(ValueError):
        apply_filter(ramp_cols, len(SPATIAL_FILTERS))


def test_fragment_response_matches_independent_computation(rng, dictionary):
    image = textured(rng, 40, 52)
    for j in rng.choice(len(dictionary), 15, replace=False):
        ours = fragment_response(image, dictionary, int(j))
        assert ours.shape == image.shape and ours.dtype == np.float32
        np.testing.assert_allclose(ours, reference_response(image, dictionary, int(j)), atol=2e-5)


@pytest.mark.parametrize("extra_rows", [0, 3])
def test_images_the_size_of_a_fragment(rng, dictionary, extra_rows):
    """One valid window (1 x 1, or 4 x 1 with 3 more rows): OpenCV's binding reads such
    small arrays as scalars, which must not leak into the window norms."""
    for j in rng.choice(len(dictionary), 6, replace=False):
        size = int(dictionary.sizes[int(j)])
        image = textured(rng, size + extra_rows, size)
        ours = fragment_response(image, dictionary, int(j))
        assert ours.shape == image.shape and ours.dtype == np.float32
        np.testing.assert_allclose(ours, reference_response(image, dictionary, int(j)), atol=2e-5)


def test_ncc_is_the_textbook_formula(rng, dictionary):
    image = textured(rng, 50, 60)
    for j in rng.choice(len(dictionary), 10, replace=False):
        j = int(j)
        filtered = apply_filter(image, int(dictionary.filter_index[j]))
        maps = fragment_response(image, dictionary, j)
        half = int(dictionary.sizes[j]) // 2
        dr, dc = (int(v) for v in dictionary.offset[j])
        for _ in range(20):
            row, col = int(rng.integers(50)), int(rng.integers(60))
            r, c = row + dr, col + dc
            inside = half <= r < 50 - half and half <= c < 60 - half
            expected = direct_ncc(filtered, dictionary.patch(j), r, c) ** 3 if inside else 0.0
            assert maps[row, col] == pytest.approx(expected, abs=2e-5)


def test_features_at_equals_sampled_maps(rng, dictionary):
    image = textured(rng, 47, 61)
    points = np.stack([rng.integers(0, 47, 60), rng.integers(0, 61, 60)], axis=1)
    points[:4] = [[0, 0], [46, 60], [0, 60], [46, 0]]  # corners: mostly zeros
    maps = feature_maps(image, dictionary)
    at = features_at(image, dictionary, points)
    assert at.shape == (60, len(dictionary)) and at.dtype == np.float32
    np.testing.assert_allclose(at, maps[:, points[:, 0], points[:, 1]].T, atol=2e-5)
    assert np.count_nonzero(at) > at.size // 4


def test_selected_indices_are_rows_of_the_full_computation(rng, dictionary):
    image = textured(rng, 36, 44)
    full = feature_maps(image, dictionary)
    indices = np.array([17, 3, 3, 99, 0, 58])
    np.testing.assert_array_equal(feature_maps(image, dictionary, indices), full[indices])
    points = np.array([[18, 22], [5, 30], [30, 4]])
    np.testing.assert_array_equal(
        features_at(image, dictionary, points, indices),
        features_at(image, dictionary, points)[:, indices],
    )
    streamed = dict(iter_feature_maps(image, dictionary, indices))
    assert sorted(streamed) == list(range(len(indices)))
    for k, index in enumerate(indices):
        np.testing.assert_array_equal(streamed[k], full[index])


def test_fragment_votes_for_the_centre_of_its_object(rng):
    image = textured(rng, 90, 110)
    box = (31, 20, 81, 45)  # x0, y0, x1, y1: 25 rows x 50 cols, fits 28 x 56 already
    window = image[box[1] : box[3], box[0] : box[2]]
    fragments = sample_fragments([window], [1], 25, rng)
    centre = centre_pixel(box)
    for j in range(len(fragments)):
        votes = fragment_response(image, fragments, j)
        assert np.unravel_index(np.argmax(votes), votes.shape) == centre
        if fragments.filter_index[j] == 0:
            assert votes[centre] == pytest.approx(1.0, abs=1e-4)
        else:  # the window was filtered with replicated borders, the image with neighbours
            assert votes[centre] > 0.8


def test_sample_fragments_cuts_from_the_filtered_window(rng):
    window = textured(rng, 28, 45)
    tiny = textured(rng, 5, 40)  # smaller than any fragment: never used
    fragments = sample_fragments([window, tiny], [2, 7], 200, rng)
    assert np.all(fragments.source_class == 2)
    assert np.all(fragments.sizes % 2 == 1)
    assert fragments.sizes.min() >= 7 and fragments.sizes.max() <= 21
    assert len(np.unique(fragments.sizes)) > 4 and len(np.unique(fragments.filter_index)) > 3
    for j in range(len(fragments)):
        half = int(fragments.sizes[j]) // 2
        row = 28 // 2 + int(fragments.offset[j, 0])
        col = 45 // 2 + int(fragments.offset[j, 1])
        filtered = apply_filter(window, int(fragments.filter_index[j]))
        cut = filtered[row - half : row + half + 1, col - half : col + half + 1]
        np.testing.assert_array_equal(cut, fragments.patch(j))
    with pytest.raises(ValueError):
        sample_fragments([tiny], [1], 3, rng)


def test_dictionary_round_trip_without_pickle(dictionary):
    buffer = io.BytesIO()
    np.savez(buffer, **dictionary.to_arrays())
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as arrays:
        loaded = FragmentDictionary.from_arrays(arrays)
    for key, value in dictionary.to_arrays().items():
        np.testing.assert_array_equal(loaded.to_arrays()[key], value)
    with pytest.raises(ValueError):
        FragmentDictionary.from_arrays({"patches": dictionary.patches})


def test_flat_images_give_zero_features_without_nan(dictionary):
    flat = np.full((40, 40), 1.3, dtype=np.float32)
    holes = flat.copy()
    holes[10:12, 5:30] = np.nan
    for image in (flat, holes):
        maps = feature_maps(image, dictionary)
        assert np.isfinite(maps).all()
    assert not feature_maps(flat, dictionary).any()
    assert not features_at(flat, dictionary, [[20, 20], [0, 39]]).any()
    with pytest.raises(ValueError):
        features_at(flat, dictionary, [[40, 0]])


def test_training_examples_positives_at_scaled_object_centres(rng):
    # The object is twice the normalised size, so the image is scaled by one half.
    image = textured(rng, 150, 200)
    boxes = np.array([[40, 30, 140, 86]])  # 56 rows x 100 cols -> factor min(0.5, 0.56)
    window, _ = scale_to_fit(image[30:86, 40:140], 28, 56)
    fragments = sample_fragments([window], [3], 60, rng)
    X, y = training_examples([image], [boxes], [[3]], fragments, n_negatives=30, rng=rng)
    assert X.shape == (31, 60) and y.tolist() == [3] + [0] * 30
    scaled = cv2.resize(image, (100, 75), interpolation=cv2.INTER_AREA)
    np.testing.assert_allclose(X[0], features_at(scaled, fragments, [[29, 45]])[0], atol=1e-6)
    # The object's own fragments recognise it at its centre, not in the background.
    assert np.median(X[0]) > 0.5
    assert np.median(X[0]) > np.quantile(np.median(X[1:], axis=1), 0.9)


def test_training_examples_negatives_avoid_every_box(rng, dictionary):
    image = textured(rng, 120, 160)
    boxes = np.array([[10, 10, 60, 40], [80, 50, 150, 100]])
    X, y = training_examples(
        [image, image], [boxes, boxes[:1]], [[1, 2], [4]], dictionary, n_negatives=12, rng=rng
    )
    assert X.shape == (3 * 13, len(dictionary))
    assert sorted(y[y > 0].tolist()) == [1, 2, 4] and np.sum(y == 0) == 36


@pytest.mark.parametrize(
    "box",
    [
        [30.0, 40.0, 77.0, 111.0],
        [0.0, 5.0, 89.0, 102.0],
        [120.5, 3.2, 139.9, 18.7],
        [5, 60, 150, 88],
    ],
)
def test_fragments_match_themselves_at_the_object_centre(box):
    """A fragment cut from an object's window votes 1 (NCC 1, cubed) at that object's
    centre pixel in the image scaled for the object, wherever the box lies."""
    from models.detection.fragments import OBJECT_WINDOW, object_window, scaled_for_object

    rng = np.random.default_rng(5)
    image = cv2.GaussianBlur(rng.random((120, 160)).astype(np.float32), (0, 0), 1.5)
    window = object_window(image, box)
    assert window.shape[0] <= OBJECT_WINDOW[0] and window.shape[1] <= OBJECT_WINDOW[1]
    assert OBJECT_WINDOW[0] in window.shape or OBJECT_WINDOW[1] in window.shape
    dictionary = sample_fragments([window], [1], 30, rng, sizes=(5, 11))
    scaled, transform = scaled_for_object(image, box)
    centre = np.clip(
        centre_pixel(transform.to_target(np.asarray(box))), 0, np.array(scaled.shape) - 1
    )
    values = features_at(scaled, dictionary, centre[None])[0]
    inside = [
        j
        for j in range(len(dictionary))
        if 0 <= centre[0] + dictionary.offset[j, 0] - dictionary.sizes[j] // 2
        and centre[0] + dictionary.offset[j, 0] + dictionary.sizes[j] // 2 < scaled.shape[0]
        and 0 <= centre[1] + dictionary.offset[j, 1] - dictionary.sizes[j] // 2
        and centre[1] + dictionary.offset[j, 1] + dictionary.sizes[j] // 2 < scaled.shape[1]
    ]
    assert len(inside) >= 10
    np.testing.assert_allclose(values[inside], 1.0, atol=1e-4)


def test_part_negatives_lie_on_objects_but_off_every_same_scale_centre():
    from models.detection.fragments import _part_points

    # Box 0 is the object being trained (30 x 30); box 1 is 3x larger (another scale);
    # box 2 has box 0's size (a would-be positive at its centre).
    boxes = np.array([[10, 10, 40, 40], [50, 0, 140, 90], [10, 60, 40, 90]], float)
    points = _part_points((100, 150), boxes, 0, 200, np.random.default_rng(3))
    assert len(points) == 200
    rows, cols = points[:, 0] + 0.5, points[:, 1] + 0.5
    in_box = [(cols >= b[0]) & (cols < b[2]) & (rows >= b[1]) & (rows < b[3]) for b in boxes]
    # Only on box 0 (off its centre) or on the other-scale box 1, never on box 2.
    assert np.all(in_box[0] | in_box[1]) and not np.any(in_box[2])
    own = in_box[0]
    assert np.all((np.abs(rows[own] - 25) > 7.5) | (np.abs(cols[own] - 25) > 7.5))
    assert own.any() and in_box[1].any()


def _with_mask(dictionary: FragmentDictionary, radius: int) -> FragmentDictionary:
    arrays = {**dictionary.to_arrays(), "mask_radius": np.array(radius)}
    return FragmentDictionary.from_arrays(arrays)


@pytest.mark.parametrize("radius", [1, 2])
def test_vote_mask_is_the_box_mean_of_the_delta_votes(rng, dictionary, radius):
    """w_j of side 2m + 1: each vote is the mean of the delta-mask votes around it,
    0 beyond the image (written out with numpy padding, not OpenCV)."""
    image = textured(rng, 41, 53)
    delta = feature_maps(image, dictionary, np.arange(30))
    side = 2 * radius + 1
    padded = np.pad(delta, ((0, 0), (radius, radius), (radius, radius)))
    expected = np.lib.stride_tricks.sliding_window_view(padded, (side, side), axis=(1, 2))
    expected = expected.mean(axis=(-2, -1))
    masked = _with_mask(dictionary, radius)
    np.testing.assert_allclose(feature_maps(image, masked, np.arange(30)), expected, atol=1e-6)
    # Point features agree with the maps, at the corners too.
    points = np.stack([rng.integers(0, 41, 40), rng.integers(0, 53, 40)], axis=1)
    points[:4] = [[0, 0], [40, 52], [0, 52], [40, 0]]
    at = features_at(image, masked, points, np.arange(30))
    np.testing.assert_allclose(at, expected[:, points[:, 0], points[:, 1]].T, atol=2e-5)


def test_vote_mask_round_trips_and_old_arrays_mean_a_delta(dictionary):
    masked = _with_mask(dictionary, 2)
    assert FragmentDictionary.from_arrays(masked.to_arrays()).mask_radius == 2
    assert masked.subset([3, 1]).mask_radius == 2
    old = {k: v for k, v in dictionary.to_arrays().items() if k != "mask_radius"}
    assert FragmentDictionary.from_arrays(old).mask_radius == 0
    with pytest.raises(ValueError, match="mask_radius"):
        _with_mask(dictionary, -1)


def test_vote_threshold_selects_exactly_the_votes_above_a_threshold(rng):
    # NCCs as float32 maps carry them: dense around the cube roots of the thresholds,
    # at +-1 and just past it (float error), and uniform.
    thresholds = np.concatenate(
        [rng.uniform(-1, 1, 300), [-1.0, 0.0, 1.0, -1.5, 1.5, 0.125, -0.125, 1e-30]]
    )
    cube_roots = np.cbrt(thresholds[np.abs(thresholds) <= 1])
    near = (cube_roots[:, None] + np.linspace(-1e-6, 1e-6, 41)[None, :]).ravel()
    edges = np.array([-1.0, 1.0, -1.0000001, 1.0000001, 1.00001, -1.00001, 0.0])
    x = np.concatenate([near, edges, rng.uniform(-1.1, 1.1, 2000)]).astype(np.float32)
    clipped = np.clip(x, np.float32(-1), np.float32(1))
    votes = clipped * clipped * clipped  # float32, as a map holds them
    on_ncc, on_votes = vote_thresholds(thresholds, raw=True), vote_thresholds(thresholds)
    for t, w, w_vote in zip(thresholds, on_ncc, on_votes, strict=True):
        np.testing.assert_array_equal(x > np.float32(w), votes.astype(np.float64) > t)
        assert np.float32(w_vote) == w_vote  # a float32, so cv2 compares exactly
        np.testing.assert_array_equal(votes > np.float32(w_vote), votes.astype(np.float64) > t)
    with pytest.raises(ValueError, match="finite"):
        vote_thresholds([0.5, np.nan], raw=True)


# Two-channel images (models.detection.images' bearing_angle+depth): a fragment of
# channel k is the one-channel fragment of image[..., k].


@pytest.fixture
def two_channel_dictionary(rng) -> FragmentDictionary:
    windows = [
        np.stack([textured(rng, 24, 40), 3.0 * textured(rng, 24, 40)], axis=-1) for _ in range(6)
    ]
    return sample_fragments(windows, rng.integers(1, 3, len(windows)), 80, rng)


def test_two_channel_fragments_are_cut_from_both_channels(rng):
    ba, depth = textured(rng, 28, 45), 2.5 + textured(rng, 28, 45)
    fragments = sample_fragments([np.stack([ba, depth], axis=-1)], [1], 200, rng)
    n_filters = len(SPATIAL_FILTERS)
    assert fragments.n_channels == 2
    channels = fragments.filter_index // n_filters
    assert set(channels.tolist()) == {0, 1} and fragments.filter_index.max() < 2 * n_filters
    for j in range(len(fragments)):
        half = int(fragments.sizes[j]) // 2
        row, col = 28 // 2 + int(fragments.offset[j, 0]), 45 // 2 + int(fragments.offset[j, 1])
        plane = (ba, depth)[channels[j]]
        filtered = apply_filter(plane, int(fragments.filter_index[j]) % n_filters)
        cut = filtered[row - half : row + half + 1, col - half : col + half + 1]
        np.testing.assert_array_equal(cut, fragments.patch(j))
    with pytest.raises(ValueError, match="channel"):
        sample_fragments([ba, np.stack([ba, depth], axis=-1)], [1, 1], 3, rng)


def test_two_channel_maps_match_matchtemplate_on_their_channel(rng, two_channel_dictionary):
    image = np.stack([textured(rng, 41, 57), 4.0 * textured(rng, 41, 57)], axis=-1)
    maps = feature_maps(image, two_channel_dictionary)
    n_filters = len(SPATIAL_FILTERS)
    for j in range(len(two_channel_dictionary)):
        channel, kernel = divmod(int(two_channel_dictionary.filter_index[j]), n_filters)
        one_channel = two_channel_dictionary.subset([j])
        one_channel = FragmentDictionary(
            one_channel.patches,
            one_channel.sizes,
            np.array([kernel]),
            one_channel.offset,
            one_channel.source_class,
        )
        expected = reference_response(image[..., channel], one_channel, 0)
        np.testing.assert_allclose(maps[j], expected, atol=2e-5)
    points = np.stack([rng.integers(0, 41, 30), rng.integers(0, 57, 30)], axis=1)
    np.testing.assert_allclose(
        features_at(image, two_channel_dictionary, points),
        maps[:, points[:, 0], points[:, 1]].T,
        atol=2e-5,
    )


def test_two_channel_maps_are_the_textbook_ncc_on_a_depth_like_channel(rng, two_channel_dictionary):
    """Channel 1 like a depth image: metres, a few cm of relief on a 5 m offset, where
    float32 correlation of the raw values loses digits (matchTemplate's own result is
    off by ~3e-4 here); against the float64 textbook NCC."""
    n_rows, n_cols = 45, 60
    image = np.stack([textured(rng, n_rows, n_cols), 5 + 0.05 * textured(rng, n_rows, n_cols)], -1)
    maps = feature_maps(image, two_channel_dictionary)
    n_filters = len(SPATIAL_FILTERS)
    depth_fragments = np.flatnonzero(two_channel_dictionary.filter_index >= n_filters)
    for j in rng.choice(depth_fragments, 10, replace=False):
        j = int(j)
        kernel = int(two_channel_dictionary.filter_index[j]) - n_filters
        filtered = apply_filter(image[..., 1], kernel)
        half = int(two_channel_dictionary.sizes[j]) // 2
        dr, dc = (int(v) for v in two_channel_dictionary.offset[j])
        for _ in range(20):
            row, col = int(rng.integers(n_rows)), int(rng.integers(n_cols))
            r, c = row + dr, col + dc
            inside = half <= r < n_rows - half and half <= c < n_cols - half
            patch = two_channel_dictionary.patch(j)
            expected = direct_ncc(filtered, patch, r, c) ** 3 if inside else 0.0
            assert maps[j, row, col] == pytest.approx(expected, abs=2e-5)


def test_a_fragment_of_a_missing_channel_is_refused(rng, two_channel_dictionary):
    with pytest.raises(ValueError, match="channel 1"):
        apply_filter(textured(rng, 20, 20), len(SPATIAL_FILTERS))
    with pytest.raises(ValueError, match="negative"):
        apply_filter(textured(rng, 20, 20), -1)
    # Only channel-0 fragments selected: still a two-channel dictionary's fragments.
    first = np.flatnonzero(two_channel_dictionary.filter_index < len(SPATIAL_FILTERS))
    for call in (feature_maps, lambda image, d, k: features_at(image, d, [[5, 5]], k)):
        with pytest.raises(ValueError, match="cut from 2-channel images"):
            call(textured(rng, 30, 30), two_channel_dictionary, first[:1])
    with pytest.raises(ValueError, match="filter_index out of range"):
        FragmentDictionary(
            two_channel_dictionary.patches,
            two_channel_dictionary.sizes,
            two_channel_dictionary.filter_index,
            two_channel_dictionary.offset,
            two_channel_dictionary.source_class,
        )


def test_two_channel_dictionary_round_trips_and_one_channel_arrays_are_unchanged(
    dictionary, two_channel_dictionary
):
    assert "n_channels" not in dictionary.to_arrays()
    arrays = two_channel_dictionary.to_arrays()
    assert int(arrays["n_channels"]) == 2
    loaded = FragmentDictionary.from_arrays(arrays)
    assert loaded.n_channels == 2 and loaded.subset([0, 1]).n_channels == 2
    np.testing.assert_array_equal(loaded.filter_index, two_channel_dictionary.filter_index)
    for stored in (np.array(1), np.array(2.7), np.array([2])):
        with pytest.raises(ValueError, match="n_channels must be a whole number above 1"):
            FragmentDictionary.from_arrays({**arrays, "n_channels": stored})


def test_concatenated_dictionaries_give_their_features_side_by_side(rng, dictionary):
    small = sample_fragments([textured(rng, 14, 20)] * 3, np.array([1, 2, 3]), 15, rng)
    joined = FragmentDictionary.concatenated([small, dictionary])
    assert len(joined) == len(small) + len(dictionary)
    image = textured(rng, 40, 52)
    points = np.stack([rng.integers(0, 40, 30), rng.integers(0, 52, 30)], axis=1)
    np.testing.assert_array_equal(
        features_at(image, joined, points),
        np.hstack([features_at(image, small, points), features_at(image, dictionary, points)]),
    )
    with pytest.raises(ValueError, match="mask_radius"):
        FragmentDictionary.concatenated([dictionary, _with_mask(dictionary, 1)])
    two = dataclasses.replace(dictionary, n_channels=2)
    with pytest.raises(ValueError, match="n_channels"):
        FragmentDictionary.concatenated([dictionary, two])
