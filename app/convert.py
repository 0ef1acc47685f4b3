"""``scandet convert``: one scan file in, its images and points out as files."""

from __future__ import annotations

from io import BytesIO
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic
from models.scan.formats import read_scan
from models.scan.formats.point_cloud import write_points
from models.scan.geometry import valid_points
from models.scan.images import (
    bearing_angle_to_uint8,
    depth_to_uint16_mm,
    encode_png,
    render_scan_images,
    to_uint8_linear,
)


def _write_npy(path: Path, array: np.ndarray) -> None:
    buffer = BytesIO()
    np.save(buffer, array, allow_pickle=False)
    write_bytes_atomic(path, buffer.getvalue())


def convert_scan(
    scan_path: Path,
    out_dir: Path,
    direction: str = "vertical",
    fill: bool = True,
    reader_options: dict | None = None,
) -> dict:
    """Read ``scan_path`` and write its images and points into ``out_dir``.

    Returns a JSON-ready summary (shape, valid fraction, hole-filling passes, files).
    """
    scan = read_scan(scan_path, **(reader_options or {}))
    images = render_scan_images(scan, direction=direction, fill=fill)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        "ba.png": encode_png(bearing_angle_to_uint8(images.bearing_angle)),
        "depth.png": encode_png(depth_to_uint16_mm(images.depth.metres)),
        "mask.png": encode_png(images.mask),
    }
    if images.reflectance is not None:
        files["reflectance.png"] = encode_png(to_uint8_linear(images.reflectance, 0.0, 1.0))
    for name, data in files.items():
        write_bytes_atomic(out_dir / name, data)
    _write_npy(out_dir / "ba.npy", images.bearing_angle)
    _write_npy(out_dir / "depth.npy", images.depth.metres)
    points = valid_points(scan)
    write_points(points, out_dir / "points.ply")
    return {
        "scan": str(scan_path),
        "n_rot": scan.n_rot,
        "n_beam": scan.n_beam,
        "valid_fraction": scan.valid_fraction,
        "points": int(points.shape[0]),
        "hole_fill_passes": images.depth.hole_fill_passes,
        "direction": images.direction.value,
        "files": sorted([*files, "ba.npy", "depth.npy", "points.ply"]),
    }
