"""LabelMe 5 annotations of scan images: reading rectangles and polygons into boxes.

DESIGN.md's dataset contract: ``shapes[]`` with ``label``, ``points``, ``shape_type``
("rectangle" or "polygon") and ``description``, where the object's view, when known,
is ``"view=K"``; ``imageHeight`` / ``imageWidth`` equal the scan's image size. Boxes are
``[x0, y0, x1, y1]`` pixel edges (x1, y1 exclusive): a rectangle's two corners give
them directly, a polygon gives its bounding box.

A shape's LabelMe ``flags`` may mark it ``{"difficult": true}`` (PASCAL VOC's flag, set
with ``labelme --labelflags``): an object too occluded or truncated to be asked of a
detector. Evaluation ignores it and training learns nothing from it
(docs/FORMATS.md).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

_VIEW = re.compile(r"(?:^|[\s,;])view\s*=\s*(-?\d+)")


class AnnotationError(ValueError):
    """An annotation file that does not follow the contract; the message says where."""


@dataclass(frozen=True)
class AnnotatedObject:
    """One shape: its class, box (pixel edges, floats), view (None when unknown) and
    whether it is flagged ``difficult``."""

    label: str
    box: tuple[float, float, float, float]
    view: int | None
    shape_type: str
    difficult: bool = False


@dataclass(frozen=True)
class Annotation:
    """The shapes of one image of ``image_height`` x ``image_width`` pixels."""

    image_height: int
    image_width: int
    objects: tuple[AnnotatedObject, ...]


def _shape_box(points, where: str) -> tuple[float, float, float, float]:
    try:
        xs = [float(point[0]) for point in points]
        ys = [float(point[1]) for point in points]
    except (TypeError, ValueError, IndexError) as exc:
        raise AnnotationError(f"{where}: points must be [[x, y], ...]") from exc
    if len(xs) < 2:
        raise AnnotationError(f"{where}: needs at least two points")
    if not all(math.isfinite(v) for v in xs + ys):
        raise AnnotationError(f"{where}: points must be finite numbers")
    box = (min(xs), min(ys), max(xs), max(ys))
    if box[2] <= box[0] or box[3] <= box[1]:
        raise AnnotationError(f"{where}: the shape has no area ({box})")
    return box


def _difficult(shape: dict, where: str) -> bool:
    flags = shape.get("flags")
    if flags is None:
        return False
    if not isinstance(flags, dict):
        raise AnnotationError(f"{where}: flags must be an object of named booleans")
    difficult = flags.get("difficult", False)
    if not isinstance(difficult, bool):
        raise AnnotationError(f"{where}: flags.difficult must be true or false")
    return difficult


def parse_annotation(document: dict, source: str = "annotation") -> Annotation:
    """Validate a LabelMe document (already parsed JSON)."""
    try:
        height, width = int(document["imageHeight"]), int(document["imageWidth"])
        shapes = document["shapes"]
    except (KeyError, TypeError, ValueError) as exc:
        raise AnnotationError(
            f"{source}: needs integer imageHeight, imageWidth and a shapes list ({exc})"
        ) from exc
    if height < 1 or width < 1 or not isinstance(shapes, list):
        raise AnnotationError(f"{source}: bad image size {height}x{width} or shapes")
    objects = []
    for index, shape in enumerate(shapes):
        where = f"{source}: shapes[{index}]"
        if not isinstance(shape, dict) or not isinstance(shape.get("label"), str):
            raise AnnotationError(f"{where}: needs a string label")
        shape_type = shape.get("shape_type", "polygon")
        if shape_type not in ("rectangle", "polygon"):
            raise AnnotationError(f"{where}: shape_type {shape_type!r} is not rectangle or polygon")
        box = _shape_box(shape.get("points"), where)
        description = shape.get("description")
        if description is not None and not isinstance(description, str):
            raise AnnotationError(f"{where}: description must be a string")
        view_match = _VIEW.search(description or "")
        view = int(view_match.group(1)) if view_match else None
        if view is not None and view < 0:
            raise AnnotationError(f"{where}: view={view} is negative (views count from 0)")
        objects.append(
            AnnotatedObject(shape["label"], box, view, shape_type, _difficult(shape, where))
        )
    return Annotation(height, width, tuple(objects))


def read_annotation(path: str | Path) -> Annotation:
    """Read and validate a LabelMe JSON file."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise AnnotationError(f"{path}: not JSON ({exc})") from exc
    return parse_annotation(document, str(path))
