"""Contact sheets: a dataset's images in a grid with their boxes and labels drawn on,
for looking at a simulator preset or a user's annotations at a glance."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from models.dataset.labelme import Annotation, read_annotation
from models.scan.formats.npz import read_npz
from models.scan.images import bearing_angle_to_uint8, render_scan_images

#: BGR colours of the classes; anything else is drawn in grey.
LABEL_COLOURS = {
    "chair": (40, 40, 230),
    "monitor": (40, 200, 40),
    "desk": (230, 120, 30),
    "sofa": (200, 40, 200),
    "cabinet": (30, 200, 230),
}
THUMB_WIDTH = 360


def dataset_items(folder: Path) -> list[tuple[Path, Path]]:
    """(image source, annotation) pairs of a dataset folder, sorted by name: a scan
    ``NAME.npz`` or a colour frame ``NAME.color.png`` / ``.color.jpg`` beside each
    ``NAME.json``."""
    items = []
    for annotation in sorted(Path(folder).glob("*.json")):
        stem = annotation.name[: -len(".json")]
        for candidate in (f"{stem}.npz", f"{stem}.color.png", f"{stem}.color.jpg"):
            if (annotation.parent / candidate).is_file():
                items.append((annotation.parent / candidate, annotation))
                break
    return items


def _image_of(source: Path) -> np.ndarray:
    """The picture to draw on, BGR uint8: the BA image of a scan, or the colour frame."""
    if source.suffix == ".npz":
        gray = bearing_angle_to_uint8(render_scan_images(read_npz(source)).bearing_angle)
        return cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    image = cv2.imread(str(source), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"{source}: OpenCV cannot read this image")
    return image


def draw_annotation(image: np.ndarray, annotation: Annotation, scale: float = 1.0) -> None:
    """Draw every box and its "label vK" onto ``image`` (BGR, modified in place)."""
    for obj in annotation.objects:
        colour = LABEL_COLOURS.get(obj.label, (160, 160, 160))
        x0, y0, x1, y1 = (int(round(v * scale)) for v in obj.box)
        cv2.rectangle(image, (x0, y0), (x1 - 1, y1 - 1), colour, 1)
        text = obj.label if obj.view is None else f"{obj.label} v{obj.view}"
        cv2.putText(
            image,
            text,
            (x0 + 2, max(y0 + 10, 10)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35,
            colour,
            1,
            cv2.LINE_AA,
        )


def contact_sheet(folder: Path, columns: int = 4, limit: int = 24) -> np.ndarray:
    """The first ``limit`` items of a dataset folder as one BGR image."""
    items = dataset_items(folder)[:limit]
    if not items:
        raise ValueError(f"{folder}: no NAME.json with a NAME.npz or NAME.color.png beside it")
    tiles = []
    for source, annotation_path in items:
        image = _image_of(source)
        scale = THUMB_WIDTH / image.shape[1]
        image = cv2.resize(
            image,
            (THUMB_WIDTH, max(1, round(image.shape[0] * scale))),
            interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST,
        )
        draw_annotation(image, read_annotation(annotation_path), scale)
        cv2.putText(
            image,
            source.stem,
            (3, image.shape[0] - 4),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        tiles.append(image)
    height = max(tile.shape[0] for tile in tiles)
    padded = [
        cv2.copyMakeBorder(t, 0, height - t.shape[0], 0, 0, cv2.BORDER_CONSTANT) for t in tiles
    ]
    blank = np.zeros_like(padded[0])
    rows = [padded[i : i + columns] for i in range(0, len(padded), columns)]
    rows[-1] = rows[-1] + [blank] * (columns - len(rows[-1])) if len(rows) > 1 else rows[-1]
    return np.vstack([np.hstack(row) for row in rows])
