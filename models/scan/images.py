"""Images made from a scan (depth, BA, reflectance, validity) and their PNG encodings.

All images are in the image layout of :mod:`models.scan.polar`: shape
``(n_beam, n_rot)``, row 0 at the highest beam angle, columns in file order.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from models.scan.bearing_angle import Direction, bearing_angle_image
from models.scan.hole_filling import fill_holes
from models.scan.polar import PolarScan

UINT16_MAX = np.iinfo(np.uint16).max


@dataclass(frozen=True)
class DepthImage:
    """A range image in metres and how it was made.

    ``metres``: float32 (n_beam, n_rot); NaN only where holes were left unfilled.
    ``hole_fill_passes``: passes of the 5x5 median filter (0 when not filled or no hole).
    """

    metres: np.ndarray
    hole_fill_passes: int


def depth_image(scan: PolarScan, fill: bool = True, max_passes: int | None = None) -> DepthImage:
    """Range image of a scan, optionally hole-filled (paper 000, section II)."""
    raw = scan.to_image(np.where(scan.valid, scan.range, np.nan)).astype(np.float32)
    if not fill:
        return DepthImage(raw, 0)
    filled, passes = fill_holes(raw, scan.to_image(scan.valid), max_passes=max_passes)
    return DepthImage(filled, passes)


def reflectance_image(
    scan: PolarScan, clip_percentiles: tuple[float, float] = (1.0, 99.0)
) -> np.ndarray | None:
    """Reflectance normalised to [0, 1], float32 (n_beam, n_rot); NaN without a return
    or with a non-finite intensity.

    Values are clipped to the given percentiles of the valid returns before scaling, so
    a few specular outliers do not flatten the image. ``None`` if the scan has none.
    """
    if scan.reflectance is None:
        return None
    present = scan.valid & np.isfinite(scan.reflectance)  # inf intensity counts as missing
    values = scan.to_image(np.where(present, scan.reflectance, np.nan))
    if not present.any():
        return values.astype(np.float32)
    low, high = np.percentile(scan.reflectance[present], clip_percentiles)
    span = high - low
    if span <= 0:
        return np.where(np.isnan(values), np.nan, 0.5).astype(np.float32)
    return np.clip((values - low) / span, 0.0, 1.0).astype(np.float32)


def mask_image(scan: PolarScan) -> np.ndarray:
    """Valid returns as uint8 (n_beam, n_rot): 255 = return, 0 = none."""
    return scan.to_image(scan.valid).astype(np.uint8) * 255


def bearing_angle_to_uint8(ba: np.ndarray) -> np.ndarray:
    """Map [0, pi] radians linearly to [0, 255] (DESIGN.md); NaN becomes 0."""
    scaled = np.nan_to_num(ba, nan=0.0) * (255.0 / np.pi)
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def depth_to_uint16_mm(metres: np.ndarray) -> np.ndarray:
    """Depth in millimetres as uint16 (the RGB-D convention); 0 = no data.

    Depths beyond 65.535 m saturate at 65535.
    """
    mm = np.rint(np.nan_to_num(metres, nan=0.0) * 1000.0)
    return np.clip(mm, 0, UINT16_MAX).astype(np.uint16)


def to_uint8_linear(values: np.ndarray, low: float | None = None, high: float | None = None):
    """Scale finite values from [low, high] (default: their min and max) to [0, 255].

    NaN becomes 0. For viewing depth or reflectance, not for measuring.
    """
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return np.zeros(values.shape, dtype=np.uint8)
    low = float(finite.min()) if low is None else low
    high = float(finite.max()) if high is None else high
    span = high - low if high > low else 1.0
    scaled = (np.nan_to_num(values, nan=low) - low) * (255.0 / span)
    out = np.clip(np.rint(scaled), 0, 255).astype(np.uint8)
    out[~np.isfinite(values)] = 0
    return out


def encode_png(image: np.ndarray) -> bytes:
    """PNG bytes of a uint8 or uint16 image of shape (rows, columns[, channels])."""
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:
        raise RuntimeError(f"OpenCV could not encode a {image.dtype} {image.shape} PNG")
    return buffer.tobytes()


@dataclass(frozen=True)
class ScanImages:
    """Every image of a scan, float and display forms, in image layout."""

    bearing_angle: np.ndarray  # float32 radians
    depth: DepthImage
    mask: np.ndarray  # uint8 0/255
    reflectance: np.ndarray | None  # float32 in [0, 1]
    direction: Direction


def render_scan_images(
    scan: PolarScan, direction: Direction | str = Direction.vertical, fill: bool = True
) -> ScanImages:
    """Depth (hole-filled unless ``fill`` is False), BA from that depth, mask, reflectance.

    With ``fill`` the BA image is computed on the filled ranges, as the paper's detector
    sees it; without, it has NaN wherever a return or its neighbour is missing.
    """
    depth = depth_image(scan, fill=fill)
    ba = bearing_angle_image(scan, direction, range_image=depth.metres)
    return ScanImages(ba, depth, mask_image(scan), reflectance_image(scan), Direction(direction))
