"""Storing uploaded scans and loading them back.

A scan is stored under the SHA-256 of its uploaded bytes: the same bytes always give
the same id, so uploading twice stores one scan. Nothing is stored before the bytes
have passed the full validation of :func:`read_npz_bytes`.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.blobstore import BlobCorruptedError, BlobNotFoundError, BlobStore
from app.errors import NotFoundError, StorageIntegrityError
from app.repositories import scans as scans_repo
from app.tables import ScanRow
from models.scan.formats.npz import read_npz_bytes
from models.scan.polar import PolarScan, ScanValidationError


@dataclass(frozen=True)
class StoredScan:
    """The scan's row, and whether this upload created it (False: it existed)."""

    row: ScanRow
    created: bool


def store_scan(
    session: Session,
    blobs: BlobStore,
    data: bytes,
    max_uncompressed_bytes: int,
    max_cells: int,
) -> StoredScan:
    """Validate an uploaded .npz, then store its bytes and its row.

    Raises :class:`ScanValidationError` (nothing stored) when the bytes are not a valid
    scan; ``max_uncompressed_bytes`` bounds the archive's decompressed size, bytes, and
    ``max_cells`` the scan's n_rot x n_beam.
    """
    scan = read_npz_bytes(data, max_uncompressed_bytes=max_uncompressed_bytes)
    if scan.range.size > max_cells:
        raise ScanValidationError(
            "range",
            f"has {scan.n_rot} x {scan.n_beam} = {scan.range.size} cells, over the limit of "
            f"{max_cells} (SCANDET_MAX_SCAN_CELLS)",
        )
    # The blob goes first: a row is never visible without its bytes. A blob whose row
    # fails to commit is harmless, and the next upload of the same bytes reuses it.
    key = blobs.put(data)
    row = ScanRow(
        id=key,
        blob_key=key,
        size_bytes=len(data),
        n_rot=scan.n_rot,
        n_beam=scan.n_beam,
        valid_fraction=scan.valid_fraction,
        metadata_json=scan.metadata(),
    )
    if scans_repo.add_if_absent(session, row):
        return StoredScan(row, created=True)
    return StoredScan(scans_repo.get(session, key), created=False)


def get_scan_row(session: Session, scan_id: str) -> ScanRow:
    """The row of scan ``scan_id``; :class:`NotFoundError` if there is none."""
    row = scans_repo.get(session, scan_id)
    if row is None:
        raise NotFoundError(f"no scan with id {scan_id}")
    return row


def load_scan(
    session: Session, blobs: BlobStore, scan_id: str, max_uncompressed_bytes: int
) -> PolarScan:
    """The stored scan ``scan_id``, read back from its verified blob.

    Raises :class:`NotFoundError` for an unknown id and :class:`StorageIntegrityError`
    when the stored bytes are missing, damaged or no longer load.
    """
    row = get_scan_row(session, scan_id)
    try:
        data = blobs.get(row.blob_key)
        return read_npz_bytes(data, max_uncompressed_bytes=max_uncompressed_bytes)
    except (BlobNotFoundError, BlobCorruptedError, ScanValidationError) as exc:
        raise StorageIntegrityError(f"the stored data of scan {scan_id} cannot be read") from exc
