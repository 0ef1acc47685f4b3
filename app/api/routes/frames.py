"""``/v1/frames``: store RGB-D frames, segment them into object hypotheses, and recognise
each hypothesis with a stored recognizer (paper 001). A frame's files are the parts of
one multipart body; the work runs in the worker pool while the request waits.
Recognitions are stored with their frame (like detections with their scan);
segmentations are answered, not stored. The recognition endpoints commit before they
wait, as the detection endpoints do (:mod:`app.api.routes.detections`)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response
from sqlalchemy.orm import Session

from app.api.deps import BlobStoreDep, DispatcherDep, SessionDep, SettingsDep
from app.api.params import BINARY_SCHEMA, UPLOAD_ERRORS, FrameId
from app.dispatcher import Dispatcher
from app.repositories import frames as frames_repo
from app.schemas import (
    ErrorMessage,
    FramePublic,
    FrameSegmentation,
    RecognitionPublic,
    RecognitionsPublic,
)
from app.services.detectors import REFERENCE_PATTERN
from app.services.frames import (
    FRAME_PARTS,
    REQUIRED_PARTS,
    decode_uploaded_frame,
    get_frame_row,
    load_frame,
    plan_recognition,
    recognize_uploaded_frame,
    segment_uploaded_frame,
    store_frame,
    store_recognition,
)
from app.settings import Settings
from app.tables import FrameRow
from app.upload import MULTIPART_FORM, read_upload_parts
from models.rgbd.frame import RGBDFrame

router = APIRouter(prefix="/frames", tags=["frames"])

_NOT_FOUND = {404: {"model": ErrorMessage, "description": "No frame with this id."}}

_PART_DESCRIPTIONS = {
    "color": "Colour image, PNG or JPEG, the depth's size (needed by recognizers that "
    "describe colour).",
    "depth": "Depth along the optical axis: 16-bit PNG in millimetres (0 = none), or a 2-D "
    ".npy of floats in metres.",
    "intrinsics": 'JSON {"fx", "fy", "cx", "cy", "width", "height"} (pixels).',
    "pose": 'JSON {"height_m", "pitch_deg", "roll_deg"}: the camera over the floor '
    "(pitch negative looking down). The segmentation removes the floor it implies.",
}
FRAME_UPLOAD_BODY = {
    "required": True,
    "description": "The frame's files as the parts of a multipart form; the body's size is "
    "limited while it streams (413).",
    "content": {
        MULTIPART_FORM: {
            "schema": {
                "type": "object",
                "required": list(REQUIRED_PARTS),
                "properties": {
                    name: {**BINARY_SCHEMA, "description": _PART_DESCRIPTIONS[name]}
                    for name in FRAME_PARTS
                },
            }
        }
    },
}
_UPLOAD_ERRORS = {
    **UPLOAD_ERRORS,
    415: {"model": ErrorMessage, "description": "Not multipart/form-data."},
    422: {
        "model": ErrorMessage,
        "description": "A part is missing or does not decode, the parts do not fit together, "
        "or the frame is over SCANDET_MAX_FRAME_PIXELS; nothing stored.",
    },
}
_POOL_ERRORS = {
    503: {"model": ErrorMessage, "description": "The worker running the task died."},
    504: {"model": ErrorMessage, "description": "The task outran SCANDET_DETECT_TIMEOUT_S."},
}


async def uploaded_frame(request: Request, settings: SettingsDep) -> dict[str, bytes]:
    """The frame's parts (:func:`~app.upload.read_upload_parts`)."""
    return await read_upload_parts(request, settings.max_upload_bytes, FRAME_PARTS, REQUIRED_PARTS)


FrameParts = Annotated[dict[str, bytes], Depends(uploaded_frame)]


@router.post(
    "/segmentations",
    summary="Segment an RGB-D frame into object hypotheses",
    description="Paper 001's depth segmentation: the floor the pose implies is refitted "
    "and removed, the rest grouped by region growing on the floor plane; walls apart. "
    "Answered, not stored.",
    responses={**_UPLOAD_ERRORS, **_POOL_ERRORS},
    openapi_extra={"requestBody": FRAME_UPLOAD_BODY},
)
def segment_frame(
    parts: FrameParts, dispatcher: DispatcherDep, settings: SettingsDep
) -> FrameSegmentation:
    frame = decode_uploaded_frame(parts, settings.max_frame_pixels)
    return FrameSegmentation(**segment_uploaded_frame(dispatcher, settings, frame))


RecognizerReference = Annotated[
    str,
    Query(
        pattern=REFERENCE_PATTERN,
        description="The recognizer: NAME (its highest version), NAME:VERSION or "
        "NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.",
    ),
]
Threshold = Annotated[
    float | None,
    Query(ge=0.0, le=1.0, description="Rejection threshold instead of the recognizer's."),
]
_RECOGNIZER_ERRORS = {
    **_POOL_ERRORS,
    404: {"model": ErrorMessage, "description": "No such frame or recognizer."},
    422: {
        "model": ErrorMessage,
        "description": "The model named is not a recognizer, or it describes colour and the "
        "frame has none.",
    },
    500: {"model": ErrorMessage, "description": "A stored frame or recognizer no longer reads."},
}
_RECOGNITION_DESCRIPTION = (
    "Segments as /v1/frames/segmentations, then describes each hypothesis (SIFT and hue "
    "bags of words, surflet histogram, as the recognizer was trained) and classifies it "
    "with the recognizer's perceptron; below its rejection threshold a hypothesis gets no "
    "label. The result is stored with the frame."
)


def _recognize(
    request: Request,
    response: Response,
    session: Session,
    dispatcher: Dispatcher,
    settings: Settings,
    frame_row: FrameRow,
    frame: RGBDFrame,
    recognizer: str,
    threshold: float | None,
) -> RecognitionPublic:
    plan = plan_recognition(session, settings, recognizer)
    session.commit()  # no transaction stays open while the worker recognises
    result = recognize_uploaded_frame(dispatcher, settings, plan, frame, threshold)
    row = store_recognition(session, frame_row, plan, result)
    response.headers["Location"] = str(request.url_for("list_recognitions", frame_id=row.frame_id))
    return RecognitionPublic.from_row(row)


@router.post(
    "",
    status_code=201,
    summary="Upload an RGB-D frame",
    description="Decodes and checks the whole frame before storing its parts; the same "
    "files give the same id (201 new, 200 stored before). Location names the frame.",
    responses={
        200: {"description": "The frame was stored before.", "model": FramePublic},
        201: {"headers": {"Location": {"schema": {"type": "string"}}}},
        **_UPLOAD_ERRORS,
    },
    openapi_extra={"requestBody": FRAME_UPLOAD_BODY},
)
def upload_frame(
    parts: FrameParts,
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    settings: SettingsDep,
) -> FramePublic:
    stored = store_frame(session, blobs, parts, settings)
    response.status_code = 201 if stored.created else 200
    response.headers["Location"] = str(request.url_for("get_frame", frame_id=stored.row.id))
    return FramePublic.from_row(stored.row)


@router.post(
    "/recognitions",
    status_code=201,
    summary="Upload an RGB-D frame and recognise the objects in it",
    description="Stores the frame (as POST /v1/frames does), then recognises as POST "
    "/v1/frames/{frame_id}/recognitions does. " + _RECOGNITION_DESCRIPTION,
    responses={
        **_UPLOAD_ERRORS,
        **_RECOGNIZER_ERRORS,
        422: {
            "model": ErrorMessage,
            "description": "The frame does not decode or fit (nothing stored), or the model "
            "named is not a recognizer, or it describes colour and the frame has none.",
        },
    },
    openapi_extra={"requestBody": FRAME_UPLOAD_BODY},
)
def upload_and_recognize(
    parts: FrameParts,
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    dispatcher: DispatcherDep,
    settings: SettingsDep,
    recognizer: RecognizerReference,
    threshold: Threshold = None,
) -> RecognitionPublic:
    stored = store_frame(session, blobs, parts, settings)
    session.commit()  # the frame is kept whatever happens to its recognition
    args = (session, dispatcher, settings, stored.row, stored.frame, recognizer, threshold)
    return _recognize(request, response, *args)


@router.get("/{frame_id}", summary="A stored frame", responses=_NOT_FOUND)
def get_frame(frame_id: FrameId, session: SessionDep) -> FramePublic:
    return FramePublic.from_row(get_frame_row(session, frame_id))


@router.post(
    "/{frame_id}/recognitions",
    status_code=201,
    summary="Recognise the objects in a stored frame",
    description=_RECOGNITION_DESCRIPTION,
    responses=_RECOGNIZER_ERRORS,
)
def recognize_in_frame(
    frame_id: FrameId,
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    dispatcher: DispatcherDep,
    settings: SettingsDep,
    recognizer: RecognizerReference,
    threshold: Threshold = None,
) -> RecognitionPublic:
    row = get_frame_row(session, frame_id)
    frame = load_frame(blobs, row)
    args = (session, dispatcher, settings, row, frame, recognizer, threshold)
    return _recognize(request, response, *args)


@router.get(
    "/{frame_id}/recognitions",
    summary="The recognitions stored for a frame, oldest first",
    responses=_NOT_FOUND,
)
def list_recognitions(frame_id: FrameId, session: SessionDep) -> RecognitionsPublic:
    get_frame_row(session, frame_id)
    rows = frames_repo.recognitions_of(session, frame_id)
    return RecognitionsPublic(data=[RecognitionPublic.from_row(r) for r in rows], count=len(rows))
