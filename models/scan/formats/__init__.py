"""Readers and writers of scans: the native .npz, 3DTK .3d, PLY / PCD point clouds."""

from __future__ import annotations

from pathlib import Path

from models.scan.formats.npz import read_npz, write_npz
from models.scan.formats.point_cloud import POINT_CLOUD_SUFFIXES, read_point_cloud_scan
from models.scan.formats.threedtk import read_threedtk
from models.scan.polar import PolarScan

SCAN_SUFFIXES = (".npz", ".3d") + POINT_CLOUD_SUFFIXES


def read_scan(path: str | Path, **options) -> PolarScan:
    """Read any supported scan file, chosen by suffix.

    ``options`` go to the format's reader: ``n_beam``, ``min_range``, ``max_range``
    for .3d; the keywords of :func:`~models.scan.formats.point_cloud.project_to_polar`
    for .ply / .pcd; none for .npz.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    if suffix == ".npz":
        if options:
            raise ValueError(f"{path}: .npz scans take no reader options, got {sorted(options)}")
        return read_npz(path)
    if suffix == ".3d":
        return read_threedtk(path, **options)
    if suffix in POINT_CLOUD_SUFFIXES:
        return read_point_cloud_scan(path, **options)
    raise ValueError(f"{path}: unknown scan format {suffix!r}; expected one of {SCAN_SUFFIXES}")


__all__ = ["SCAN_SUFFIXES", "read_scan", "read_npz", "write_npz", "read_threedtk"]
