"""Shared checks of the simulator tests."""

import numpy as np
import pytest


@pytest.fixture
def inside_box():
    """``inside_box(points, obj, tolerance)``: which world points (..., 3) lie within an
    axis-aligned placed object's box (yaw 0), metres."""

    def check(points: np.ndarray, obj, tolerance: float = 1e-4) -> np.ndarray:
        (x, y, z), (length, width, height) = obj.position, obj.extent
        return (
            (np.abs(points[..., 0] - x) <= length / 2 + tolerance)
            & (np.abs(points[..., 1] - y) <= width / 2 + tolerance)
            & (points[..., 2] >= z - tolerance)
            & (points[..., 2] <= z + height + tolerance)
        )

    return check
