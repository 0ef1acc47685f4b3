import numpy as np
import pytest

from models.scan.images import (
    bearing_angle_to_uint8,
    depth_image,
    depth_to_uint16_mm,
    mask_image,
    reflectance_image,
    render_scan_images,
    to_uint8_linear,
)
from models.scan.polar import PolarScan


def scan_with_holes(rng):
    rho = rng.uniform(1, 8, (30, 20)).astype(np.float32)
    rho[rng.random(rho.shape) < 0.2] = np.nan
    return PolarScan(
        range=rho,
        theta=np.linspace(-0.5, 0.5, 20),
        phi=np.linspace(0, 1, 30),
        reflectance=rng.uniform(0, 1000, rho.shape),
    )


def test_depth_is_filled_in_image_layout(rng):
    scan = scan_with_holes(rng)
    depth = depth_image(scan)
    assert depth.metres.shape == scan.image_shape
    assert np.isfinite(depth.metres).all() and depth.hole_fill_passes >= 1
    raw = depth_image(scan, fill=False)
    valid = scan.to_image(scan.valid)
    np.testing.assert_array_equal(raw.metres[valid], depth.metres[valid])
    assert np.isnan(raw.metres[~valid]).all() and raw.hole_fill_passes == 0


def test_bearing_angle_8_bit_maps_zero_to_pi_linearly():
    ba = np.array([0.0, 0.75 * np.pi, np.pi, np.nan, np.pi / 255])
    assert bearing_angle_to_uint8(ba).tolist() == [0, 191, 255, 0, 1]  # 191.25 rounds down


def test_depth_16_bit_is_millimetres():
    metres = np.array([[0.0015, 1.2344, np.nan, 70.0]])
    assert depth_to_uint16_mm(metres).tolist() == [[2, 1234, 0, 65535]]


def test_reflectance_is_normalised_with_percentile_clipping(rng):
    scan = scan_with_holes(rng)
    image = reflectance_image(scan, clip_percentiles=(0, 100))
    finite = image[np.isfinite(image)]
    assert finite.min() == 0.0 and finite.max() == 1.0
    valid = scan.to_image(scan.valid)
    assert np.isnan(image[~valid]).all()
    # With clipping, 1% of the returns on each side saturate.
    clipped = reflectance_image(scan)
    assert 0.005 < np.mean(clipped[valid] == 1.0) < 0.02
    assert reflectance_image(PolarScan(range=np.ones((2, 2)), theta=[0, 1], phi=[0, 1])) is None


def test_non_finite_reflectance_is_missing_not_contagious():
    reflectance = np.arange(12.0).reshape(4, 3)
    reflectance[1, 1] = np.inf
    scan = PolarScan(
        range=np.ones((4, 3)), theta=[0, 0.1, 0.2], phi=[0, 0.1, 0.2, 0.3], reflectance=reflectance
    )
    image = reflectance_image(scan, clip_percentiles=(0, 100))
    assert np.isnan(image).sum() == 1
    assert np.nanmax(image) == 1.0 and np.nanmin(image) == 0.0
    all_nan = PolarScan(
        range=np.ones((2, 2)), theta=[0, 1], phi=[0, 1], reflectance=np.full((2, 2), np.nan)
    )
    assert np.isnan(reflectance_image(all_nan)).all()


def test_linear_8_bit_and_mask():
    assert to_uint8_linear(np.array([1.0, 2.0, 3.0, np.nan])).tolist() == [0, 128, 255, 0]
    scan = PolarScan(range=np.array([[1.0, 0.0]]), theta=[0.0, 0.1], phi=[0.0])
    assert mask_image(scan).tolist() == [[0], [255]]  # theta 0.1 (no return) on top


@pytest.mark.parametrize("fill", [True, False])
def test_render_bundle_is_consistent(rng, fill):
    scan = scan_with_holes(rng)
    images = render_scan_images(scan, "horizontal", fill=fill)
    assert images.bearing_angle.shape == images.mask.shape == scan.image_shape
    assert images.direction.value == "horizontal"
    assert np.isfinite(images.bearing_angle[:, 1:]).all() == fill
