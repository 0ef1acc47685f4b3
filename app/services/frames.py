"""RGB-D frames (paper 001): stored, segmented and recognised. An upload is decoded and
checked in the request, stored part by part in the blob store (the frame's id is a
SHA-256 over its parts, so the same files give the same frame), then segmented or
recognised in the worker pool; recognitions are stored per frame, segmentations are
not (they need no model and are recomputed in a fraction of a second)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.blobstore import BlobCorruptedError, BlobNotFoundError, BlobStore
from app.dispatcher import Dispatcher
from app.errors import NotFoundError, RejectedError, StorageIntegrityError
from app.repositories import frames as frames_repo
from app.services.detectors import detector_file, find_detector
from app.settings import Settings
from app.tables import FrameRow, RecognitionRow
from models.rgbd.frame import FrameError, RGBDFrame, decode_frame
from models.rgbd.recognition import COLOUR_MODALITIES
from workers.tasks import StoredFileError, recognize_frame_task, segment_frame_task

#: The multipart parts of a frame upload, and those it needs.
FRAME_PARTS = ("color", "depth", "intrinsics", "pose")
REQUIRED_PARTS = ("depth", "intrinsics", "pose")


def frame_id(parts: dict[str, bytes]) -> str:
    """The SHA-256 over the parts' names and SHA-256s, in name order."""
    digest = hashlib.sha256()
    for name in sorted(parts):
        digest.update(name.encode() + b"\0" + hashlib.sha256(parts[name]).digest())
    return digest.hexdigest()


@dataclass(frozen=True)
class StoredFrame:
    """The frame's row, the decoded frame, and whether this upload created the row."""

    row: FrameRow
    frame: RGBDFrame
    created: bool


def store_frame(
    session: Session, blobs: BlobStore, parts: dict[str, bytes], settings: Settings
) -> StoredFrame:
    """Decode and check an uploaded frame (:func:`decode_uploaded_frame`, at most
    ``settings.max_frame_pixels``), then store its parts and its row (once: the same
    parts give the same row)."""
    frame = decode_uploaded_frame(parts, settings.max_frame_pixels)
    # The blobs go first: a row is never visible without its bytes.
    keys = {name: blobs.put(data) for name, data in sorted(parts.items())}
    row = FrameRow(
        id=frame_id(parts),
        width=frame.intrinsics["width"],
        height=frame.intrinsics["height"],
        parts=keys,
        size_bytes=sum(map(len, parts.values())),
    )
    if frames_repo.add_if_absent(session, row):
        return StoredFrame(row, frame, created=True)
    return StoredFrame(frames_repo.get(session, row.id), frame, created=False)


def get_frame_row(session: Session, frame_id: str) -> FrameRow:
    """The row of frame ``frame_id``; :class:`NotFoundError` if there is none."""
    row = frames_repo.get(session, frame_id)
    if row is None:
        raise NotFoundError(f"no frame with id {frame_id}")
    return row


def load_frame(blobs: BlobStore, row: FrameRow) -> RGBDFrame:
    """The stored frame of ``row``, read back from its verified blobs (checked at upload,
    so today's size limit does not apply); :class:`StorageIntegrityError` when they are
    missing, damaged or no longer decode."""
    try:
        parts = {name: blobs.get(key) for name, key in row.parts.items()}
        return decode_uploaded_frame(parts, None)
    except (BlobNotFoundError, BlobCorruptedError, RejectedError) as exc:
        raise StorageIntegrityError(f"the stored data of frame {row.id} cannot be read") from exc


def store_recognition(
    session: Session, frame: FrameRow, plan: PlannedRecognizer, result: dict
) -> RecognitionRow:
    """Store ``result`` as the recognition of ``plan``'s recognizer on ``frame``."""
    row = RecognitionRow(frame_id=frame.id, detector_id=plan.id, result=result)
    return frames_repo.add_recognition(session, row)


def decode_uploaded_frame(parts: dict[str, bytes], max_pixels: int | None) -> RGBDFrame:
    """The frame of an upload's parts, at most ``max_pixels`` (None: any size), with a
    usable pose; :class:`RejectedError` naming the part that is wrong."""
    names = {name: f"part '{name}'" for name in FRAME_PARTS}
    try:
        frame = decode_frame(parts, names, "the frame", max_pixels)
        frame.floor_plane()
    except FrameError as exc:
        raise RejectedError(str(exc)) from None
    return frame


def segment_uploaded_frame(dispatcher: Dispatcher, settings: Settings, frame: RGBDFrame) -> dict:
    """``scandet segment --json``'s result for ``frame``, computed in the pool."""
    return dispatcher.run_for_request(
        "segmenting the frame", segment_frame_task, frame, timeout_s=settings.detect_timeout_s
    )


@dataclass(frozen=True)
class PlannedRecognizer:
    """What a recognition task needs: plain values, no rows."""

    id: int
    name: str
    path: str
    colour_modalities: tuple[str, ...]


def plan_recognition(session: Session, settings: Settings, reference: str) -> PlannedRecognizer:
    """The recognizer ``reference`` names (``NAME``, ``NAME:VERSION``, ``NAME:ALIAS``)."""
    row = find_detector(session, reference, kind="recognizer")
    modalities = row.metadata_json.get("settings", {}).get("modalities", [])
    return PlannedRecognizer(
        row.id,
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
            f"{plan.name} describes colour ({', '.join(plan.colour_modalities)}): the frame "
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
