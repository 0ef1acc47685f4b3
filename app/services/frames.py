"""RGB-D frames uploaded for segmentation or recognition (paper 001): the upload is
decoded and checked here, in the request, then segmented or recognised in the worker
pool. Frames and their results are not stored."""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.dispatcher import Dispatcher
from app.errors import RejectedError, StorageIntegrityError
from app.services.detectors import detector_file, find_detector
from app.settings import Settings
from models.rgbd.frame import FrameError, RGBDFrame, decode_frame
from models.rgbd.recognition import COLOUR_MODALITIES
from workers.tasks import StoredFileError, recognize_frame_task, segment_frame_task

#: The multipart parts of a frame upload, and those it needs.
FRAME_PARTS = ("color", "depth", "intrinsics", "pose")
REQUIRED_PARTS = ("depth", "intrinsics", "pose")


def decode_uploaded_frame(parts: dict[str, bytes], settings: Settings) -> RGBDFrame:
    """The frame of an upload's parts, at most ``settings.max_frame_pixels``, with a
    usable pose; :class:`RejectedError` naming the part that is wrong."""
    names = {name: f"part '{name}'" for name in FRAME_PARTS}
    try:
        frame = decode_frame(parts, names, "the frame", settings.max_frame_pixels)
        frame.floor_plane()
    except FrameError as exc:
        raise RejectedError(str(exc)) from None
    return frame


def segment_uploaded_frame(dispatcher: Dispatcher, settings: Settings, frame: RGBDFrame) -> dict:
    """``scandet segment --json``'s result for ``frame``, computed in the pool."""
    try:
        return dispatcher.run_for_request(
            "segmenting the frame", segment_frame_task, frame, timeout_s=settings.detect_timeout_s
        )
    except ValueError as exc:  # the frame's geometry, e.g. too many region-growing cells
        raise RejectedError(f"the frame cannot be segmented: {exc}") from None


@dataclass(frozen=True)
class PlannedRecognizer:
    """What a recognition task needs: plain values, no rows."""

    name: str
    path: str
    colour_modalities: tuple[str, ...]


def plan_recognition(session: Session, settings: Settings, reference: str) -> PlannedRecognizer:
    """The recognizer ``reference`` names (``NAME``, ``NAME:VERSION``, ``NAME:ALIAS``)."""
    row = find_detector(session, reference, kind="recognizer")
    modalities = row.metadata_json.get("settings", {}).get("modalities", [])
    return PlannedRecognizer(
        f"{row.name}:{row.version}",
        str(detector_file(settings, row)),
        tuple(m for m in modalities if m in COLOUR_MODALITIES),
    )


def recognize_uploaded_frame(
    dispatcher: Dispatcher,
    settings: Settings,
    plan: PlannedRecognizer,
    frame: RGBDFrame,
    threshold: float | None,
) -> dict:
    """The recognition result of ``plan``'s recognizer on ``frame``, computed in the
    pool."""
    if frame.color is None and plan.colour_modalities:
        raise RejectedError(
            f"{plan.name} describes colour ({', '.join(plan.colour_modalities)}): the upload "
            "needs a 'color' part"
        )
    try:
        return dispatcher.run_for_request(
            f"recognising with {plan.name}",
            recognize_frame_task,
            plan.path,
            plan.name,
            frame,
            threshold,
            timeout_s=settings.detect_timeout_s,
        )
    except StoredFileError as exc:
        raise StorageIntegrityError(
            f"the stored file of recognizer {plan.name} cannot be read"
        ) from exc
    except ValueError as exc:  # the frame's geometry, e.g. too many region-growing cells
        raise RejectedError(f"the frame cannot be recognised: {exc}") from None
