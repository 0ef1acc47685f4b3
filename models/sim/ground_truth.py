"""Ground truth of a simulated capture: boxes, views, LabelMe documents.

Boxes are the *visible extent* of an instance in the image: the tightest
``[x0, y0, x1, y1]`` (x = column, y = row, exclusive ends) around its pixels, as a
careful annotator would draw them on the BA image. Views follow DESIGN.md: ``V`` views
evenly spaced over 360 deg, view 0 = the object's front facing the sensor, counting up
counter-clockwise as the object turns (seen from above).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from models.sim.world import STRUCTURE_LABELS, SimObject

LABELME_VERSION = "5.0.1"


def instance_boxes(instance_image: np.ndarray, instances) -> dict[int, list[int]]:
    """Visible-extent boxes of the given instance ids in an instance image (rows, cols).

    Instances without a pixel are left out.
    """
    instance_image = np.asarray(instance_image)
    wanted = np.asarray(sorted(instances), dtype=instance_image.dtype)
    if wanted.size == 0:
        return {}
    lookup = np.searchsorted(wanted, instance_image)
    lookup = np.clip(lookup, 0, wanted.size - 1)
    labels = np.where(wanted[lookup] == instance_image, lookup + 1, 0)
    boxes = {}
    for position, found in enumerate(ndimage.find_objects(labels, max_label=wanted.size)):
        if found is None:
            continue
        rows, cols = found
        boxes[int(wanted[position])] = [cols.start, rows.start, cols.stop, rows.stop]
    return boxes


def view_index(object_yaw: float, object_xy, sensor_xy, n_views: int) -> int:
    """The view label of an object seen from ``sensor_xy`` (world metres).

    How far the object's front (+x of its frame, at ``object_yaw``) is turned
    counter-clockwise from facing the sensor, split into ``n_views`` sectors centred on
    0, 360/V, ...: 0 when the front faces the sensor, and turning the object by +90 deg
    adds V/4 (mod V).
    """
    dx, dy = np.asarray(sensor_xy, float) - np.asarray(object_xy, float)
    relative = object_yaw - np.arctan2(dy, dx)
    sector = 2 * np.pi / n_views
    return int(np.round(np.mod(relative, 2 * np.pi) / sector)) % n_views


def labelme_document(
    shapes: list[dict], image_height: int, image_width: int, image_path: str
) -> dict:
    """A LabelMe 5 annotation of rectangles.

    ``shapes``: dicts with ``label``, ``box`` ([x0, y0, x1, y1] pixel edges), an
    optional ``view`` and an optional ``difficult`` (written as the shape's LabelMe
    flag when true); LabelMe stores a rectangle as its two corner points.
    """
    return {
        "version": LABELME_VERSION,
        "flags": {},
        "shapes": [
            {
                "label": shape["label"],
                "points": [
                    [float(shape["box"][0]), float(shape["box"][1])],
                    [float(shape["box"][2]), float(shape["box"][3])],
                ],
                "group_id": None,
                "description": "" if shape.get("view") is None else f"view={shape['view']}",
                "shape_type": "rectangle",
                "flags": {"difficult": True} if shape.get("difficult") else {},
            }
            for shape in shapes
        ],
        "imagePath": image_path,
        "imageData": None,
        "imageHeight": int(image_height),
        "imageWidth": int(image_width),
    }


def class_image(
    instance_image: np.ndarray, labels: list[str], class_names: tuple[str, ...]
) -> np.ndarray:
    """Per-pixel class (uint8 index into ``class_names``) of an instance image.

    ``class_names[0]`` is the background (instance -1); labels not in ``class_names``
    map to ``"structure"`` (walls, floor, ...) or ``"clutter"``, which must be in it.
    """

    def index(label: str) -> int:
        if label in class_names:
            return class_names.index(label)
        return class_names.index("structure" if label in STRUCTURE_LABELS else "clutter")

    lookup = np.array([index(label) for label in labels] + [0], dtype=np.uint8)
    return lookup[instance_image]  # -1 picks the trailing background entry


def sample_surface(mesh, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` points uniformly on a triangle mesh's surface (area-weighted), (count, 3).

    Open3D's own sampler takes no seed; this one is deterministic given ``rng``.
    """
    vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    corners = vertices[triangles]  # (n_triangles, 3, 3)
    areas = 0.5 * np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    chosen = rng.choice(len(triangles), size=count, p=areas / areas.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    a, b, c = corners[chosen, 0], corners[chosen, 1], corners[chosen, 2]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def surface_points(obj: SimObject, count_per_part: int, rng: np.random.Generator) -> np.ndarray:
    """Points sampled uniformly on every part of a placed object, world frame (n, 3)."""
    return np.concatenate(
        [
            sample_surface(mesh, count_per_part, rng)
            for mesh, _ in obj.world_meshes()
            if mesh.has_triangles()
        ]
    )
