"""``/v1/detectors``: detector versions, uploading one trained by ``scandet train``, and
aliases (``NAME:ALIAS``) that point at a version."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request, Response

from app.api.deps import SessionDep, SettingsDep
from app.api.params import UPLOAD_ERRORS, upload_body, uploaded_file
from app.errors import NotFoundError
from app.repositories import detectors as detectors_repo
from app.schemas import (
    DetectorAliasesPublic,
    DetectorAliasPublic,
    DetectorAliasUpdate,
    DetectorPublic,
    DetectorsPublic,
    ErrorMessage,
)
from app.services.detectors import ALIAS_PATTERN, NAME_PATTERN, set_alias, upload_detector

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
    summary="Upload a detector or an RGB-D recognizer as the next version of NAME",
    description="Loads the whole archive (format, SHA-256, every member) before "
    "registering it; versions are immutable. Location names the new version. A name holds "
    "one kind of model; 'default' holds laser detectors.",
    responses={
        201: {"headers": {"Location": {"schema": {"type": "string"}}}},
        **UPLOAD_ERRORS,
        409: {"model": ErrorMessage, "description": "NAME holds models of the other kind."},
        422: {
            "model": ErrorMessage,
            "description": "Not a loadable detector or recognizer, or a recognizer named "
            "'default'; nothing stored.",
        },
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


AliasName = Annotated[str, Path(pattern=f"^{ALIAS_PATTERN}$", description="Alias name.")]


@router.put(
    "/{name}/aliases/{alias}",
    status_code=201,
    summary="Point an alias at a version (201 new, 200 moved)",
    description="Detection and evaluation requests may then name NAME:ALIAS.",
    responses={
        200: {"model": DetectorAliasPublic, "description": "Moved."},
        404: {"model": ErrorMessage, "description": "No such version."},
    },
)
def set_detector_alias(
    name: DetectorName,
    alias: AliasName,
    body: DetectorAliasUpdate,
    response: Response,
    session: SessionDep,
) -> DetectorAliasPublic:
    row, created = set_alias(session, name, alias, body.version)
    response.status_code = 201 if created else 200
    return DetectorAliasPublic.model_validate(row)


@router.get("/{name}/aliases", summary="The aliases of a detector, by alias")
def list_detector_aliases(name: DetectorName, session: SessionDep) -> DetectorAliasesPublic:
    rows = detectors_repo.aliases(session, name)
    return DetectorAliasesPublic(
        data=[DetectorAliasPublic.model_validate(r) for r in rows], count=len(rows)
    )
