"""A limit on JSON request bodies, counted while they stream (413), as uploads have.

File uploads are limited by :func:`app.upload.read_upload`; JSON bodies (dataset items,
training and evaluation requests) are read whole by FastAPI, so this ASGI middleware
counts their bytes as they arrive and stops at the limit, whether or not a
Content-Length was sent.
"""

from __future__ import annotations

from fastapi import HTTPException
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

JSON_MEDIA_TYPE = b"application/json"


def _too_large(max_bytes: int) -> HTTPException:
    return HTTPException(
        status_code=413, detail=f"JSON body is larger than the limit of {max_bytes} bytes"
    )


class JsonBodyLimit:
    """Refuse JSON bodies over ``max_bytes`` with 413."""

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        headers = dict(scope.get("headers", ())) if scope["type"] == "http" else {}
        if not headers.get(b"content-type", b"").startswith(JSON_MEDIA_TYPE):
            await self.app(scope, receive, send)
            return
        declared = headers.get(b"content-length", b"")
        if declared.isdigit() and int(declared) > self.max_bytes:
            error = _too_large(self.max_bytes)
            await JSONResponse({"detail": error.detail}, status_code=413)(scope, receive, send)
            return
        received = 0

        async def counted() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    # FastAPI passes an HTTPException raised while it reads the body on.
                    raise _too_large(self.max_bytes)
            return message

        await self.app(scope, counted, send)
