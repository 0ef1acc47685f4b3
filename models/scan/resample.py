"""Crop and scale images while keeping an exact map back to full-image pixels.

Paper 000 crops and scales scans to 128x128 before detection and normalises objects to
fit 28 (height) x 56 (width); detections must then be mapped back to the full image.
Boxes are ``[x0, y0, x1, y1]`` in pixel-edge coordinates (x = column, y = row, x1 and
y1 exclusive), so a box covering pixels 0..w-1 is ``[0, 0, w, h]``. Resizing maps edge
coordinate ``u`` of the output to ``u * in_size / out_size`` of the input, which is
OpenCV's own convention (pixel centres at ``(u + 0.5) * s - 0.5``), so the transform
below is exact, not approximate.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class PixelTransform:
    """``target = (source - origin) * scale`` per axis, in pixel-edge coordinates.

    ``origin_x``, ``origin_y``: top-left of the crop in source pixels.
    ``scale_x``, ``scale_y``: target pixels per source pixel.
    """

    origin_x: float
    origin_y: float
    scale_x: float
    scale_y: float

    def to_target(self, boxes: np.ndarray) -> np.ndarray:
        """Source-image boxes ``(..., 4)`` to target-image boxes (float64)."""
        boxes = np.asarray(boxes, dtype=np.float64)
        origin = np.array([self.origin_x, self.origin_y] * 2)
        return (boxes - origin) * np.array([self.scale_x, self.scale_y] * 2)

    def to_source(self, boxes: np.ndarray) -> np.ndarray:
        """Target-image boxes ``(..., 4)`` back to source-image boxes (float64)."""
        boxes = np.asarray(boxes, dtype=np.float64)
        origin = np.array([self.origin_x, self.origin_y] * 2)
        return boxes / np.array([self.scale_x, self.scale_y] * 2) + origin

    def then(self, other: PixelTransform) -> PixelTransform:
        """The transform that applies ``self`` and then ``other``."""
        return PixelTransform(
            origin_x=self.origin_x + other.origin_x / self.scale_x,
            origin_y=self.origin_y + other.origin_y / self.scale_y,
            scale_x=self.scale_x * other.scale_x,
            scale_y=self.scale_y * other.scale_y,
        )


#: The dtypes OpenCV resizes with both area and bilinear interpolation.
RESIZABLE_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)


def _resize(image: np.ndarray, height: int, width: int) -> np.ndarray:
    if image.dtype.type not in RESIZABLE_DTYPES:
        names = ", ".join(np.dtype(t).name for t in RESIZABLE_DTYPES)
        raise ValueError(f"cannot resize a {image.dtype} image; convert it to one of {names}")
    if height < 1 or width < 1:
        raise ValueError(f"output size must be positive, got {height}x{width}")
    shrinking = height <= image.shape[0] and width <= image.shape[1]
    interpolation = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return cv2.resize(image, (width, height), interpolation=interpolation)


def crop_and_scale(
    image: np.ndarray, box: tuple[int, int, int, int] | None, height: int, width: int
) -> tuple[np.ndarray, PixelTransform]:
    """Crop ``box`` (integer ``[x0, y0, x1, y1]``, default the whole image) and resize it
    to ``height`` x ``width`` (aspect ratio not kept).

    NaN pixels propagate into the output pixels they overlap; fill holes first.
    Returns the output image and the transform from source to output pixels.
    """
    n_rows, n_cols = image.shape[:2]
    if box is None:
        box = (0, 0, n_cols, n_rows)
    if len(box) != 4 or any(float(v) != int(v) for v in box):
        # Truncating a fractional box would break the exact mapping back.
        raise ValueError(f"crop box must be 4 whole pixel edges [x0, y0, x1, y1], got {box}")
    x0, y0, x1, y1 = (int(v) for v in box)
    if not (0 <= x0 < x1 <= n_cols and 0 <= y0 < y1 <= n_rows):
        raise ValueError(f"crop box {[x0, y0, x1, y1]} is not inside the {n_cols}x{n_rows} image")
    out = _resize(np.ascontiguousarray(image[y0:y1, x0:x1]), height, width)
    return out, PixelTransform(x0, y0, width / (x1 - x0), height / (y1 - y0))


def scale_to_fit(
    image: np.ndarray, max_height: int, max_width: int
) -> tuple[np.ndarray, PixelTransform]:
    """Resize keeping the aspect ratio so the image fits ``max_height`` x ``max_width``
    with one side touching (e.g. an object window into the paper's 28 x 56).

    The output size is rounded to whole pixels; the transform records the exact scale
    per axis that was applied, so boxes map back without drift.
    """
    n_rows, n_cols = image.shape[:2]
    factor = min(max_height / n_rows, max_width / n_cols)
    height = min(max_height, max(1, round(n_rows * factor)))
    width = min(max_width, max(1, round(n_cols * factor)))
    return crop_and_scale(image, None, height, width)
