"""Height above the floor: a detection is kept only at the heights its class stands at.

A laser on a robot sees the floor. Its plane, fitted to the returns below the sensor,
gives the height above the floor of any point of the scan, and so of a box's top and
bottom edges at the object's range (the range gate's statistic,
:func:`~models.detection.range_gate.box_ranges`). Chairs, desks and sofas stand on the
floor, monitors on desks: training records the spread of both edges' heights per class,
and detection keeps a peak only when its box's edges lie in that spread, widened by
:data:`HEIGHT_MARGIN_M`. Peaks on the wall above the furniture, on the floor in front of
it or on a monitor-sized patch of a cabinet at knee height no longer compete with the
objects.

Heights are measured from the floor, not from the sensor, so one gate holds for any
sensor height (the simulator's robots carry the laser at 0.4-1.2 m). A scan whose floor
is not found is not gated. Not in paper 000: an addition, like the range gate
(docs/DETECTION.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from sklearn.linear_model import LinearRegression, RANSACRegressor

from models.detection.range_gate import GATE_QUANTILES, box_ranges
from models.scan.geometry import organized_points
from models.scan.polar import PolarScan

#: RANSAC inlier distance (m): a few times the range noise of the simulated scans and of
#: the real LMS200 (6-10 mm plane residuals, docs/SIMULATOR.md).
FLOOR_TOLERANCE_M = 0.03

#: The floor is at most this far from level (the platform's rotation axis), degrees ...
MAX_FLOOR_TILT_DEG = 10.0

#: ... and holds at least this share of the surface below the sensor, and this many
#: voxels (a quarter of a square metre).
MIN_FLOOR_SHARE = 0.05
MIN_FLOOR_VOXELS = 100

#: The returns below the sensor are thinned to one point per voxel of this side (m)
#: first, so that a surface counts by its area, not by its returns: a desk top next to
#: the sensor gets many times more returns per square metre than the floor farther out.
FLOOR_VOXEL_M = 0.05

#: RANSAC looks at a seeded sample of at most this many of those voxels.
FLOOR_SAMPLE = 20_000

#: Gates are widened by this much (m) on both sides: a box's edges sit up to half a
#: pyramid step off the object's, and its range is the box's, not the edge's.
HEIGHT_MARGIN_M = 0.1


@dataclass(frozen=True, eq=False)
class Floor:
    """The floor of one scan, as heights along the beams of its image pixels.

    A return at range ``rho`` in pixel ``(r, c)`` lies ``rho * per_metre[r, c] +
    at_zero[c]`` metres above the floor: the beam's unit direction and the optical
    centre's offset (Eq. 1), each projected on the floor's upward normal.

    per_metre : float64 ``(H, W)`` image layout; at_zero : float64 ``(W,)``
    normal : float64 ``(3,)`` the floor's upward unit normal in the scan frame; offset :
        m, so that a
        point ``p`` lies ``normal @ p + offset`` above the floor (the sensor's height)
    """

    per_metre: np.ndarray
    at_zero: np.ndarray
    normal: np.ndarray
    offset: float

    def heights(self, rows, cols, ranges) -> np.ndarray:
        """Height above the floor (m) of the points at ``ranges`` (m) along the beams of
        pixels ``(rows, cols)`` (integer arrays of one shape)."""
        rows, cols = np.asarray(rows), np.asarray(cols)
        ranges = np.asarray(ranges, dtype=np.float64)
        return ranges * self.per_metre[rows, cols] + self.at_zero[cols]

    def mirrored(self) -> Floor:
        """The floor of the mirror-image scan (``x -> -x`` in the scan frame: image
        columns reversed, :meth:`models.detection.training.LabelledImage.mirrored`): the
        same plane mirrored, exactly, where fitting the mirrored returns again would give
        a slightly different one (RANSAC's sample)."""
        normal = self.normal * np.array([-1.0, 1.0, 1.0])
        return Floor(self.per_metre[:, ::-1], self.at_zero[::-1], normal, self.offset)


def scan_floor(scan: PolarScan) -> Floor | None:
    """The scan's :class:`Floor`: the plane ``z = a x + b y + z0`` that scikit-learn's
    RANSAC (seeded: a scan always gets the same floor) fits to the returns below the
    sensor, thinned by Open3D to one per :data:`FLOOR_VOXEL_M` voxel (the largest
    surface below the sensor, not the one with the most returns). None when it is tilted
    more than :data:`MAX_FLOOR_TILT_DEG` or holds less than :data:`MIN_FLOOR_SHARE` of
    that surface or fewer than :data:`MIN_FLOOR_VOXELS` voxels (no floor in view).

    A plane, not a level: a robot's scanner is rarely exactly level, and a degree of
    tilt moves the floor by 17 cm at 10 m (the real 3DTK scans here are 1-1.4 deg off).
    """
    points = organized_points(scan, dtype=np.float64)
    below = points[np.isfinite(points).all(axis=-1) & (points[..., 2] < 0)]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(below))
    below = np.asarray(cloud.voxel_down_sample(FLOOR_VOXEL_M).points)
    if len(below) > FLOOR_SAMPLE:
        pick = np.random.default_rng(0).choice(len(below), FLOOR_SAMPLE, replace=False)
        below = below[np.sort(pick)]
    if len(below) < MIN_FLOOR_VOXELS:
        return None
    ransac = RANSACRegressor(
        LinearRegression(),
        min_samples=3,
        residual_threshold=FLOOR_TOLERANCE_M,
        max_trials=1000,  # a cap: it stops once a consensus this large is 99 % certain
        random_state=0,
    )
    try:
        ransac.fit(below[:, :2], below[:, 2])
    except ValueError:  # no consensus at all
        return None
    inliers = int(ransac.inlier_mask_.sum())
    if inliers < max(MIN_FLOOR_VOXELS, MIN_FLOOR_SHARE * len(below)):
        return None
    (a, b), z0 = ransac.estimator_.coef_, float(ransac.estimator_.intercept_)
    length = float(np.sqrt(1.0 + a * a + b * b))
    if np.degrees(np.arccos(1.0 / length)) > MAX_FLOOR_TILT_DEG:
        return None
    normal = np.array([-a, -b, 1.0]) / length
    offset = -z0 / length
    theta = scan.image_theta[:, None]
    phi = scan.phi  # image columns follow phi in file order
    # Eq. (1): p = rho (cos t sin(f - e), cos t cos(f - e), sin t) + c (sin f, cos f, 0).
    shifted = phi - scan.epsilon
    per_metre = np.cos(theta) * (normal[0] * np.sin(shifted) + normal[1] * np.cos(shifted))
    per_metre += normal[2] * np.sin(theta)
    at_zero = scan.c * (normal[0] * np.sin(phi) + normal[1] * np.cos(phi)) + offset
    return Floor(per_metre, at_zero, normal, float(offset))


def box_edge_heights(boxes, depth: np.ndarray, floor: Floor, ranges=None) -> np.ndarray:
    """float64 ``(n, 2)``: the heights above the floor (m) of each box's bottom and top
    pixel rows, at the box's range (:func:`~models.detection.range_gate.box_ranges`),
    in its centre column; NaN for a box without a range.

    boxes : ``(n, 4)`` ``[x0, y0, x1, y1]`` pixel edges; depth : ``(H, W)`` metres;
    ranges : the boxes' ``box_ranges`` when already known
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n_rows, n_cols = depth.shape
    ranges = box_ranges(boxes, depth) if ranges is None else ranges
    bottom = np.clip(np.ceil(boxes[:, 3]) - 1, 0, n_rows - 1).astype(np.int64)
    top = np.clip(np.floor(boxes[:, 1]), 0, n_rows - 1).astype(np.int64)
    centre = np.clip(np.floor((boxes[:, 0] + boxes[:, 2]) / 2), 0, n_cols - 1).astype(np.int64)
    return np.stack(
        [floor.heights(bottom, centre, ranges), floor.heights(top, centre, ranges)], axis=1
    )


def fit_height_gates(heights, labels, label_classes) -> np.ndarray:
    """float64 ``(L, 4)``: per label the low/high bottom-edge and low/high top-edge
    heights (m), :data:`~models.detection.range_gate.GATE_QUANTILES` of the training
    objects of its *class* (a class stands at one height whatever the view, and the views
    of a multiview detector have few objects each). A class without a measured object
    gets ``[-inf, inf, -inf, inf]`` (no gate).

    heights : ``(n, 2)`` :func:`box_edge_heights` of the training objects; labels :
    ``(n,)`` their labels ``1..L``; label_classes : ``(L,)`` class of each label
    """
    heights = np.asarray(heights, dtype=np.float64).reshape(-1, 2)
    label_classes = np.asarray(label_classes, dtype=np.int64).reshape(-1)
    object_classes = label_classes[np.asarray(labels, dtype=np.int64).reshape(-1) - 1]
    gates = np.tile([-np.inf, np.inf, -np.inf, np.inf], (len(label_classes), 1))
    measured = np.isfinite(heights).all(axis=1)
    for c in np.unique(label_classes):
        mine = heights[measured & (object_classes == c)]
        if len(mine):
            low, high = np.quantile(mine, GATE_QUANTILES, axis=0)
            gates[label_classes == c] = [low[0], high[0], low[1], high[1]]
    return gates


def gate(gates: np.ndarray, depth: np.ndarray, floor: Floor, margin: float = HEIGHT_MARGIN_M):
    """The ``keep`` callable of :func:`models.detection.hough.detect`: a candidate of
    label ``k`` is kept when its box's bottom and top edges lie in ``gates[k - 1]``
    widened by ``margin`` (m); boxes without a range are kept. The callable takes the
    boxes' ranges as ``ranges`` when they are known."""

    def keep(candidates, ranges=None) -> np.ndarray:
        if len(candidates.scores) == 0:
            return np.zeros(0, dtype=bool)
        heights = box_edge_heights(candidates.boxes, depth, floor, ranges)
        bounds = gates[candidates.labels - 1]
        inside = (heights >= bounds[:, [0, 2]] - margin) & (heights <= bounds[:, [1, 3]] + margin)
        return ~np.isfinite(heights).all(axis=1) | inside.all(axis=1)

    return keep
