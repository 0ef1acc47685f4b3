"""Polar laser scans: the validated type, Eq. (1) geometry, images, readers/writers."""

from models.scan.bearing_angle import Direction, bearing_angle_image
from models.scan.geometry import organized_points, polar_to_cartesian, valid_points
from models.scan.polar import PolarScan, ScanValidationError

__all__ = [
    "Direction",
    "PolarScan",
    "ScanValidationError",
    "bearing_angle_image",
    "organized_points",
    "polar_to_cartesian",
    "valid_points",
]
