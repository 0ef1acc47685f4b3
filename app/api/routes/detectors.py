"""``/v1/detectors``: detector versions, and uploading one trained by ``scandet train``."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request, Response

from app.api.deps import SessionDep, SettingsDep
from app.api.params import upload_body, uploaded_file
from app.errors import NotFoundError
from app.repositories import detectors as detectors_repo
from app.schemas import DetectorPublic, DetectorsPublic, ErrorMessage
from app.services.detectors import NAME_PATTERN, upload_detector

router = APIRouter(prefix="/detectors", tags=["detectors"])

DetectorName = Annotated[str, Path(pattern=f"^{NAME_PATTERN}$", description="Detector name.")]
DetectorVersion = Annotated[int, Path(ge=1, description="Version, from 1.")]

_DETECTOR_BODY = upload_body(
    "The detector archive (MODEL.npz as `scandet train` writes it; the sidecar JSON is "
    "rebuilt from it)."
)


@router.get("", summary="Every detector version, by name, then version")
def list_detectors(session: SessionDep) -> DetectorsPublic:
    rows = detectors_repo.list_all(session)
    return DetectorsPublic(data=[DetectorPublic.from_row(r) for r in rows], count=len(rows))


@router.get(
    "/{name}/versions/{version}",
    summary="One detector version",
    responses={404: {"model": ErrorMessage, "description": "No such version."}},
)
def get_detector(
    name: DetectorName, version: DetectorVersion, session: SessionDep
) -> DetectorPublic:
    row = detectors_repo.get(session, name, version)
    if row is None:
        raise NotFoundError(f"no detector {name}:{version}")
    return DetectorPublic.from_row(row)


@router.post(
    "/{name}/versions",
    status_code=201,
    summary="Upload a detector as the next version of NAME",
    description="Loads the whole archive (format, SHA-256, every member) before "
    "registering it; versions are immutable. Location names the new version.",
    responses={
        201: {"headers": {"Location": {"schema": {"type": "string"}}}},
        413: {"model": ErrorMessage, "description": "Body over the upload limit."},
        415: {"model": ErrorMessage, "description": "Neither octet-stream nor multipart."},
        422: {"model": ErrorMessage, "description": "Not a loadable detector; nothing stored."},
    },
    openapi_extra={"requestBody": _DETECTOR_BODY},
)
def upload_detector_version(
    name: DetectorName,
    data: Annotated[bytes, Depends(uploaded_file)],
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
) -> DetectorPublic:
    row = upload_detector(session, settings, name, data)
    response.headers["Location"] = str(
        request.url_for("get_detector", name=row.name, version=row.version)
    )
    return DetectorPublic.from_row(row)
