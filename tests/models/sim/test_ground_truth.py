import numpy as np
import pytest

from models.sim.ground_truth import instance_boxes, labelme_document, view_index


def test_boxes_are_the_visible_extent():
    image = np.full((10, 12), -1, dtype=np.int32)
    image[2:5, 3:9] = 4
    image[7, 0] = 4  # a stray pixel of the same instance widens its box
    image[6:9, 10:12] = 2
    boxes = instance_boxes(image, [2, 4, 7])
    assert boxes == {4: [0, 2, 9, 8], 2: [10, 6, 12, 9]}  # 7 has no pixel


@pytest.mark.parametrize("n_views", [2, 4, 6, 12])
def test_rotating_an_object_by_90_degrees_moves_the_view_by_a_quarter(n_views):
    sensor, position = (0.0, 0.0), (3.0, 1.0)
    facing = np.arctan2(-1.0, -3.0)  # front pointing at the sensor
    assert view_index(facing, position, sensor, n_views) == 0
    if n_views % 4 == 0:
        turned = view_index(facing + np.pi / 2, position, sensor, n_views)
        assert turned == n_views // 4
        assert view_index(facing - np.pi / 2, position, sensor, n_views) == 3 * n_views // 4
    assert view_index(facing + np.pi, position, sensor, n_views) == n_views // 2


def test_view_sectors_are_centred():
    # 12 views: 14 deg off the sensor is still view 0, 16 deg is view 1.
    assert view_index(np.deg2rad(180 + 14), (1, 0), (0, 0), 12) == 0
    assert view_index(np.deg2rad(180 + 16), (1, 0), (0, 0), 12) == 1


def test_labelme_rectangle_document():
    doc = labelme_document(
        [{"label": "chair", "box": [1, 2, 30, 40], "view": 3}], 361, 400, "s.png"
    )
    shape = doc["shapes"][0]
    assert shape["points"] == [[1.0, 2.0], [30.0, 40.0]]
    assert shape["shape_type"] == "rectangle" and shape["description"] == "view=3"
    assert (doc["imageHeight"], doc["imageWidth"]) == (361, 400)
