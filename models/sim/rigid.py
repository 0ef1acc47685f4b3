"""Rigid sensor poses: the shared arithmetic of the laser's and the camera's poses."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def rotate(points, rotation: np.ndarray) -> np.ndarray:
    """``points`` (..., 3) times ``rotation`` (3, 3) from the left. Not ``@``: BLAS
    threads fighting over 2 cores made this 30x slower under load."""
    return np.einsum("...j,ij->...i", np.asarray(points, float), rotation)


class RigidPose:
    """Mixin for a frozen pose with ``position`` (world x, y, z, metres) and a
    ``rotation()`` (3, 3) from the sensor frame to the world."""

    position: tuple[float, float, float]
    rotation: Callable[[], np.ndarray]

    def transform(self) -> np.ndarray:
        """4x4 sensor-to-world transform."""
        matrix = np.eye(4)
        matrix[:3, :3] = self.rotation()
        matrix[:3, 3] = self.position
        return matrix

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Sensor-frame points (..., 3) to the world frame, metres."""
        return rotate(points, self.rotation()) + np.asarray(self.position, float)

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) to the sensor frame, metres."""
        return rotate(np.asarray(points) - np.asarray(self.position, float), self.rotation().T)
