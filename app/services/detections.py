"""Running a detector version on a stored scan in the worker pool, and keeping the result."""

from __future__ import annotations

from distributed import KilledWorker
from sqlalchemy.orm import Session

from app.blobstore import BlobStore
from app.dispatcher import Dispatcher, TaskTimeoutError
from app.errors import StorageIntegrityError, TaskFailedError
from app.repositories import detections as detections_repo
from app.services.detectors import detector_file, find_detector
from app.services.scans import get_scan_row
from app.settings import Settings
from app.tables import DetectionRow
from models.detection.artifact import ArtifactError
from models.scan.polar import ScanValidationError
from workers.tasks import CorruptedFileError, detect_stored_scan


def detect_on_scan(
    session: Session,
    blobs: BlobStore,
    dispatcher: Dispatcher,
    settings: Settings,
    scan_id: str,
    detector: str,
) -> DetectionRow:
    """Run ``detector`` (``NAME`` or ``NAME:VERSION``) on the stored scan ``scan_id`` in
    the worker pool and store its result.

    Raises :class:`~app.errors.NotFoundError` / :class:`~app.errors.NotReadyError` for
    the scan or detector (:func:`find_detector`), :class:`TaskFailedError` when the
    worker died (503) or the task outran ``settings.detect_timeout_s`` (504), and
    :class:`StorageIntegrityError` when a stored file no longer reads.
    """
    scan = get_scan_row(session, scan_id)
    row = find_detector(session, detector)
    name = f"{row.name}:{row.version}"
    try:
        result = dispatcher.run(
            detect_stored_scan,
            str(detector_file(settings, row)),
            name,
            str(blobs.path(scan.blob_key)),
            scan.blob_key,
            settings.max_uncompressed_bytes,
            timeout_s=settings.detect_timeout_s,
        )
    except TaskTimeoutError as exc:
        raise TaskFailedError(f"detecting with {name} on scan {scan_id}: {exc}", 504) from exc
    except KilledWorker as exc:
        raise TaskFailedError(
            f"the worker detecting with {name} on scan {scan_id} died; try again", 503
        ) from exc
    except (OSError, CorruptedFileError, ArtifactError, ScanValidationError) as exc:
        raise StorageIntegrityError(
            f"the stored files of scan {scan_id} or detector {name} cannot be read"
        ) from exc
    return detections_repo.add(
        session, DetectionRow(scan_id=scan.id, detector_id=row.id, result=result)
    )
