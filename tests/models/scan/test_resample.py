import numpy as np
import pytest

from models.scan.resample import PixelTransform, crop_and_scale, scale_to_fit


def test_crop_and_scale_maps_boxes_exactly():
    image = np.zeros((200, 300), dtype=np.float32)
    image[40:80, 100:160] = 1.0  # object: box [100, 40, 160, 80]
    out, transform = crop_and_scale(image, (60, 20, 260, 180), 80, 100)  # 200x160 -> 100x80
    target = transform.to_target([100, 40, 160, 80])
    np.testing.assert_allclose(target, [20, 10, 50, 30])
    x0, y0, x1, y1 = target.astype(int)
    assert out.shape == (80, 100)
    assert (out[y0:y1, x0:x1] == 1).all()
    outside = np.ones_like(out, dtype=bool)
    outside[y0:y1, x0:x1] = False
    assert (out[outside] == 0).all()
    np.testing.assert_allclose(transform.to_source(target), [100, 40, 160, 80])


def test_round_trip_of_arbitrary_boxes(rng):
    transform = PixelTransform(13.0, 7.0, 128 / 361, 128 / 400)
    boxes = rng.uniform(0, 360, size=(20, 4))
    np.testing.assert_allclose(transform.to_source(transform.to_target(boxes)), boxes)


def test_composition_equals_applying_both():
    first, second = PixelTransform(10, 20, 0.5, 0.25), PixelTransform(3, 4, 2.0, 3.0)
    box = np.array([50.0, 60.0, 90.0, 100.0])
    np.testing.assert_allclose(
        first.then(second).to_target(box), second.to_target(first.to_target(box))
    )


def test_scale_to_fit_keeps_the_aspect_ratio():
    tall = np.ones((100, 50))
    out, transform = scale_to_fit(tall, 28, 56)
    assert out.shape == (28, 14)
    np.testing.assert_allclose(transform.to_target([0, 0, 50, 100]), [0, 0, 14, 28])
    wide = np.ones((30, 120))
    out, _ = scale_to_fit(wide, 28, 56)
    assert out.shape == (14, 56)


def test_scale_matches_opencv_pixel_centres():
    """A single bright column lands where the transform says after an upscale."""
    image = np.zeros((10, 10), dtype=np.float32)
    image[:, 4] = 1.0
    out, transform = crop_and_scale(image, None, 40, 40)
    x0, _, x1, _ = transform.to_target([4, 0, 5, 10])
    centre = (x0 + x1) / 2 - 0.5  # pixel-centre coordinate of the column's centre
    assert np.argmax(out[20]) in (int(np.floor(centre)), int(np.ceil(centre)))


def test_bad_crop_is_refused():
    with pytest.raises(ValueError, match="not inside"):
        crop_and_scale(np.zeros((10, 10)), (5, 5, 20, 8), 4, 4)
    with pytest.raises(ValueError, match="whole pixel edges"):
        crop_and_scale(np.zeros((10, 10)), (2.9, 0, 8, 8), 4, 4)
    with pytest.raises(ValueError, match="cannot resize a bool image"):
        crop_and_scale(np.zeros((10, 10), bool), None, 4, 4)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int16, np.float32, np.float64])
def test_every_resizable_dtype_keeps_its_type(dtype):
    out, _ = crop_and_scale(np.full((10, 20), 7, dtype=dtype), (0, 0, 20, 10), 5, 10)
    assert out.dtype == dtype and (out == 7).all()
