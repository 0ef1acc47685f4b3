"""``/v1/scans``: upload polar scans (.npz), read their metadata, images and points.

Endpoints doing CPU work (validation, rendering) are plain ``def``: FastAPI runs them
in its thread pool, off the event loop. Only reading the upload is ``async``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response

from app.api.deps import BlobStoreDep, SessionDep, SettingsDep
from app.api.params import (
    BINARY_SCHEMA,
    SCAN_UPLOAD_BODY,
    SCAN_UPLOAD_ERRORS,
    ScanId,
    uploaded_file,
)
from app.repositories import scans as scans_repo
from app.schemas import ErrorMessage, ScanPublic, ScansPublic, ScanSummary
from app.services.renderings import DepthBits, ImageKind, points_ply, render_image
from app.services.scans import get_scan_row, load_scan, store_scan
from models.scan.bearing_angle import Direction

router = APIRouter(prefix="/scans", tags=["scans"])

PNG_MEDIA_TYPE = "image/png"
PLY_MEDIA_TYPE = "application/x-ply"

_NOT_FOUND = {404: {"model": ErrorMessage, "description": "No scan with this id."}}


@router.post(
    "",
    status_code=201,
    summary="Upload a scan",
    description=(
        "Validates the whole archive before storing anything. The scan's id is the "
        "SHA-256 of the bytes: 201 when they are new, 200 when the same bytes were "
        "stored before (same id, same body). Location names the scan."
    ),
    responses={
        200: {"model": ScanPublic, "description": "These bytes were already stored."},
        201: {"description": "Stored.", "headers": {"Location": {"schema": {"type": "string"}}}},
        **SCAN_UPLOAD_ERRORS,
    },
    openapi_extra={"requestBody": SCAN_UPLOAD_BODY},
)
def upload_scan(
    data: Annotated[bytes, Depends(uploaded_file)],
    request: Request,
    response: Response,
    session: SessionDep,
    blobs: BlobStoreDep,
    settings: SettingsDep,
) -> ScanPublic:
    stored = store_scan(
        session, blobs, data, settings.max_uncompressed_bytes, settings.max_scan_cells
    )
    response.status_code = 201 if stored.created else 200
    response.headers["Location"] = str(request.url_for("get_scan", scan_id=stored.row.id))
    return ScanPublic.from_row(stored.row)


@router.get("", summary="List stored scans, oldest first")
def list_scans(
    session: SessionDep,
    limit: Annotated[int, Query(ge=1, le=1000, description="Page size.")] = 100,
    offset: Annotated[int, Query(ge=0, description="Scans to skip.")] = 0,
) -> ScansPublic:
    rows = scans_repo.list_page(session, limit=limit, offset=offset)
    return ScansPublic(
        data=[ScanSummary.model_validate(row) for row in rows], count=scans_repo.count(session)
    )


@router.get("/{scan_id}", summary="A scan's metadata", responses=_NOT_FOUND)
def get_scan(scan_id: ScanId, session: SessionDep) -> ScanPublic:
    return ScanPublic.from_row(get_scan_row(session, scan_id))


@router.get(
    "/{scan_id}/images/{kind}.png",
    summary="One image of a scan as PNG",
    description=(
        "Shape (n_beam, n_rot): row 0 at the highest beam angle, columns in file order. "
        "ba: bearing angle, [0, pi] rad to 8-bit [0, 255]. depth: 16-bit millimetres "
        "(0 = no data) or, with bits=8, 8-bit min-max for viewing. reflectance: 8-bit, "
        "percentile-clipped (404 when the scan has none). mask: 255 where there is a "
        "return. X-Hole-Fill-Passes (depth, ba) counts the hole-filling passes."
    ),
    response_class=Response,
    responses={
        200: {
            "content": {PNG_MEDIA_TYPE: {"schema": BINARY_SCHEMA}},
            "description": "The PNG.",
            "headers": {
                "X-Hole-Fill-Passes": {
                    "description": "Median-filter passes that filled the depth (depth, ba).",
                    "schema": {"type": "integer"},
                }
            },
        },
        404: {"model": ErrorMessage, "description": "No such scan, or no reflectance."},
    },
)
def get_scan_image(
    scan_id: ScanId,
    kind: ImageKind,
    session: SessionDep,
    blobs: BlobStoreDep,
    settings: SettingsDep,
    direction: Annotated[
        Direction, Query(description="Neighbour defining the bearing angle (ba only).")
    ] = Direction.vertical,
    fill: Annotated[
        bool, Query(description="Hole-fill the depth; ba is then computed on it.")
    ] = True,
    bits: Annotated[DepthBits, Query(description="Bit depth (depth only).")] = DepthBits.sixteen,
) -> Response:
    scan = load_scan(session, blobs, scan_id, settings.max_uncompressed_bytes)
    image = render_image(scan, kind, direction=direction, fill=fill, bits=bits)
    headers = {}
    if image.hole_fill_passes is not None:
        headers["X-Hole-Fill-Passes"] = str(image.hole_fill_passes)
    return Response(image.png, media_type=PNG_MEDIA_TYPE, headers=headers)


@router.get(
    "/{scan_id}/points.ply",
    summary="The scan's valid returns as a binary PLY point cloud (metres)",
    response_class=Response,
    responses={
        200: {"content": {PLY_MEDIA_TYPE: {"schema": BINARY_SCHEMA}}, "description": "The PLY."},
        **_NOT_FOUND,
    },
)
def get_scan_points(
    scan_id: ScanId, session: SessionDep, blobs: BlobStoreDep, settings: SettingsDep
) -> Response:
    scan = load_scan(session, blobs, scan_id, settings.max_uncompressed_bytes)
    return Response(
        points_ply(scan),
        media_type=PLY_MEDIA_TYPE,
        headers={"Content-Disposition": f'attachment; filename="{scan_id}.ply"'},
    )
