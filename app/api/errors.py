"""Map the service's exceptions to JSON error responses.

Shapes (also in the OpenAPI description):

* a rejected scan upload, 422: ``{"detail": {"field": "<key>", "message": "<key>: ..."}}``
* a rejected detector upload, dataset item or job request, 422:
  ``{"detail": "<what is wrong>"}``
* a request parameter that fails validation, 422: FastAPI's
  ``{"detail": [{"loc": [...], "msg": "...", "type": "..."}]}``
* everything else (400, 404, 409, 413, 415, 500, 503, 504): ``{"detail": "<sentence>"}``
"""

from __future__ import annotations

import logging
import math

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from app.errors import (
    ConflictError,
    NotFoundError,
    NotReadyError,
    RejectedError,
    StorageIntegrityError,
    TaskFailedError,
)
from models.scan.polar import ScanValidationError

logger = logging.getLogger(__name__)


async def _scan_rejected(_request: Request, exc: ScanValidationError) -> JSONResponse:
    return JSONResponse(
        status_code=422, content={"detail": {"field": exc.key, "message": str(exc)}}
    )


def _json_safe(value):
    """``value`` with every NaN or infinite float replaced by its name (``"nan"``,
    ``"inf"``, ``"-inf"``), which strict JSON cannot hold."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_json_safe(item) for item in value]
    return value


async def _invalid_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
    # FastAPI's own handler echoes each bad input, and a NaN in a JSON body (Python's
    # parser accepts it) would make that answer itself fail to encode: a 500.
    errors = _json_safe(jsonable_encoder(exc.errors()))
    return JSONResponse(status_code=422, content={"detail": errors})


async def _rejected(_request: Request, exc: RejectedError) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": str(exc)})


async def _not_found(_request: Request, exc: NotFoundError) -> JSONResponse:
    return JSONResponse(status_code=404, content={"detail": str(exc)})


async def _conflict(_request: Request, exc: ConflictError) -> JSONResponse:
    return JSONResponse(status_code=409, content={"detail": str(exc)})


async def _not_ready(_request: Request, exc: NotReadyError) -> JSONResponse:
    headers = None if exc.retry_after_s is None else {"Retry-After": str(exc.retry_after_s)}
    return JSONResponse(status_code=503, content={"detail": str(exc)}, headers=headers)


async def _task_failed(request: Request, exc: TaskFailedError) -> JSONResponse:
    logger.warning("%s %s: %s", request.method, request.url.path, exc)
    return JSONResponse(status_code=exc.status_code, content={"detail": str(exc)})


async def _storage_fault(request: Request, exc: StorageIntegrityError) -> JSONResponse:
    logger.error("%s %s: %s", request.method, request.url.path, exc, exc_info=exc)
    return JSONResponse(status_code=500, content={"detail": str(exc)})


async def _unexpected(_request: Request, _exc: Exception) -> JSONResponse:
    # Starlette logs the exception itself after this response is sent.
    return JSONResponse(status_code=500, content={"detail": "internal server error"})


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _invalid_request)
    app.add_exception_handler(ScanValidationError, _scan_rejected)
    app.add_exception_handler(RejectedError, _rejected)
    app.add_exception_handler(NotFoundError, _not_found)
    app.add_exception_handler(ConflictError, _conflict)
    app.add_exception_handler(NotReadyError, _not_ready)
    app.add_exception_handler(TaskFailedError, _task_failed)
    app.add_exception_handler(StorageIntegrityError, _storage_fault)
    app.add_exception_handler(Exception, _unexpected)
