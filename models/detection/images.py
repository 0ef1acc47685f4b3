"""The image a scan detector sees: bearing-angle (BA), depth, or both as two channels.

Paper 000 detects on BA images and compares them with depth images (Section III-E).
``bearing_angle+depth`` is our addition: a two-channel ``(H, W, 2)`` image, BA radians
in channel 0 and depth metres in channel 1, from which the fragment dictionary cuts
fragments of either channel (``models.detection.fragments``), so JointBoost chooses per
round which image describes a part best. On the simulated scans it is clearly better
than BA, and than depth on whole scans (docs/DETECTION.md, "BA and depth together").
"""

from __future__ import annotations

import numpy as np

from models.scan.images import render_scan_images

#: Image kinds and the channels each has, in channel order.
IMAGE_CHANNELS: dict[str, tuple[str, ...]] = {
    "bearing_angle": ("bearing_angle",),
    "depth": ("depth",),
    "bearing_angle+depth": ("bearing_angle", "depth"),
}
IMAGE_KINDS = tuple(IMAGE_CHANNELS)


def _channels_of(kind: str) -> tuple[str, ...]:
    if kind not in IMAGE_CHANNELS:
        raise ValueError(f"unknown image kind {kind!r}; expected one of {IMAGE_KINDS}")
    return IMAGE_CHANNELS[kind]


def n_channels(kind: str) -> int:
    """How many channels an image of ``kind`` has (1 or 2)."""
    return len(_channels_of(kind))


def image_channels(image: np.ndarray) -> int:
    """1 for an ``(H, W)`` image, ``C`` for an ``(H, W, C)`` one."""
    return 1 if np.ndim(image) == 2 else int(np.shape(image)[2])


def detection_images(scan, kind: str = "bearing_angle") -> tuple[np.ndarray, np.ndarray]:
    """The float32 image a detector of ``kind`` sees, in image layout, holes filled
    (``render_scan_images``), NaN left (no return in a whole region) set to 0: ``(H, W)``
    BA radians or depth metres, or ``(H, W, 2)`` both; and the hole-filled depth in metres
    ``(H, W)`` (NaN kept) for the gates."""
    channels = _channels_of(kind)
    images = render_scan_images(scan)
    depth = np.asarray(images.depth.metres, dtype=np.float32)
    planes = {"bearing_angle": images.bearing_angle, "depth": depth}
    if len(channels) == 1:
        image = planes[channels[0]]
    else:
        image = np.stack([np.asarray(planes[name], dtype=np.float32) for name in channels], -1)
    return np.nan_to_num(np.asarray(image, dtype=np.float32), nan=0.0), depth
