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

    ``shapes``: dicts with ``label``, ``box`` ([x0, y0, x1, y1] pixel edges) and an
    optional ``view``; LabelMe stores a rectangle as its two corner points.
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
                "flags": {},
            }
            for shape in shapes
        ],
        "imagePath": image_path,
        "imageData": None,
        "imageHeight": int(image_height),
        "imageWidth": int(image_width),
    }
