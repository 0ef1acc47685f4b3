"""Request parts shared by routers: the scan id path parameter and file uploads."""

from __future__ import annotations

from typing import Annotated

from fastapi import Path, Request
from pydantic import AfterValidator

from app.api.deps import SettingsDep
from app.schemas import ErrorMessage, ScanRejected
from app.upload import FILE_FIELD, MULTIPART_FORM, OCTET_STREAM, read_upload


def _sha256_id(description: str):
    """A path parameter holding a SHA-256 id: 64 hex characters, read in lowercase."""
    return Annotated[
        str, Path(pattern="^[0-9a-fA-F]{64}$", description=description), AfterValidator(str.lower)
    ]


ScanId = _sha256_id("Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.")
FrameId = _sha256_id("Frame id: the SHA-256 over its parts, 64 hex characters.")

BINARY_SCHEMA = {"type": "string", "format": "binary"}


def upload_body(what: str) -> dict:
    """The OpenAPI request body of an upload of ``what`` (a sentence naming the file):
    the raw body, or the ``file`` part of a form."""
    return {
        "required": True,
        "description": (
            f"{what} As the raw body or as the '{FILE_FIELD}' part of a form. The body's size "
            "is limited while it streams (413)."
        ),
        "content": {
            OCTET_STREAM: {"schema": BINARY_SCHEMA},
            MULTIPART_FORM: {
                "schema": {
                    "type": "object",
                    "required": [FILE_FIELD],
                    "properties": {FILE_FIELD: BINARY_SCHEMA},
                }
            },
        },
    }


#: The error responses of every upload, and of a scan upload.
UPLOAD_ERRORS = {
    400: {"model": ErrorMessage, "description": "Malformed multipart body."},
    413: {"model": ErrorMessage, "description": "Body over the upload limit."},
    415: {"model": ErrorMessage, "description": "Neither octet-stream nor multipart."},
}
SCAN_UPLOAD_ERRORS = {
    **UPLOAD_ERRORS,
    422: {"model": ScanRejected, "description": "Not a valid scan; nothing stored."},
}

SCAN_UPLOAD_BODY = upload_body(
    "The scan archive (.npz with range, theta, phi and optional reflectance, c, epsilon, "
    "min_range, max_range)."
)


async def uploaded_file(request: Request, settings: SettingsDep) -> bytes:
    """The uploaded file's bytes (:func:`~app.upload.read_upload`)."""
    return await read_upload(request, settings.max_upload_bytes)
