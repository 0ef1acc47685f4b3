"""What a stored scan is turned into for clients: PNG images and a PLY point cloud.

Images follow the image convention of DESIGN.md: shape ``(n_beam, n_rot)``, row 0 at
the highest beam angle, columns in file order.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, StrEnum

from app.errors import NotFoundError
from models.scan.bearing_angle import Direction, bearing_angle_image
from models.scan.formats.point_cloud import points_to_bytes
from models.scan.geometry import valid_points
from models.scan.images import (
    bearing_angle_to_uint8,
    depth_image,
    depth_to_uint16_mm,
    encode_png,
    mask_image,
    reflectance_image,
    to_uint8_linear,
)
from models.scan.polar import PolarScan


class ImageKind(StrEnum):
    """Which image of a scan to render."""

    ba = "ba"  # bearing angle, [0, pi] rad mapped linearly to [0, 255]
    depth = "depth"  # range, 16-bit millimetres or 8-bit min-max for viewing
    reflectance = "reflectance"  # return intensity, percentile-clipped to [0, 255]
    mask = "mask"  # 255 where the scanner got a return, 0 elsewhere


class DepthBits(IntEnum):
    """Bit depth of the depth PNG."""

    eight = 8  # linear min-max of the valid depths to [0, 255]: for looking at
    sixteen = 16  # millimetres as uint16, 0 = no data: for measuring


@dataclass(frozen=True)
class RenderedImage:
    """An encoded PNG and, for depth and BA, the hole-filling passes it took."""

    png: bytes
    hole_fill_passes: int | None


def render_image(
    scan: PolarScan,
    kind: ImageKind,
    direction: Direction = Direction.vertical,
    fill: bool = True,
    bits: DepthBits = DepthBits.sixteen,
) -> RenderedImage:
    """One image of ``scan`` as PNG.

    ``fill`` hole-fills the depth image, and the BA image is computed on that filled
    depth (as the detector sees it). ``direction`` applies to BA only, ``bits`` to
    depth only. Raises :class:`NotFoundError` for reflectance when the scan has none.
    """
    if kind is ImageKind.mask:
        return RenderedImage(encode_png(mask_image(scan)), None)
    if kind is ImageKind.reflectance:
        reflectance = reflectance_image(scan)
        if reflectance is None:
            raise NotFoundError("this scan has no reflectance (its upload had no 'reflectance')")
        return RenderedImage(encode_png(to_uint8_linear(reflectance, 0.0, 1.0)), None)
    depth = depth_image(scan, fill=fill)
    if kind is ImageKind.ba:
        ba = bearing_angle_image(scan, direction, range_image=depth.metres)
        return RenderedImage(encode_png(bearing_angle_to_uint8(ba)), depth.hole_fill_passes)
    if bits is DepthBits.sixteen:
        pixels = depth_to_uint16_mm(depth.metres)
    else:
        pixels = to_uint8_linear(depth.metres)
    return RenderedImage(encode_png(pixels), depth.hole_fill_passes)


def points_ply(scan: PolarScan) -> bytes:
    """The scan's valid returns as a binary PLY point cloud, metres (Eq. 1)."""
    return points_to_bytes(valid_points(scan), ".ply")
