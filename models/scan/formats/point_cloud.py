"""Point clouds in and out: PLY / PCD through Open3D, and spherical projection of a
cloud onto the polar grid of a rotating scanner.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import open3d as o3d

from models.atomic_write import write_bytes_atomic
from models.scan.polar import PolarScan

POINT_CLOUD_SUFFIXES = (".ply", ".pcd")


def write_points(points: np.ndarray, path: str | Path, colors: np.ndarray | None = None) -> Path:
    """Write points ``(N, 3)`` metres (and optional colours ``(N, 3)`` in [0, 1]) as a
    binary PLY or PCD, chosen by the suffix. Written atomically."""
    path = Path(path)
    if path.suffix.lower() not in POINT_CLOUD_SUFFIXES:
        raise ValueError(f"{path}: point clouds are written as .ply or .pcd")
    return write_bytes_atomic(path, points_to_bytes(points, path.suffix.lower(), colors))


def points_to_bytes(
    points: np.ndarray, suffix: str = ".ply", colors: np.ndarray | None = None
) -> bytes:
    """Encode points ``(N, 3)`` as a binary PLY or PCD file's bytes (via Open3D)."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {points.shape}")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if colors is not None:
        cloud.colors = o3d.utility.Vector3dVector(np.asarray(colors, dtype=np.float64))
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / f"points{suffix}"
        if not o3d.io.write_point_cloud(str(target), cloud, write_ascii=False):
            raise OSError(f"Open3D could not write a {suffix} point cloud")
        return target.read_bytes()


def read_points(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a PLY / PCD cloud: points ``(N, 3)`` float64 metres with non-finite points
    dropped, and an intensity ``(N,)`` if the file has one (PCD ``intensity`` field, or
    the mean of the colour channels), else ``None``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    cloud = o3d.t.io.read_point_cloud(str(path))
    if "positions" not in cloud.point or len(cloud.point.positions) == 0:
        raise ValueError(f"{path}: Open3D found no points in the file")
    points = cloud.point.positions.numpy().astype(np.float64)
    intensity = None
    if "intensity" in cloud.point:
        intensity = cloud.point.intensity.numpy().reshape(-1).astype(np.float64)
    elif "colors" in cloud.point:
        intensity = cloud.point.colors.numpy().astype(np.float64).mean(axis=1)
    keep = np.all(np.isfinite(points), axis=1) & np.any(points != 0, axis=1)
    return points[keep], None if intensity is None else intensity[keep]


_AXES = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def scanner_frame_rotation(up_axis: str = "+z", forward_axis: str = "+y") -> np.ndarray:
    """Rotation ``R`` (3, 3) taking cloud coordinates to the scanner frame of Eq. (1)
    (x right, y forward, z up): ``p_scanner = R @ p_cloud``.

    ``up_axis`` / ``forward_axis`` name the cloud's axes, e.g. ``"-y"`` and ``"+z"`` for
    a camera frame (x right, y down, z forward).
    """
    try:
        up, forward = np.array(_AXES[up_axis]), np.array(_AXES[forward_axis])
    except KeyError as exc:
        raise ValueError(f"axis must be one of {sorted(_AXES)}, got {exc.args[0]!r}") from exc
    if abs(up @ forward) > 0:
        raise ValueError(f"up axis {up_axis} and forward axis {forward_axis} must differ")
    right = np.cross(forward, up)
    return np.stack([right, forward, up])


def project_to_polar(
    points: np.ndarray,
    resolution_deg: float | tuple[float, float] = 0.5,
    intensity: np.ndarray | None = None,
    up_axis: str = "+z",
    forward_axis: str = "+y",
    theta_range_deg: tuple[float, float] | None = None,
    phi_range_deg: tuple[float, float] | None = None,
    max_range: float | None = None,
) -> PolarScan:
    """Spherical projection of a cloud onto a regular polar grid.

    Each point goes to the cell of its beam angle ``theta = asin(z / rho)`` and
    rotation angle ``phi = atan2(x, y)`` (Eq. 1 with c = epsilon = 0) in the scanner
    frame; a cell hit by several points keeps the nearest (what a laser would see);
    cells hit by none have no return. Points are snapped to their cell's centre
    direction, which moves them by at most ``rho * hypot(theta_step, phi_step) / 2``.

    Parameters
    ----------
    points : ndarray of shape (N, 3), metres, in the sensor-centred cloud frame
    resolution_deg : angular size of a cell, degrees: one value for both axes or a
        ``(theta, phi)`` pair (a rotating scanner's beam spacing and platform step)
    intensity : ndarray of shape (N,), optional, becomes the reflectance
    up_axis, forward_axis : see :func:`scanner_frame_rotation`
    theta_range_deg, phi_range_deg : grid extent; by default the cloud's extent
    max_range : metres, optional; farther points are dropped and the scan records it
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {points.shape}")
    theta_step, phi_step = np.deg2rad(np.broadcast_to(np.asarray(resolution_deg, float), (2,)))
    if not (theta_step > 0 and phi_step > 0):
        raise ValueError(f"resolution_deg must be positive, got {resolution_deg}")
    scanner = points @ scanner_frame_rotation(up_axis, forward_axis).T
    rho = np.linalg.norm(scanner, axis=1)
    keep = np.isfinite(rho) & (rho > 0)
    if max_range is not None:
        keep &= rho <= max_range
    if not keep.any():
        raise ValueError("no point with a finite, positive range to project")
    scanner, rho = scanner[keep], rho[keep]
    theta = np.arcsin(np.clip(scanner[:, 2] / rho, -1.0, 1.0))
    phi = np.arctan2(scanner[:, 0], scanner[:, 1])

    def grid(values: np.ndarray, span_deg, step: float) -> np.ndarray:
        low, high = (values.min(), values.max()) if span_deg is None else np.deg2rad(span_deg)
        return low + step * np.arange(int(np.rint((high - low) / step)) + 1)

    theta_grid = grid(theta, theta_range_deg, theta_step)
    phi_grid = grid(phi, phi_range_deg, phi_step)
    row = np.rint((phi - phi_grid[0]) / phi_step).astype(np.int64)
    col = np.rint((theta - theta_grid[0]) / theta_step).astype(np.int64)
    inside = (row >= 0) & (row < phi_grid.size) & (col >= 0) & (col < theta_grid.size)
    if not inside.any():
        raise ValueError("no point falls inside the requested angular ranges")
    cell = row[inside] * theta_grid.size + col[inside]
    ranges = rho[inside]
    order = np.lexsort((ranges, cell))  # by cell, nearest first
    first = np.ones(order.size, dtype=bool)
    first[1:] = cell[order][1:] != cell[order][:-1]
    winners = order[first]
    range_grid = np.zeros(phi_grid.size * theta_grid.size, dtype=np.float32)
    range_grid[cell[winners]] = ranges[winners]
    reflectance = None
    if intensity is not None:
        intensity = np.asarray(intensity, dtype=np.float64)[keep][inside]
        reflectance = np.zeros_like(range_grid)
        reflectance[cell[winners]] = intensity[winners]
        reflectance = reflectance.reshape(phi_grid.size, theta_grid.size)
    return PolarScan(
        range=range_grid.reshape(phi_grid.size, theta_grid.size),
        theta=theta_grid,
        phi=phi_grid,
        reflectance=reflectance,
        c=0.0,
        epsilon=0.0,
        max_range=max_range,
    )


def read_point_cloud_scan(path: str | Path, **projection) -> PolarScan:
    """Read a PLY / PCD file and project it with :func:`project_to_polar`."""
    points, intensity = read_points(path)
    if points.size == 0:
        raise ValueError(f"{path}: the cloud has no finite point")
    return project_to_polar(points, intensity=intensity, **projection)
