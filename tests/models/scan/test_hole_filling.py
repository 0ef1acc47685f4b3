import numpy as np
import pytest
from scipy import ndimage

from models.scan.hole_filling import fill_holes


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_valid_pixels_are_unchanged_and_every_hole_is_filled(rng, dtype):
    image = rng.uniform(1, 10, size=(40, 60)).astype(dtype)
    valid = rng.random((40, 60)) > 0.4
    valid[5:25, 10:40] = False  # a big hole needing several passes
    filled, passes = fill_holes(image, valid)
    assert filled.dtype == dtype
    np.testing.assert_array_equal(filled[valid], image[valid])
    assert np.isfinite(filled).all()
    assert passes >= 5


def test_constant_image_stays_constant(rng):
    valid = rng.random((30, 30)) > 0.7
    filled, _ = fill_holes(np.full((30, 30), 2.5), valid)
    np.testing.assert_array_equal(filled, 2.5)


def test_one_pass_is_the_median_of_valid_5x5_neighbours(rng):
    """Reference: scipy's generic_filter with nanmedian over a 5x5 window."""
    image = rng.uniform(0, 1, size=(20, 25))
    valid = rng.random((20, 25)) > 0.3
    filled, passes = fill_holes(image, valid, max_passes=1)
    assert passes == 1
    reference = ndimage.generic_filter(
        np.where(valid, image, np.nan), np.nanmedian, size=5, mode="constant", cval=np.nan
    )
    reachable = ~valid & np.isfinite(reference)
    np.testing.assert_allclose(filled[reachable], reference[reachable], rtol=1e-12)
    assert np.isnan(filled[~valid & ~reachable]).all()


def test_recursive_filling_matches_a_recursive_nanmedian_reference(rng):
    """All passes against scipy's generic_filter(nanmedian), re-run until no hole."""
    image = rng.uniform(0, 1, size=(24, 31))
    valid = rng.random((24, 31)) > 0.6
    valid[3:20, 5:25] = False  # needs several passes
    reference = np.where(valid, image, np.nan)
    reference_passes = 0
    with np.errstate(all="ignore"), pytest.warns(RuntimeWarning):  # all-NaN windows
        while np.isnan(reference).any():
            medians = ndimage.generic_filter(
                reference, np.nanmedian, size=5, mode="constant", cval=np.nan
            )
            reference = np.where(np.isnan(reference), medians, reference)
            reference_passes += 1
    filled, passes = fill_holes(image, valid)
    assert passes == reference_passes >= 4
    np.testing.assert_allclose(filled, reference, rtol=1e-12)


def test_large_hole_is_filled_without_overflow():
    image = np.full((60, 60), 3e38, dtype=np.float32)
    valid = np.zeros((60, 60), bool)
    valid[0, :2] = True
    filled, passes = fill_holes(image, valid)
    assert passes == 30 and np.isfinite(filled).all() and (filled == np.float32(3e38)).all()


def test_hand_worked_hole_with_even_count():
    # Window around the centre holds 1..24 (one hole at the centre): median = 12.5.
    image = np.zeros((5, 5))
    image.flat[:] = np.r_[1:13, 0, 13:25]
    valid = image > 0
    filled, passes = fill_holes(image, valid)
    assert passes == 1
    assert filled[2, 2] == 12.5


def test_pass_count_is_ceil_of_half_the_distance():
    valid = np.zeros((9, 9), dtype=bool)
    valid[0, 0] = True
    filled, passes = fill_holes(np.ones((9, 9)), valid)
    assert passes == 4  # Chebyshev distance 8 to the far corner, two pixels per pass
    assert np.isfinite(filled).all()


def test_max_passes_bounds_the_work():
    valid = np.zeros((9, 9), dtype=bool)
    valid[0, 0] = True
    filled, passes = fill_holes(np.ones((9, 9)), valid, max_passes=2)
    assert passes == 2
    assert np.isnan(filled[8, 8])
    assert np.isfinite(filled[4, 4])


def test_no_hole_means_no_pass_and_no_valid_pixel_is_an_error():
    _, passes = fill_holes(np.ones((3, 3)), np.ones((3, 3), bool))
    assert passes == 0
    with pytest.raises(ValueError, match="no valid pixel"):
        fill_holes(np.ones((3, 3)), np.zeros((3, 3), bool))
