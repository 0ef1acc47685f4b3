"""Datasets uploaded over HTTP: named sets of stored scans with their LabelMe
annotations and splits, and what a training or evaluation task needs to see them as a
dataset folder (DESIGN.md).

An item is validated when it is put: its scan must be stored, its annotation must be
LabelMe as :func:`~models.dataset.labelme.parse_annotation` reads it, of the scan's
image size, with every box inside the image. Labels that no detector class names are
kept and reported, as ``scandet train`` reports them.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path

from sqlalchemy.orm import Session

from app.blobstore import BlobStore
from app.errors import ConflictError, NotFoundError, RejectedError
from app.repositories import datasets as datasets_repo
from app.repositories import scans as scans_repo
from app.services.detectors import NAME_PATTERN
from app.settings import Settings
from app.tables import DatasetItemRow, DatasetRow
from models.dataset.labelme import AnnotationError, parse_annotation

#: Dataset names follow the detector names' rule.
DATASET_NAME_PATTERN = NAME_PATTERN
#: Item names become file names (``NAME.npz``, ``NAME.json``): no separators, no dot first.
ITEM_NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}"
#: The splits an item can belong to (or none).
SPLITS = ("train", "test")
#: Item names the dataset folder uses for itself (``dataset.json``).
RESERVED_ITEM_NAMES = ("dataset",)


def get_dataset(session: Session, name: str) -> DatasetRow:
    row = datasets_repo.get(session, name)
    if row is None:
        raise NotFoundError(f"no dataset {name}")
    return row


def create_dataset(session: Session, name: str, n_views: int) -> tuple[DatasetRow, bool]:
    """The dataset ``name`` whose annotations count ``n_views`` views per class,
    created if it is new; and whether it was. :class:`~app.errors.ConflictError` when it
    exists with another view count."""
    row = datasets_repo.get(session, name)
    if row is not None:
        if row.n_views != n_views:
            raise ConflictError(f"dataset {name} exists with n_views={row.n_views}")
        return row, False
    row = DatasetRow(name=name, n_views=n_views)
    session.add(row)
    session.flush()
    return row, True


def put_item(
    session: Session,
    dataset: DatasetRow,
    name: str,
    scan_id: str,
    annotation: dict,
    split: str | None,
) -> tuple[DatasetItemRow, bool]:
    """Store (or replace) item ``name`` of ``dataset``: the stored scan ``scan_id``
    annotated by the LabelMe document ``annotation``, in ``split`` (or none). Returns
    the row and whether it is new. Raises :class:`~app.errors.RejectedError`."""
    if name in RESERVED_ITEM_NAMES:
        raise RejectedError(f"item name {name!r} is reserved")
    scan = scans_repo.get(session, scan_id)
    if scan is None:
        raise RejectedError(f"scan_id: no scan with id {scan_id}")
    try:
        parsed = parse_annotation(annotation, "annotation")
    except AnnotationError as exc:
        raise RejectedError(str(exc)) from None
    # Images of a scan are n_beam rows by n_rot columns (DESIGN.md).
    if (parsed.image_height, parsed.image_width) != (scan.n_beam, scan.n_rot):
        raise RejectedError(
            f"annotation: imageHeight x imageWidth {parsed.image_height}x"
            f"{parsed.image_width} differs from the scan's images {scan.n_beam}x{scan.n_rot}"
        )
    for index, obj in enumerate(parsed.objects):
        if obj.view is not None and obj.view >= dataset.n_views:
            raise RejectedError(
                f"annotation: shapes[{index}] ({obj.label!r}) has view={obj.view}; dataset "
                f"{dataset.name} counts {dataset.n_views} views (0..{dataset.n_views - 1})"
            )
        x0, y0, x1, y1 = obj.box
        if x0 < 0 or y0 < 0 or x1 > scan.n_rot or y1 > scan.n_beam:
            raise RejectedError(
                f"annotation: shapes[{index}] ({obj.label!r}) box [{x0:g}, {y0:g}, {x1:g}, "
                f"{y1:g}] is outside the {scan.n_rot}x{scan.n_beam} image"
            )
    row = datasets_repo.get_item(session, dataset.id, name)
    created = row is None
    if created:
        row = DatasetItemRow(dataset_id=dataset.id, name=name)
        session.add(row)
    row.scan_id, row.annotation, row.split = scan_id, annotation, split
    session.flush()
    return row, created


def item_labels(row: DatasetItemRow) -> dict[str, int]:
    """Shapes per label of an item."""
    return dict(Counter(shape["label"] for shape in row.annotation["shapes"]))


def dataset_counts(session: Session, dataset: DatasetRow) -> dict:
    """``items``, ``splits`` (items per split, ``none`` for unmarked) and ``labels``
    (shapes per label) of ``dataset``."""
    items = datasets_repo.items(session, dataset.id)
    labels: Counter[str] = Counter()
    for item in items:
        labels.update(item_labels(item))
    splits = Counter(item.split or "none" for item in items)
    return {"items": len(items), "splits": dict(splits), "labels": dict(sorted(labels.items()))}


def dataset_task_input(
    session: Session, blobs: BlobStore, settings: Settings, dataset: DatasetRow
) -> tuple[str, list[dict]]:
    """What :func:`~workers.tasks.write_dataset_folder` takes for ``dataset`` as it is
    now (besides its ``n_views``): the folder (named after the dataset and a digest of
    its content, so a changed dataset gets a new folder and an unchanged one is written
    once) and the items.
    Raises :class:`~app.errors.RejectedError` for an empty dataset."""
    rows = datasets_repo.items(session, dataset.id)
    if not rows:
        raise RejectedError(f"dataset {dataset.name} has no items")
    items = [
        {
            "name": row.name,
            "scan_path": str(blobs.path(row.scan_id)),  # a scan's blob key is its id
            "scan_sha256": row.scan_id,
            "annotation": row.annotation,
            "split": row.split,
        }
        for row in rows
    ]
    digest = hashlib.sha256(f"n_views={dataset.n_views}\n".encode())
    for item in items:
        content = [item["name"], item["scan_sha256"], item["annotation"], item["split"]]
        digest.update(json.dumps(content, sort_keys=True).encode() + b"\n")
    folder = Path(settings.data_dir) / "datasets" / "uploaded"
    return str(folder / f"{dataset.name}-{digest.hexdigest()[:16]}"), items
