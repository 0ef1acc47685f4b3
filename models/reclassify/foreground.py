"""Foreground segmentation of a detected box (paper 000, end of Section I).

Every pixel of a scan's images is one laser return, so the points of a detection box
are simply the organized points (:func:`models.scan.geometry.organized_points`, image
layout ``(n_beam, n_rot, 3)``, NaN where there is no return) inside it. The paper
segments "the foreground object" from them "by using depth information and
agglomerative hierarchical clustering"; it gives no further detail. Here:

1. Background removal. Floor and wall points are left out before clustering
   (:func:`background_mask`, computed once per scan): a chair stands on the floor and a
   desk or a sofa against a wall, and single linkage would otherwise chain the object
   through them to everything else in the box. Without the robot's pose the floor is
   found in the scan itself (:func:`estimate_floor_height`: the lowest well-populated
   horizontal level below the sensor), and the walls as vertical planes among the
   points higher than any furniture (:func:`wall_mask`). Both need z to be vertical,
   which Eq. (1) gives for a level platform (z along the rotation axis; the simulator's
   dut3d scans are level).
2. Clustering. Single-linkage agglomerative clustering
   (:func:`scipy.cluster.hierarchy.linkage`) of the remaining 3-D points, the
   dendrogram cut at ``distance_threshold_m``: two points share a cluster when a chain
   of points with gaps below the threshold joins them, i.e. a cluster is one connected
   surface. Boxes with more than ``max_points`` points are clustered on a regular pixel
   sub-grid (every ``s``-th row and column, deterministic) and the other points take
   the label of their nearest clustered point. The default cut, 0.25 m, is wide: desk
   tops seen at grazing incidence and thin legs leave gaps of 10-20 cm inside one
   object (0.1 m split desks into top and legs), and with floor and walls gone little
   is left to merge with by mistake.
3. Choice of the object's cluster (``rule``):

   - ``"largest"`` (default): the cluster with the most points, ties to the nearer
     (smaller median range). Detection boxes are tight around their object, which
     therefore fills most of the box once floor and walls are gone.
   - ``"central"``: the most points in the box's central region (middle half of its
     width and height), ties to the nearer one.
   - ``"nearest"``: the nearest cluster (median range) among those holding at least
     ``MIN_NEAREST_FRACTION`` of the box's points.

   Measured on 100 dut3d test scans (433 truth boxes, mean mask IoU in the box):
   largest 0.786, central 0.767, nearest 0.637; cut 0.1 m 0.696, 0.15 m 0.746; floor
   but not walls removed 0.675, nothing removed 0.611
   (``scandet experiment foreground``; docs/EXPERIMENTS.md, "foreground").

The segment's 3-D box is gravity-aligned (z up in the sensor frame): yaw and the two
horizontal sides from the minimum-area rectangle of the points' (x, y)
(:func:`cv2.minAreaRect`), height from the z range. Its JSON uses the field names of the
simulator's truth (``center``, ``extent`` = [length along yaw, width, height], ``yaw``
counter-clockwise from sensor +x). Points carry no notion of an object's front, so the
yaw is only defined modulo pi (and modulo pi/2 with length and width swapped); it is
reported in ``(-pi/2, pi/2]`` with ``extent[0]`` along it.

Masks travel as COCO uncompressed RLE (DESIGN.md, "Masks"): :func:`rle_encode`,
:func:`rle_decode`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial import cKDTree

DEFAULT_DISTANCE_THRESHOLD_M = 0.25
DEFAULT_MAX_POINTS = 2000
DEFAULT_FLOOR_TOLERANCE_M = 0.05
DEFAULT_WALL_TOLERANCE_M = 0.03
#: :func:`wall_mask`: the band searched for walls starts this high over the floor, and a
#: wall's points there must span this much height.
WALL_BAND_ABOVE_FLOOR_M = 1.5
MIN_WALL_SPAN_M = 0.6
WALL_POOL_POINTS = 20000
WALL_HYPOTHESES = 300
WALL_MIN_INLIERS = 300
WALL_EXTENT_MARGIN_M = 0.1
#: Points this close under the estimated ceiling are not searched for walls.
CEILING_MARGIN_M = 0.1
RULES = ("largest", "central", "nearest")
#: ``"nearest"`` ignores clusters smaller than this fraction of the box's points.
MIN_NEAREST_FRACTION = 0.1
#: :func:`estimate_floor_height`: histogram bin, and the share of the fullest bin a
#: level needs to count as a surface rather than clutter.
FLOOR_BIN_M = 0.02
FLOOR_MIN_SHARE = 0.25


@dataclass(frozen=True)
class OrientedBox3D:
    """A gravity-aligned 3-D box, sensor frame, metres.

    ``center``: (3,); ``extent``: (3,) length along ``yaw``, width, height; ``yaw``:
    radians counter-clockwise from sensor +x about z, in (-pi/2, pi/2].
    """

    center: np.ndarray
    extent: np.ndarray
    yaw: float

    @property
    def volume(self) -> float:
        return float(np.prod(self.extent))

    def rotation(self) -> np.ndarray:
        """3x3 box-to-sensor rotation (columns: the box's length, width, height axes)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def contains(self, points: np.ndarray, tolerance_m: float = 1e-6) -> np.ndarray:
        """Which of ``points`` (n, 3) lie inside the box (grown by ``tolerance_m``), (n,)."""
        local = (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation()
        return np.all(np.abs(local) <= self.extent / 2 + tolerance_m, axis=1)

    def to_json(self) -> dict:
        return {
            "center": [round(float(v), 4) for v in self.center],
            "extent": [round(float(v), 4) for v in self.extent],
            "yaw": round(float(self.yaw), 5),
        }


@dataclass(frozen=True)
class ForegroundSegment:
    """The points of a box that belong to its object.

    ``indices``: int64 (n,) flat indices of the object's pixels in the full image
    (row-major over ``image_shape``, i.e. ``row * n_cols + col``); ``image_shape``:
    (rows, cols) of that image; ``centroid``: (3,) mean of the points, sensor frame,
    metres (NaN when empty); ``box3d``: their :class:`OrientedBox3D` (None when empty);
    ``n_clusters``: clusters found in the box (floor points excluded).
    """

    indices: np.ndarray
    image_shape: tuple[int, int]
    centroid: np.ndarray
    box3d: OrientedBox3D | None
    n_clusters: int = 0

    @property
    def n_points(self) -> int:
        return int(self.indices.size)

    @property
    def mask(self) -> np.ndarray:
        """bool (rows, cols) over the full image: True on the object's pixels."""
        mask = np.zeros(self.image_shape, dtype=bool)
        mask.flat[self.indices] = True
        return mask


def _lowest_level(z: np.ndarray) -> float:
    """Median of the lowest ``FLOOR_BIN_M`` level of ``z`` (n >= 1) holding at least
    ``FLOOR_MIN_SHARE`` of the fullest level's values."""
    edges = np.arange(z.min(), z.max() + FLOOR_BIN_M, FLOOR_BIN_M)
    if edges.size < 2:
        return float(np.median(z))
    counts, edges = np.histogram(z, bins=edges)
    lowest = int(np.flatnonzero(counts >= FLOOR_MIN_SHARE * counts.max())[0])
    return float(np.median(z[(z >= edges[lowest]) & (z <= edges[lowest + 1])]))


def estimate_ceiling_height(points: np.ndarray) -> float | None:
    """Height of the ceiling, metres in the sensor frame, or None: the mirror image of
    :func:`estimate_floor_height` over the points above the sensor."""
    z = np.asarray(points, dtype=np.float64).reshape(-1, 3)[:, 2]
    z = z[np.isfinite(z) & (z > 0)]
    return None if z.size == 0 else -_lowest_level(-z)


def estimate_floor_height(points: np.ndarray) -> float | None:
    """Height of the floor in a level scan, metres in the sensor frame, or None.

    ``points``: (..., 3) organized or not, NaN allowed. The floor is taken as the lowest
    ``FLOOR_BIN_M`` level below the sensor holding at least ``FLOOR_MIN_SHARE`` of the
    points of the fullest level there (a scan from a robot sees much floor near its
    wheels; a lower, sparse level is clutter or noise). Returns the median z of that
    level's points.
    """
    z = np.asarray(points, dtype=np.float64).reshape(-1, 3)[:, 2]
    z = z[np.isfinite(z) & (z < 0)]
    return None if z.size == 0 else _lowest_level(z)


def _fit_line(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares line through (n, 2) points: unit normal and offset (n . p = d)."""
    centre = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    normal = vt[1]
    return normal, float(normal @ centre)


def wall_mask(
    points: np.ndarray,
    floor_height_m: float | None,
    *,
    distance_threshold_m: float = DEFAULT_WALL_TOLERANCE_M,
    min_height_above_floor_m: float = WALL_BAND_ABOVE_FLOOR_M,
    min_wall_span_m: float = MIN_WALL_SPAN_M,
    max_walls: int = 8,
    seed: int = 0,
) -> np.ndarray:
    """Pixels on the room's walls: bool, the shape of ``points`` without its last axis.

    ``points``: (rows, cols, 3) organized points of a level scan, NaN allowed. Walls are
    vertical, so each is a line in (x, y); it is found by RANSAC (seeded, deterministic)
    on the points higher than ``min_height_above_floor_m`` over the floor, where no
    furniture of the four classes reaches (their tops are below 1.3 m in the simulator,
    as in offices), and kept when its inliers there span ``min_wall_span_m`` in height
    (a strip of ceiling is a line in (x, y) too, but flat). Every point within
    ``distance_threshold_m`` of a kept line, inside the line's extent, is wall, at any
    height. Without a floor height nothing is wall.
    """
    points = np.asarray(points, dtype=np.float64)
    shape = points.shape[:-1]
    flat = points.reshape(-1, 3)
    mask = np.zeros(flat.shape[0], dtype=bool)
    if floor_height_m is None:
        return mask.reshape(shape)
    valid = np.all(np.isfinite(flat), axis=1)
    ceiling = estimate_ceiling_height(flat)
    top = np.inf if ceiling is None else ceiling - CEILING_MARGIN_M
    with np.errstate(invalid="ignore"):
        high = valid & (flat[:, 2] > floor_height_m + min_height_above_floor_m)
        high &= flat[:, 2] < top
    pool = flat[high]
    if pool.shape[0] > WALL_POOL_POINTS:
        pool = pool[:: int(np.ceil(pool.shape[0] / WALL_POOL_POINTS))]
    rng = np.random.default_rng(seed)
    min_inliers = max(WALL_MIN_INLIERS, 1)
    walls = []
    for _ in range(max_walls):
        if pool.shape[0] < min_inliers:
            break
        xy = pool[:, :2]
        pairs = rng.integers(0, xy.shape[0], size=(WALL_HYPOTHESES, 2))
        direction = xy[pairs[:, 1]] - xy[pairs[:, 0]]
        length = np.linalg.norm(direction, axis=1)
        keep = length > 1e-6
        if not keep.any():
            break
        normals = np.stack([-direction[keep, 1], direction[keep, 0]], axis=1) / length[keep, None]
        offsets = np.sum(normals * xy[pairs[keep, 0]], axis=1)
        scores = (np.abs(xy @ normals.T - offsets) < distance_threshold_m).sum(axis=0)
        best = int(np.argmax(scores))
        inliers = np.abs(xy @ normals[best] - offsets[best]) < distance_threshold_m
        if inliers.sum() < min_inliers:
            break
        normal, offset = _fit_line(xy[inliers])
        inliers = np.abs(xy @ normal - offset) < distance_threshold_m
        z_lo, z_hi = np.percentile(pool[inliers, 2], [5, 95])
        if z_hi - z_lo >= min_wall_span_m:
            along = np.array([-normal[1], normal[0]])
            t = xy[inliers] @ along
            walls.append((normal, offset, along, t.min(), t.max()))
        pool = pool[~inliers]
    xy_all = flat[valid, :2]
    on_wall = np.zeros(xy_all.shape[0], dtype=bool)
    for normal, offset, along, t_lo, t_hi in walls:
        t = xy_all @ along
        on_wall |= (
            (np.abs(xy_all @ normal - offset) < distance_threshold_m)
            & (t >= t_lo - WALL_EXTENT_MARGIN_M)
            & (t <= t_hi + WALL_EXTENT_MARGIN_M)
        )
    mask[np.flatnonzero(valid)[on_wall]] = True
    return mask.reshape(shape)


def background_mask(
    points: np.ndarray,
    *,
    floor_height_m: float | None | str = "auto",
    floor_tolerance_m: float = DEFAULT_FLOOR_TOLERANCE_M,
    wall_tolerance_m: float = DEFAULT_WALL_TOLERANCE_M,
) -> np.ndarray:
    """Floor and wall pixels of a scan, bool (rows, cols): compute once per scan and pass
    to :func:`segment_box` as ``background``.

    ``points``: (rows, cols, 3) organized points; ``floor_height_m``: the floor's z,
    "auto" to estimate it (:func:`estimate_floor_height`), None for no floor (and then
    no walls either). Floor: z below ``floor_height_m + floor_tolerance_m``; walls:
    :func:`wall_mask`.
    """
    points = np.asarray(points, dtype=np.float64)
    if isinstance(floor_height_m, str):
        if floor_height_m != "auto":
            raise ValueError(
                f"floor_height_m must be a number, None or 'auto', got {floor_height_m!r}"
            )
        floor_height_m = estimate_floor_height(points)
    if floor_height_m is None:
        return np.zeros(points.shape[:2], dtype=bool)
    with np.errstate(invalid="ignore"):
        floor = points[..., 2] < floor_height_m + floor_tolerance_m
    return floor | wall_mask(points, floor_height_m, distance_threshold_m=wall_tolerance_m)


def oriented_box(points: np.ndarray) -> OrientedBox3D:
    """The gravity-aligned box of ``points`` (n >= 1, 3): minimum-area rectangle of
    their (x, y), z from their min / max. See the module docstring for the yaw."""
    points = np.asarray(points, dtype=np.float64)
    origin = points[:, :2].mean(axis=0)  # float32 minAreaRect: keep coordinates small
    (cx, cy), (side_a, side_b), angle_deg = cv2.minAreaRect(
        (points[:, :2] - origin).astype(np.float32)
    )
    # side_a lies along (cos angle, sin angle); fold the yaw into (-pi/2, pi/2].
    del cx, cy, side_a, side_b
    yaw = (np.deg2rad(angle_deg) + np.pi / 2) % np.pi - np.pi / 2
    if yaw <= -np.pi / 2 + 1e-12:
        yaw += np.pi
    # The extent is measured again in float64 in that frame: minAreaRect works in
    # float32 and can fall a hair short of the farthest point.
    c, s = np.cos(yaw), np.sin(yaw)
    local_x = (points[:, 0] - origin[0]) * c + (points[:, 1] - origin[1]) * s
    local_y = -(points[:, 0] - origin[0]) * s + (points[:, 1] - origin[1]) * c
    x_lo, x_hi = local_x.min(), local_x.max()
    y_lo, y_hi = local_y.min(), local_y.max()
    mid_x, mid_y = (x_lo + x_hi) / 2, (y_lo + y_hi) / 2
    z_lo, z_hi = points[:, 2].min(), points[:, 2].max()
    center = np.array(
        [
            origin[0] + mid_x * c - mid_y * s,
            origin[1] + mid_x * s + mid_y * c,
            (z_lo + z_hi) / 2,
        ]
    )
    extent = np.array([x_hi - x_lo, y_hi - y_lo, z_hi - z_lo])
    return OrientedBox3D(center=center, extent=extent, yaw=float(yaw))


def _empty_segment(image_shape: tuple[int, int], n_clusters: int = 0) -> ForegroundSegment:
    return ForegroundSegment(
        indices=np.zeros(0, dtype=np.int64),
        image_shape=image_shape,
        centroid=np.full(3, np.nan),
        box3d=None,
        n_clusters=n_clusters,
    )


def cluster_points(
    xyz: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    distance_threshold_m: float = DEFAULT_DISTANCE_THRESHOLD_M,
    max_points: int = DEFAULT_MAX_POINTS,
) -> np.ndarray:
    """Single-linkage cluster labels (0..k-1) of ``xyz`` (n, 3) metres, cut at
    ``distance_threshold_m``; ``rows``, ``cols`` (n,) their pixels, used to pick the
    regular sub-grid clustered when ``n > max_points`` (the rest take their nearest
    clustered point's label)."""
    n = xyz.shape[0]
    if n == 1:
        return np.zeros(1, dtype=np.int64)
    stride = 1
    while n > max_points * stride * stride:
        stride += 1
    if stride > 1:
        picked = (rows % stride == 0) & (cols % stride == 0)
        if picked.sum() < 2:
            picked[:2] = True
    else:
        picked = np.ones(n, dtype=bool)
    sample = xyz[picked]
    tree = linkage(sample, method="single", metric="euclidean")
    sample_labels = fcluster(tree, t=distance_threshold_m, criterion="distance") - 1
    labels = np.empty(n, dtype=np.int64)
    labels[picked] = sample_labels
    if stride > 1:
        _, nearest = cKDTree(sample).query(xyz[~picked])
        labels[~picked] = sample_labels[nearest]
    return labels


def _choose_cluster(labels, rows, cols, ranges, box, rule) -> int:
    n_clusters = int(labels.max()) + 1
    sizes = np.bincount(labels, minlength=n_clusters)
    median_range = np.array(
        [np.median(ranges[labels == k]) if sizes[k] else np.inf for k in range(n_clusters)]
    )
    if rule == "largest":
        return int(np.lexsort((median_range, -sizes))[0])
    if rule == "nearest":
        candidates = np.flatnonzero(sizes >= MIN_NEAREST_FRACTION * labels.size)
        if not len(candidates):  # many small clusters: none is big enough to trust
            return int(np.lexsort((median_range, -sizes))[0])
        return int(candidates[np.argmin(median_range[candidates])])
    x0, y0, x1, y1 = box
    width, height = x1 - x0, y1 - y0
    central = (
        (cols >= x0 + width / 4)
        & (cols < x1 - width / 4)
        & (rows >= y0 + height / 4)
        & (rows < y1 - height / 4)
    )
    central_counts = np.bincount(labels[central], minlength=n_clusters)
    if central_counts.max() == 0:  # a tiny box: fall back to all its points
        central_counts = sizes
    return int(np.lexsort((median_range, -central_counts))[0])


def segment_box(
    points: np.ndarray,
    box,
    *,
    distance_threshold_m: float = DEFAULT_DISTANCE_THRESHOLD_M,
    max_points: int = DEFAULT_MAX_POINTS,
    background: np.ndarray | None | str = "auto",
    rule: str = "largest",
) -> ForegroundSegment:
    """The object's points inside a detection box.

    Parameters
    ----------
    points : ndarray of shape (rows, cols, 3)
        The scan's organized points in image layout, sensor frame, metres, NaN where
        there is no return (:func:`models.scan.geometry.organized_points`).
    box : sequence of 4 ints
        ``[x0, y0, x1, y1]``, x = column, y = row, exclusive ends (DESIGN.md); clipped
        to the image.
    distance_threshold_m : float
        Single-linkage cut: the largest gap, metres, inside one object's surface.
    max_points : int
        Most points clustered directly; larger boxes are clustered on a pixel sub-grid.
    background : bool ndarray of shape (rows, cols), None or "auto"
        Pixels left out of the clustering (floor and walls): a mask from
        :func:`background_mask` (compute it once per scan), "auto" to compute it here
        from ``points`` (tens of ms), None to cluster every point.
    rule : {"largest", "central", "nearest"}
        Which cluster is the object (module docstring).

    Returns
    -------
    ForegroundSegment; empty (``n_points == 0``) when the box holds no usable point.
    """
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    points = np.asarray(points)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points must have shape (rows, cols, 3), got {points.shape}")
    image_shape = points.shape[:2]
    n_rows, n_cols = image_shape
    x0, y0, x1, y1 = (int(round(float(v))) for v in box)
    x0, x1 = max(x0, 0), min(x1, n_cols)
    y0, y1 = max(y0, 0), min(y1, n_rows)
    if x1 <= x0 or y1 <= y0:
        return _empty_segment(image_shape)
    crop = points[y0:y1, x0:x1].astype(np.float64)
    usable = np.all(np.isfinite(crop), axis=2)
    if isinstance(background, str):
        if background != "auto":
            raise ValueError(f"background must be a mask, None or 'auto', got {background!r}")
        background = background_mask(points)
    if background is not None:
        background = np.asarray(background, dtype=bool)
        if background.shape != image_shape:
            raise ValueError(f"background has shape {background.shape}, expected {image_shape}")
        usable &= ~background[y0:y1, x0:x1]
    local_rows, local_cols = np.nonzero(usable)
    if local_rows.size == 0:
        return _empty_segment(image_shape)
    xyz = crop[local_rows, local_cols]
    rows, cols = local_rows + y0, local_cols + x0
    labels = cluster_points(xyz, rows, cols, distance_threshold_m, max_points)
    chosen = _choose_cluster(
        labels, rows, cols, np.linalg.norm(xyz, axis=1), (x0, y0, x1, y1), rule
    )
    member = labels == chosen
    object_points = xyz[member]
    return ForegroundSegment(
        indices=(rows[member] * n_cols + cols[member]).astype(np.int64),
        image_shape=image_shape,
        centroid=object_points.mean(axis=0),
        box3d=oriented_box(object_points),
        n_clusters=int(labels.max()) + 1,
    )


def rle_encode(mask: np.ndarray) -> dict:
    """COCO uncompressed RLE of a bool (H, W) mask: ``{"size": [H, W], "counts": [...]}``,
    run lengths over the column-major flattened mask, the first run counting zeros
    (0 when the mask starts with a one)."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {mask.shape}")
    flat = mask.ravel(order="F")
    changes = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    bounds = np.concatenate([[0], changes, [flat.size]])
    counts = np.diff(bounds).tolist()
    if flat.size and flat[0]:
        counts = [0, *counts]
    return {"size": [int(mask.shape[0]), int(mask.shape[1])], "counts": [int(c) for c in counts]}


def rle_decode(rle: dict) -> np.ndarray:
    """Inverse of :func:`rle_encode`: bool (H, W) mask. Raises ValueError when the counts
    do not add up to H * W or one is negative."""
    height, width = (int(v) for v in rle["size"])
    counts = np.asarray(rle["counts"], dtype=np.int64)
    if counts.ndim != 1 or (counts < 0).any() or counts.sum() != height * width:
        raise ValueError(f"RLE counts must be non-negative and sum to {height}*{width}")
    values = np.arange(counts.size) % 2 == 1  # runs alternate, zeros first
    flat = np.repeat(values, counts)
    return flat.reshape((height, width), order="F")


def segment_json(segment: ForegroundSegment, image_shape=None) -> dict:
    """The detection-result fields of a segment: ``{"points": n, "mask": RLE over the
    full image, "centroid": [x, y, z] or None, "box3d": {center, extent, yaw} or None}``.

    ``image_shape`` (rows, cols), when given, must be the segment's image's.
    """
    if image_shape is not None and tuple(image_shape) != tuple(segment.image_shape):
        raise ValueError(f"segment is of a {segment.image_shape} image, not {image_shape}")
    empty = segment.n_points == 0
    return {
        "points": segment.n_points,
        "mask": rle_encode(segment.mask),
        "centroid": None if empty else [round(float(v), 4) for v in segment.centroid],
        "box3d": None if segment.box3d is None else segment.box3d.to_json(),
    }
