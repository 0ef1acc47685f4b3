"""Object hypotheses from an RGB-D frame by paper 001's segmentation (Sec. 2.1): remove
the floor using the camera's known pose, then group the remaining points by their
distance projected onto the floor (region growing). Depth only; no RANSAC.

1. Points farther than ``max_range_m`` are dropped (Kinect noise grows with range);
   normals come from the organized cloud (:func:`organized_normals`).
2. Floor: points within ``ground_distance_m`` of the floor the pose implies whose
   normal is within ``ground_normal_deg`` of its up direction. The exact plane is then
   fitted to them (least squares), so a pose a few degrees or centimetres off still
   finds the floor (with no candidate at all, the pose's plane is used as it is); every
   point less than ``floor_tolerance_m`` above the fitted plane is floor.
3. The rest is projected onto the fitted plane and rasterised on a ``cell_m`` grid;
   8-connected occupied cells form one group. That is region growing with a distance
   threshold between ``cell_m`` and ``2 sqrt(2) cell_m``, in time linear in the points.
   Groups with fewer than ``min_points`` points are noise; groups wider than
   ``max_extent_m`` are structure (walls, large furniture), reported apart.

Each object hypothesis has its image mask, its point count and a gravity-aligned 3-D
box in the floor frame (x right, y forward, z up; origin on the floor under the camera;
metres). As the paper notes, objects that touch or stand on each other form one group.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from models.reclassify.foreground import OrientedBox3D, oriented_box, rle_encode

#: The finest region-growing grid, metres (1 mm; the Kinect resolves about that at 0.5 m).
MIN_CELL_M = 0.001
#: The largest region-growing grid (cells); its labels take 4 bytes a cell.
MAX_GRID_CELLS = 64_000_000


@dataclass(frozen=True)
class SegmentationSettings:
    """Thresholds of :func:`segment_frame` (metres, degrees, points, pixels)."""

    max_range_m: float = 4.0
    ground_distance_m: float = 0.08
    ground_normal_deg: float = 20.0
    floor_tolerance_m: float = 0.02
    cell_m: float = 0.02
    min_points: int = 300
    max_extent_m: float = 2.5
    normal_window_px: int = 7

    def __post_init__(self):
        for name in ("max_range_m", "ground_distance_m", "floor_tolerance_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not self.cell_m >= MIN_CELL_M:
            raise ValueError(f"cell_m must be at least {MIN_CELL_M} m, got {self.cell_m}")
        # The grid spans up to 2 max_range_m a side.
        side = 2.0 * self.max_range_m / self.cell_m + 3
        if side * side > MAX_GRID_CELLS:
            raise ValueError(
                f"a {self.cell_m} m grid over {self.max_range_m} m of range has more than "
                f"{MAX_GRID_CELLS} cells: use coarser cells or a shorter max range"
            )
        if not 0 < self.ground_normal_deg < 90:
            raise ValueError(f"ground_normal_deg must be in (0, 90), got {self.ground_normal_deg}")
        if self.normal_window_px < 3 or self.normal_window_px % 2 == 0:
            raise ValueError(f"normal_window_px must be odd and >= 3, got {self.normal_window_px}")


@dataclass(frozen=True, eq=False)
class Hypothesis:
    """One group: ``mask`` (H, W) bool over the image, ``n_points``, ``box3d`` in the
    floor frame."""

    mask: np.ndarray
    n_points: int
    box3d: OrientedBox3D

    def to_json(self) -> dict:
        return {
            "mask": rle_encode(self.mask),
            "box3d": self.box3d.to_json(),
            "n_points": self.n_points,
        }


@dataclass(frozen=True, eq=False)
class Segmentation:
    """``labels``: int32 (H, W): 0 ignored (invalid, too far, noise), 1 floor, 2
    structure, 3 + k object hypothesis k. ``floor_plane``: the fitted ``(a, b, c, d)``
    (unit up normal, height offset) in the camera frame. ``normals``: (H, W, 3) unit
    normals of :func:`organized_normals`, NaN where undefined."""

    labels: np.ndarray
    hypotheses: list[Hypothesis]
    floor_plane: np.ndarray
    normals: np.ndarray

    IGNORED, FLOOR, STRUCTURE, FIRST_OBJECT = 0, 1, 2, 3

    def to_json(self) -> dict:
        return {"hypotheses": [h.to_json() for h in self.hypotheses]}


def organized_normals(points: np.ndarray, window_px: int = 7) -> np.ndarray:
    """Unit normals of an organized cloud (H, W, 3), NaN where undefined: the cross
    product of the row and column tangents, each averaged over a ``window_px`` box of
    valid neighbours (as PCL's integral-image normals); oriented towards the camera."""
    valid = np.isfinite(points).all(axis=-1)
    filled = np.where(valid[..., None], points, 0.0).astype(np.float64)
    tangents = []
    for axis in (1, 0):  # along a row (x), along a column (y)
        ahead, behind = np.roll(filled, -1, axis), np.roll(filled, 1, axis)
        both = valid & np.roll(valid, -1, axis) & np.roll(valid, 1, axis)
        # np.roll wraps around: the first and last row / column have no two neighbours.
        edges = [slice(None)] * 2
        for edge in (0, -1):
            edges[axis] = edge
            both[tuple(edges)] = False
        diff = np.where(both[..., None], ahead - behind, 0.0)
        size = (window_px, window_px)
        summed = cv2.boxFilter(diff, -1, size, normalize=False, borderType=cv2.BORDER_CONSTANT)
        count = cv2.boxFilter(both.astype(np.float64), -1, size, normalize=False)
        tangents.append(summed / np.maximum(count, 1.0)[..., None])
    normals = np.cross(tangents[0], tangents[1])
    norm = np.linalg.norm(normals, axis=-1, keepdims=True)
    normals = np.where((norm > 0) & valid[..., None], normals / np.where(norm > 0, norm, 1), np.nan)
    away = np.sum(normals * filled, axis=-1) > 0  # the ray to a point runs along +p
    normals[away] *= -1
    return normals


def fit_plane(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Least-squares plane ``(a, b, c, d)`` through ``points`` (n, 3), unit normal turned
    to the side of ``up``."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    normal = vt[-1] if vt[-1] @ up >= 0 else -vt[-1]
    return np.array([*normal, -normal @ centroid])


def floor_frame(plane: np.ndarray) -> np.ndarray:
    """4x4 camera-to-floor transform: x right, y forward (the optical axis on the
    floor), z up, origin on the floor under the camera."""
    up = plane[:3]
    forward = np.array([0.0, 0.0, 1.0]) - up[2] * up
    if np.linalg.norm(forward) < 1e-6:
        # Looking straight down: the optical axis has no direction on the floor; the
        # image's up (-y) does.
        forward = np.array([0.0, -1.0, 0.0]) - up[1] * up
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    rotation = np.stack([right, forward, up])
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = [0.0, 0.0, plane[3]]  # the camera stands plane[3] over the floor
    return transform


def segment_frame(
    points: np.ndarray, floor_plane: np.ndarray, settings: SegmentationSettings | None = None
) -> Segmentation:
    """Segment the organized cloud ``points`` (H, W, 3), camera frame, metres, NaN where
    invalid, given the floor ``floor_plane`` ``(a, b, c, d)`` the camera's pose implies
    (:meth:`~models.rgbd.frame.RGBDFrame.floor_plane`)."""
    settings = settings or SegmentationSettings()
    shape = points.shape[:2]
    labels = np.zeros(shape, np.int32)
    valid = np.isfinite(points).all(axis=-1)
    valid &= (
        np.linalg.norm(np.where(valid[..., None], points, 0.0), axis=-1) <= settings.max_range_m
    )
    normals = organized_normals(points, settings.normal_window_px)
    plane = np.asarray(floor_plane, np.float64)
    heights = np.where(valid, points @ plane[:3] + plane[3], np.nan)
    cos_limit = np.cos(np.deg2rad(settings.ground_normal_deg))
    candidate = valid & (np.abs(heights) <= settings.ground_distance_m)
    candidate &= np.nan_to_num(normals @ plane[:3]) >= cos_limit
    if candidate.sum() >= 3:
        plane = fit_plane(points[candidate], plane[:3])
        heights = np.where(valid, points @ plane[:3] + plane[3], np.nan)
    floor = valid & (heights < settings.floor_tolerance_m)
    labels[floor] = Segmentation.FLOOR
    rest = valid & ~floor
    transform = floor_frame(plane)
    local = points[rest] @ transform[:3, :3].T + transform[:3, 3]
    groups = _grid_groups(local[:, :2], settings.cell_m)
    rows, cols = np.nonzero(rest)
    hypotheses = []
    for group in range(groups.max() + 1 if groups.size else 0):
        members = groups == group
        n = int(members.sum())
        if n < settings.min_points:
            continue
        box = oriented_box(local[members])
        if max(box.extent[:2]) > settings.max_extent_m:
            labels[rows[members], cols[members]] = Segmentation.STRUCTURE
            continue
        mask = np.zeros(shape, bool)
        mask[rows[members], cols[members]] = True
        labels[mask] = Segmentation.FIRST_OBJECT + len(hypotheses)
        hypotheses.append(Hypothesis(mask, n, box))
    return Segmentation(labels, hypotheses, plane, normals)


def _grid_groups(xy: np.ndarray, cell_m: float) -> np.ndarray:
    """Group label of each (n, 2) point: 8-connected components of occupied cells."""
    if len(xy) == 0:
        return np.zeros(0, np.int64)
    cells = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64) + 1  # 1-cell margin
    shape = cells.max(axis=0) + 2
    if np.prod(shape) > MAX_GRID_CELLS:
        raise ValueError(
            f"the points span {shape[0]} x {shape[1]} cells of {cell_m} m, over "
            f"{MAX_GRID_CELLS}: use coarser cells or a shorter max range"
        )
    grid = np.zeros(shape, np.uint8)
    grid[cells[:, 0], cells[:, 1]] = 1
    _, components = cv2.connectedComponents(grid, connectivity=8)
    _, dense = np.unique(components[cells[:, 0], cells[:, 1]], return_inverse=True)
    return dense.ravel()
