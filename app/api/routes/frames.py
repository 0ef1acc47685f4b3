"""``/v1/frames``: segment an uploaded RGB-D frame into object hypotheses, or segment it
and recognise each hypothesis with a stored recognizer (paper 001). The frame's files
are the parts of one multipart body; it runs in the worker pool while the request
waits. Frames and results are not stored."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request

from app.api.deps import DispatcherDep, SessionDep, SettingsDep
from app.api.params import BINARY_SCHEMA, UPLOAD_ERRORS
from app.schemas import ErrorMessage, FrameRecognition, FrameSegmentation
from app.services.detectors import REFERENCE_PATTERN
from app.services.frames import (
    FRAME_PARTS,
    REQUIRED_PARTS,
    decode_uploaded_frame,
    plan_recognition,
    recognize_uploaded_frame,
    segment_uploaded_frame,
)
from app.upload import MULTIPART_FORM, read_upload_parts

router = APIRouter(prefix="/frames", tags=["frames"])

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
_FRAME_ERRORS = {
    **UPLOAD_ERRORS,
    415: {"model": ErrorMessage, "description": "Not multipart/form-data."},
    422: {
        "model": ErrorMessage,
        "description": "A part is missing or does not decode, the parts do not fit together, "
        "the frame is over SCANDET_MAX_FRAME_PIXELS, or (recognitions) the model named is "
        "not a recognizer.",
    },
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
    "and removed, the rest grouped by region growing on the floor plane; walls apart.",
    responses=_FRAME_ERRORS,
    openapi_extra={"requestBody": FRAME_UPLOAD_BODY},
)
def segment_frame(
    parts: FrameParts, dispatcher: DispatcherDep, settings: SettingsDep
) -> FrameSegmentation:
    frame = decode_uploaded_frame(parts, settings)
    return FrameSegmentation(**segment_uploaded_frame(dispatcher, settings, frame))


@router.post(
    "/recognitions",
    summary="Segment an RGB-D frame and recognise each object hypothesis",
    description="Segments as /v1/frames/segmentations, then describes each hypothesis "
    "(SIFT and hue bags of words, surflet histogram, as the recognizer was trained) and "
    "classifies it with the recognizer's perceptron; below its rejection threshold a "
    "hypothesis gets no label.",
    responses={
        **_FRAME_ERRORS,
        404: {"model": ErrorMessage, "description": "No such recognizer."},
        500: {"model": ErrorMessage, "description": "The stored recognizer no longer reads."},
    },
    openapi_extra={"requestBody": FRAME_UPLOAD_BODY},
)
def recognize_frame(
    parts: FrameParts,
    session: SessionDep,
    dispatcher: DispatcherDep,
    settings: SettingsDep,
    recognizer: Annotated[
        str,
        Query(
            pattern=REFERENCE_PATTERN,
            description="The recognizer: NAME (its highest version), NAME:VERSION or "
            "NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.",
        ),
    ],
    threshold: Annotated[
        float | None,
        Query(ge=0.0, le=1.0, description="Rejection threshold instead of the recognizer's."),
    ] = None,
) -> FrameRecognition:
    plan = plan_recognition(session, settings, recognizer)
    session.commit()  # no transaction stays open while the worker recognises
    frame = decode_uploaded_frame(parts, settings)
    return FrameRecognition(
        **recognize_uploaded_frame(dispatcher, settings, plan, frame, threshold)
    )
