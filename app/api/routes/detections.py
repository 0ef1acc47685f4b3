"""Detection on stored scans: ``/v1/scans/{id}/detections`` and, for a scan not yet
uploaded, ``/v1/detect``. Detection runs in the worker pool; the request waits for it
(plain ``def`` endpoints, in FastAPI's thread pool) and the result is stored.

These endpoints commit before waiting (see :mod:`app.services.detections`), and
``/v1/detect`` commits the scan first: it stays stored whatever happens to its detection.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Request, Response
from sqlalchemy.orm import Session

from app.api.deps import BlobStoreDep, DispatcherDep, SessionDep, SettingsDep
from app.api.params import SCAN_UPLOAD_BODY, SCAN_UPLOAD_ERRORS, ScanId, uploaded_file
from app.blobstore import BlobStore
from app.dispatcher import Dispatcher
from app.repositories import detections as detections_repo
from app.schemas import DetectionPublic, DetectionsPublic, ErrorMessage
from app.services.detections import plan_detection, run_detection, store_detection
from app.services.detectors import DEFAULT_DETECTOR, REFERENCE_PATTERN
from app.services.scans import get_scan_row, store_scan
from app.settings import Settings
from models.detection.detector import GATES
from workers.detectors import THRESHOLD_LIMIT, DetectionOptions

router = APIRouter(tags=["detections"])

DetectorReference = Annotated[
    str,
    Query(
        pattern=REFERENCE_PATTERN,
        description="The detector to run: NAME (its highest version), NAME:VERSION or NAME:ALIAS.",
    ),
]


def detection_options(
    threshold: Annotated[
        float | None,
        Query(
            ge=-THRESHOLD_LIMIT,
            le=THRESHOLD_LIMIT,
            allow_inf_nan=False,
            description="Peak threshold on the voting score instead of the detector's "
            "(a finite number).",
        ),
    ] = None,
    reclassify: Annotated[
        bool,
        Query(description="Run the second stage, where the detector has one."),
    ] = True,
    calibrated: Annotated[
        bool,
        Query(
            description="Rank by calibrated log-odds, where the detector is calibrated; "
            "false ranks by the voting score."
        ),
    ] = True,
    skip_gate: Annotated[
        list[Literal[GATES]] | None,
        Query(description="A gate of the detector not to apply (repeatable)."),
    ] = None,
    keep_rejected: Annotated[
        bool,
        Query(
            description="Keep the boxes the second stage rejects (stage rejected), scored "
            "below every kept box."
        ),
    ] = False,
    max_detections: Annotated[
        int | None,
        Query(
            ge=1,
            description="Pass at most this many of the voting stage's best boxes on, "
            "instead of the detector's max_detections.",
        ),
    ] = None,
) -> DetectionOptions:
    """The per-request :class:`~workers.detectors.DetectionOptions`, as ``scandet
    detect``'s flags; the result's ``settings`` says what ran."""
    return DetectionOptions(
        threshold=threshold,
        reclassify=reclassify,
        calibrated=calibrated,
        skip_gates=tuple(skip_gate or ()),
        keep_rejected=keep_rejected,
        max_detections=max_detections,
    )


OptionsDep = Annotated[DetectionOptions, Depends(detection_options)]

_DETECTION_ERRORS = {
    404: {"model": ErrorMessage, "description": "No such scan or detector."},
    500: {"model": ErrorMessage, "description": "A stored file no longer reads."},
    503: {
        "model": ErrorMessage,
        "description": "The default detector is still being trained (Retry-After), its "
        "training failed, or the worker running the task died.",
    },
    504: {"model": ErrorMessage, "description": "Detection outran SCANDET_DETECT_TIMEOUT_S."},
}


def _detect(
    request: Request,
    response: Response,
    session: Session,
    blobs: BlobStore,
    dispatcher: Dispatcher,
    settings: Settings,
    scan_id: str,
    detector: str,
    options: DetectionOptions,
) -> DetectionPublic:
    plan = plan_detection(session, blobs, settings, scan_id, detector, options)
    session.commit()  # no transaction stays open while the worker detects
    result = run_detection(dispatcher, settings, plan)
    row = store_detection(session, plan, result)
    response.headers["Location"] = str(request.url_for("list_detections", scan_id=row.scan_id))
    return DetectionPublic.from_row(row)


@router.post(
    "/scans/{scan_id}/detections",
    status_code=201,
    summary="Detect objects in a stored scan",
    description="Runs the detector on the scan in the worker pool (both stages and the "
    "object's points, mask and 3-D box for each detection) and stores the result.",
    responses=_DETECTION_ERRORS,
)
def detect_in_scan(
    scan_id: ScanId,
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    dispatcher: DispatcherDep,
    settings: SettingsDep,
    options: OptionsDep,
    detector: DetectorReference = DEFAULT_DETECTOR,
) -> DetectionPublic:
    return _detect(
        request, response, session, blobs, dispatcher, settings, scan_id, detector, options
    )


@router.post(
    "/detect",
    status_code=201,
    summary="Upload a scan and detect objects in it",
    description="Stores the scan (as POST /v1/scans does, same id for the same bytes), "
    "then detects as POST /v1/scans/{scan_id}/detections does. The scan stays stored "
    "whatever happens to its detection.",
    responses={
        **_DETECTION_ERRORS,
        **SCAN_UPLOAD_ERRORS,
    },
    openapi_extra={"requestBody": SCAN_UPLOAD_BODY},
)
def upload_and_detect(
    data: Annotated[bytes, Depends(uploaded_file)],
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    dispatcher: DispatcherDep,
    settings: SettingsDep,
    options: OptionsDep,
    detector: DetectorReference = DEFAULT_DETECTOR,
) -> DetectionPublic:
    stored = store_scan(
        session, blobs, data, settings.max_uncompressed_bytes, settings.max_scan_cells
    )
    session.commit()  # the scan is kept whatever happens to its detection
    scan_id = stored.row.id
    return _detect(
        request, response, session, blobs, dispatcher, settings, scan_id, detector, options
    )


@router.get(
    "/scans/{scan_id}/detections",
    summary="The detection results stored for a scan, oldest first",
    responses={404: {"model": ErrorMessage, "description": "No scan with this id."}},
)
def list_detections(scan_id: ScanId, session: SessionDep) -> DetectionsPublic:
    get_scan_row(session, scan_id)
    rows = detections_repo.for_scan(session, scan_id)
    return DetectionsPublic(data=[DetectionPublic.from_row(r) for r in rows], count=len(rows))
