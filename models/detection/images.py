"""The image a scan detector sees: bearing-angle (BA), depth, or both as two channels.

Paper 000 detects on BA images and compares them with depth images (Section III-E).
``bearing_angle+depth`` is our addition: a two-channel ``(H, W, 2)`` image, BA radians
in channel 0 and depth metres in channel 1, from which the fragment dictionary cuts
fragments of either channel (``models.detection.fragments``), so JointBoost chooses per
round which image describes a part best. On the simulated scans it is clearly better
than BA, and than depth on whole scans (docs/DETECTION.md, "BA and depth together").
``bearing_angle+depth+height`` adds a third channel, every pixel's height above the
scan's floor in metres (:mod:`models.detection.height_gate`), read by the metric probes
of ``models.detection.fragments`` (docs/DETECTION.md, "Metric probes").
"""

from __future__ import annotations

import numpy as np

from models.detection.height_gate import scan_floor
from models.scan.images import render_scan_images

#: Image kinds and the channels each has, in channel order.
IMAGE_CHANNELS: dict[str, tuple[str, ...]] = {
    "bearing_angle": ("bearing_angle",),
    "depth": ("depth",),
    "bearing_angle+depth": ("bearing_angle", "depth"),
    "bearing_angle+depth+height": ("bearing_angle", "depth", "height"),
}
IMAGE_KINDS = tuple(IMAGE_CHANNELS)

#: The channels fragments (NCC) are cut from; the others are there for the probes.
APPEARANCE_CHANNELS = ("bearing_angle", "depth")

#: Height channel value (m) where the height is unknown: no return, or no floor found.
#: Below every floor-standing surface, so a height probe reads it as "nothing here".
HEIGHT_UNKNOWN_M = -1.0


def channel_names(kind: str) -> tuple[str, ...]:
    """The names of ``kind``'s channels, in channel order."""
    if kind not in IMAGE_CHANNELS:
        raise ValueError(f"unknown image kind {kind!r}; expected one of {IMAGE_KINDS}")
    return IMAGE_CHANNELS[kind]


def n_channels(kind: str) -> int:
    """How many channels an image of ``kind`` has (1 to 3)."""
    return len(channel_names(kind))


def image_channels(image: np.ndarray) -> int:
    """1 for an ``(H, W)`` image, ``C`` for an ``(H, W, C)`` one."""
    return 1 if np.ndim(image) == 2 else int(np.shape(image)[2])


def channel_indices(kind: str, names) -> list[int]:
    """The indices of ``kind``'s channels that are among ``names``, in channel order."""
    return [i for i, name in enumerate(channel_names(kind)) if name in names]


def height_image(depth: np.ndarray, floor) -> np.ndarray:
    """float32 ``(H, W)``: each pixel's height above ``floor`` (a
    :class:`~models.detection.height_gate.Floor`, or None) in metres at its ``depth``
    (metres, NaN: no return); :data:`HEIGHT_UNKNOWN_M` where there is no return or no
    floor."""
    depth = np.asarray(depth, dtype=np.float64)
    out = np.full(depth.shape, HEIGHT_UNKNOWN_M, dtype=np.float32)
    if floor is None:
        return out
    rows, cols = np.nonzero(np.isfinite(depth))
    out[rows, cols] = floor.heights(rows, cols, depth[rows, cols])
    return out


def detection_images(
    scan, kind: str = "bearing_angle", floor="fit"
) -> tuple[np.ndarray, np.ndarray]:
    """The float32 image a detector of ``kind`` sees, in image layout, holes filled
    (``render_scan_images``), NaN left (no return in a whole region) set to 0: ``(H, W)``
    BA radians or depth metres, or ``(H, W, C)`` channels of them (and of the height
    above ``floor``, :func:`height_image`: a :class:`~models.detection.height_gate.Floor`,
    None where the scan's floor was not found, or ``"fit"`` to fit it here, ~50 ms); and
    the hole-filled depth in metres ``(H, W)`` (NaN kept) for the gates."""
    channels = channel_names(kind)
    images = render_scan_images(scan)
    depth = np.asarray(images.depth.metres, dtype=np.float32)
    planes = {"bearing_angle": images.bearing_angle, "depth": depth}
    if "height" in channels:
        planes["height"] = height_image(depth, scan_floor(scan) if floor == "fit" else floor)
    if len(channels) == 1:
        image = planes[channels[0]]
    else:
        image = np.stack([np.asarray(planes[name], dtype=np.float32) for name in channels], -1)
    return np.nan_to_num(np.asarray(image, dtype=np.float32), nan=0.0), depth
