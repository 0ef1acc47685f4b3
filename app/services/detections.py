"""Running a detector version on a stored scan in the worker pool, and keeping the result.

Three steps, so that no database transaction stays open while a worker detects (SQLite
would refuse a write that follows a long read once another writer committed, and an
upload would hold the write lock): :func:`plan_detection` reads the rows,
the caller commits, :func:`run_detection` waits for the worker, and
:func:`store_detection` writes the result.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.blobstore import BlobStore
from app.dispatcher import Dispatcher
from app.errors import StorageIntegrityError
from app.repositories import detections as detections_repo
from app.services.detectors import detector_file, find_detector
from app.services.scans import get_scan_row
from app.settings import Settings
from app.tables import DetectionRow
from workers.detectors import AS_TRAINED, DetectionOptions
from workers.tasks import StoredFileError, detect_stored_scan


@dataclass(frozen=True)
class PlannedDetection:
    """What a detection task needs: plain values, no rows."""

    scan_id: str
    scan_path: str
    detector_id: int
    detector_name: str
    detector_path: str
    options: DetectionOptions


def plan_detection(
    session: Session,
    blobs: BlobStore,
    settings: Settings,
    scan_id: str,
    detector: str,
    options: DetectionOptions = AS_TRAINED,
) -> PlannedDetection:
    """The stored scan ``scan_id`` and detector ``detector`` (``NAME`` or
    ``NAME:VERSION``) to run with ``options``. Raises :class:`~app.errors.NotFoundError` /
    :class:`~app.errors.NotReadyError` (:func:`find_detector`)."""
    scan = get_scan_row(session, scan_id)
    row = find_detector(session, detector)
    return PlannedDetection(
        scan_id=scan.id,
        scan_path=str(blobs.path(scan.blob_key)),
        detector_id=row.id,
        detector_name=f"{row.name}:{row.version}",
        detector_path=str(detector_file(settings, row)),
        options=options,
    )


def run_detection(dispatcher: Dispatcher, settings: Settings, plan: PlannedDetection) -> dict:
    """The detection result of ``plan``, computed in the worker pool.

    Raises :class:`TaskFailedError`: 503 when the worker died or the pool is
    unreachable, 504 when the task outran ``settings.detect_timeout_s``; and
    :class:`StorageIntegrityError` when a stored file no longer reads.
    """
    try:
        return dispatcher.run_for_request(
            f"detecting with {plan.detector_name} on scan {plan.scan_id}",
            detect_stored_scan,
            plan.detector_path,
            plan.detector_name,
            plan.scan_path,
            plan.scan_id,  # a scan's id is the SHA-256 of its blob
            settings.max_uncompressed_bytes,
            plan.options,
            timeout_s=settings.detect_timeout_s,
        )
    except StoredFileError as exc:
        raise StorageIntegrityError(
            f"the stored files of scan {plan.scan_id} or detector {plan.detector_name} "
            "cannot be read"
        ) from exc


def store_detection(session: Session, plan: PlannedDetection, result: dict) -> DetectionRow:
    """Store ``result`` as the detection of ``plan``'s detector on its scan."""
    row = DetectionRow(scan_id=plan.scan_id, detector_id=plan.detector_id, result=result)
    return detections_repo.add(session, row)
