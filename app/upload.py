"""Read an uploaded file from a request body, size-limited while it streams.

Two encodings are accepted: the file as the raw body (``application/octet-stream``) or
as the part named ``file`` of a ``multipart/form-data`` body. The limit counts the
bytes of the body as they arrive (multipart framing included) and fails with 413 as
soon as it is passed, so an oversized upload is never read to its end nor held whole;
a ``Content-Length`` over the limit is refused before a byte is read.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import aclosing

from fastapi import HTTPException, Request
from python_multipart.exceptions import FormParserError
from python_multipart.multipart import MultipartParser, parse_options_header

from models.scan.polar import ScanValidationError

OCTET_STREAM = "application/octet-stream"
MULTIPART_FORM = "multipart/form-data"
FILE_FIELD = "file"


async def read_upload(request: Request, max_upload_bytes: int) -> bytes:
    """The uploaded file's bytes.

    Raises ``HTTPException`` 415 for another content type, 413 when the body passes
    ``max_upload_bytes`` (bytes), 400 for a malformed body or Content-Length; and
    :class:`ScanValidationError` on the field ``file`` when the file is missing or empty.
    """
    media_type, options = _check_request(
        request,
        max_upload_bytes,
        (OCTET_STREAM, MULTIPART_FORM),
        f"the scan as {OCTET_STREAM}, or as the '{FILE_FIELD}' part of {MULTIPART_FORM}",
    )
    chunks = _limited_stream(request, max_upload_bytes)
    if media_type == OCTET_STREAM.encode():
        data = bytearray()
        async for chunk in chunks:
            data.extend(chunk)
    else:
        data = await _read_file_part(chunks, options.get(b"boundary"))
    if not data:
        raise ScanValidationError(FILE_FIELD, "the uploaded file is empty")
    return bytes(data)


def _check_request(
    request: Request, max_upload_bytes: int, media_types: tuple[str, ...], expected: str
) -> tuple[bytes, dict]:
    """The request's media type and its options, once its Content-Type is one of
    ``media_types`` (else 415, telling the client to send ``expected``) and its declared
    length, if any, is within ``max_upload_bytes`` (else 413)."""
    media_type, options = parse_options_header(request.headers.get("content-type"))
    if media_type not in {m.encode() for m in media_types}:
        raise HTTPException(
            status_code=415,
            detail=f"unsupported Content-Type {request.headers.get('content-type')!r}: send "
            f"{expected}",
        )
    declared = _declared_length(request)
    if declared is not None and declared > max_upload_bytes:
        raise _too_large(max_upload_bytes)
    return media_type, options


def _too_large(max_upload_bytes: int) -> HTTPException:
    return HTTPException(
        status_code=413,
        detail=f"request body is larger than the upload limit of {max_upload_bytes} bytes",
    )


def _declared_length(request: Request) -> int | None:
    header = request.headers.get("content-length")
    if header is None:
        return None
    if not header.isdigit():
        raise HTTPException(status_code=400, detail=f"invalid Content-Length: {header!r}")
    return int(header)


async def _limited_stream(request: Request, max_upload_bytes: int) -> AsyncIterator[bytes]:
    """The body's chunks as they arrive; 413 once more than the limit has arrived."""
    received = 0
    async with aclosing(request.stream()) as stream:
        async for chunk in stream:
            received += len(chunk)
            if received > max_upload_bytes:
                raise _too_large(max_upload_bytes)
            yield chunk


async def read_upload_parts(
    request: Request, max_upload_bytes: int, names: tuple[str, ...], required: tuple[str, ...]
) -> dict[str, bytes]:
    """The parts ``names`` of a ``multipart/form-data`` body (several files of one
    upload, e.g. an RGB-D frame), size-limited as :func:`read_upload`. Parts not in
    ``names`` are skipped unread. Raises ``HTTPException`` 415 / 413 / 400 as
    :func:`read_upload` does, and 422 when a part of ``required`` is missing or empty or
    a part comes twice."""
    _, options = _check_request(
        request,
        max_upload_bytes,
        (MULTIPART_FORM,),
        f"the parts {', '.join(names)} as {MULTIPART_FORM}",
    )
    try:
        parts = await _read_parts(
            _limited_stream(request, max_upload_bytes), options.get(b"boundary"), names
        )
    except _DuplicatePart as exc:
        raise HTTPException(status_code=422, detail=str(exc)) from None
    missing = [name for name in required if not parts.get(name)]
    if missing:
        raise HTTPException(
            status_code=422,
            detail=f"the multipart body needs the non-empty parts {', '.join(required)}; "
            f"missing or empty: {', '.join(missing)}",
        )
    return {name: bytes(data) for name, data in parts.items() if data}


async def _read_file_part(chunks: AsyncIterator[bytes], boundary: bytes | None) -> bytearray:
    """The ``file`` part's bytes of a multipart body."""
    try:
        parts = await _read_parts(chunks, boundary, (FILE_FIELD,))
    except _DuplicatePart:
        raise ScanValidationError(
            FILE_FIELD, f"the multipart body has two '{FILE_FIELD}' parts"
        ) from None
    if FILE_FIELD not in parts:
        raise ScanValidationError(
            FILE_FIELD, f"the multipart body has no part named '{FILE_FIELD}'"
        )
    return parts[FILE_FIELD]


async def _read_parts(
    chunks: AsyncIterator[bytes], boundary: bytes | None, names: tuple[str, ...]
) -> dict[str, bytearray]:
    """Feed the body to a streaming multipart parser; return the bytes of the parts
    ``names`` that it has."""
    if not boundary:
        raise HTTPException(status_code=400, detail="multipart Content-Type has no boundary")
    collector = _PartCollector(names)
    try:
        parser = MultipartParser(boundary, collector.callbacks())
        async for chunk in chunks:
            parser.write(chunk)
    except FormParserError as exc:
        raise HTTPException(status_code=400, detail=f"malformed multipart body: {exc}") from exc
    if not collector.complete:
        raise HTTPException(
            status_code=400, detail="malformed multipart body: it ends before its closing boundary"
        )
    return collector.parts


class _DuplicatePart(ValueError):
    """A wanted part that comes twice."""


class _PartCollector:
    """python-multipart callbacks that keep the bytes of the parts named ``names``."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = {name.encode() for name in names}
        self.parts: dict[str, bytearray] = {}
        self.complete = False
        self._header_name = bytearray()
        self._header_value = bytearray()
        self._headers: dict[bytes, bytes] = {}
        self._current: bytearray | None = None

    def callbacks(self) -> dict:
        return {
            "on_part_begin": self._on_part_begin,
            "on_header_field": lambda data, start, end: self._header_name.extend(data[start:end]),
            "on_header_value": lambda data, start, end: self._header_value.extend(data[start:end]),
            "on_header_end": self._on_header_end,
            "on_headers_finished": self._on_headers_finished,
            "on_part_data": self._on_part_data,
            "on_end": self._on_end,
        }

    def _on_part_begin(self) -> None:
        self._headers = {}
        self._current = None

    def _on_header_end(self) -> None:
        self._headers[bytes(self._header_name).lower()] = bytes(self._header_value)
        self._header_name.clear()
        self._header_value.clear()

    def _on_headers_finished(self) -> None:
        _, options = parse_options_header(self._headers.get(b"content-disposition"))
        name = options.get(b"name")
        if name not in self.names:
            return
        if name.decode() in self.parts:
            raise _DuplicatePart(f"the multipart body has two '{name.decode()}' parts")
        self._current = self.parts[name.decode()] = bytearray()

    def _on_part_data(self, data: bytes, start: int, end: int) -> None:
        # Parts not asked for are skipped, never buffered.
        if self._current is not None:
            self._current.extend(data[start:end])

    def _on_end(self) -> None:
        self.complete = True
