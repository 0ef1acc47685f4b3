"""read_upload on a hand-driven ASGI request: the limit holds while the body streams."""

import asyncio

import pytest
from fastapi import HTTPException
from starlette.requests import Request

from app.upload import read_upload
from models.scan.polar import ScanValidationError

CHUNK = b"x" * 100


class Body:
    """An ASGI receive() that hands out ``chunks`` (then ``CHUNK`` forever if
    ``endless``) and counts the messages taken."""

    def __init__(self, chunks, endless=False):
        self.chunks = list(chunks)
        self.endless = endless
        self.taken = 0

    async def __call__(self):
        self.taken += 1
        if self.chunks:
            body = self.chunks.pop(0)
        else:
            body = CHUNK if self.endless else b""
        return {
            "type": "http.request",
            "body": body,
            "more_body": self.endless or bool(self.chunks),
        }


def read(body: Body, content_type: str, limit: int, content_length: int | None = None):
    headers = [(b"content-type", content_type.encode())]
    if content_length is not None:
        headers.append((b"content-length", str(content_length).encode()))
    scope = {"type": "http", "method": "POST", "path": "/", "headers": headers}
    return asyncio.run(read_upload(Request(scope, body), max_upload_bytes=limit))


def multipart(parts: list[tuple[str, bytes]], boundary="b0undary") -> tuple[bytes, str]:
    body = b""
    for name, data in parts:
        body += (
            (
                f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; '
                f'filename="{name}.npz"\r\nContent-Type: application/octet-stream\r\n\r\n'
            ).encode()
            + data
            + b"\r\n"
        )
    body += f"--{boundary}--\r\n".encode()
    return body, f"multipart/form-data; boundary={boundary}"


def test_raw_body_in_chunks():
    assert read(Body([b"ab", b"cd", b"e"]), "application/octet-stream", limit=5) == b"abcde"


def test_an_endless_raw_body_is_cut_off_just_past_the_limit():
    body = Body([], endless=True)
    with pytest.raises(HTTPException) as caught:
        read(body, "application/octet-stream", limit=1000)
    assert caught.value.status_code == 413
    assert body.taken == 11  # 1000 bytes fit in 10 chunks; the 11th passes the limit


def test_an_endless_multipart_body_is_cut_off_just_past_the_limit():
    form, content_type = multipart([("file", b"")])
    head = form[: form.index(b"\r\n--b0undary--")]  # the file part's headers, then data
    body = Body([head], endless=True)
    with pytest.raises(HTTPException) as caught:
        read(body, content_type, limit=1000)
    assert caught.value.status_code == 413
    assert body.taken == 1 + (1000 - len(head)) // len(CHUNK) + 1


def test_declared_content_length_over_the_limit_is_refused_before_reading():
    body = Body([b"x" * 10])
    with pytest.raises(HTTPException) as caught:
        read(body, "application/octet-stream", limit=5, content_length=10)
    assert caught.value.status_code == 413
    assert body.taken == 0


def test_a_lying_content_length_does_not_lift_the_limit():
    with pytest.raises(HTTPException) as caught:
        read(Body([b"x" * 10]), "application/octet-stream", limit=5, content_length=3)
    assert caught.value.status_code == 413


def test_multipart_file_part_other_parts_skipped():
    body, content_type = multipart([("note", b"ignored"), ("file", b"\x00\r\nscan\r\n--")])
    chunks = [body[i : i + 7] for i in range(0, len(body), 7)]
    assert read(Body(chunks), content_type, limit=10_000) == b"\x00\r\nscan\r\n--"


@pytest.mark.parametrize(
    ("parts", "message"),
    [
        ([("other", b"data")], "no part named 'file'"),
        ([("file", b"a"), ("file", b"b")], "two 'file' parts"),
        ([("file", b"")], "is empty"),
    ],
)
def test_multipart_without_exactly_one_nonempty_file(parts, message):
    body, content_type = multipart(parts)
    with pytest.raises(ScanValidationError, match=message) as caught:
        read(Body([body]), content_type, limit=10_000)
    assert caught.value.key == "file"


def test_truncated_multipart_is_a_bad_request():
    body, content_type = multipart([("file", b"data")])
    with pytest.raises(HTTPException, match="closing boundary") as caught:
        read(Body([body[:-20]]), content_type, limit=10_000)
    assert caught.value.status_code == 400


def test_multipart_without_boundary_is_a_bad_request():
    with pytest.raises(HTTPException, match="boundary") as caught:
        read(Body([b"x"]), "multipart/form-data", limit=10)
    assert caught.value.status_code == 400


@pytest.mark.parametrize("content_type", ["text/plain", "application/json", ""])
def test_other_content_types_are_unsupported(content_type):
    with pytest.raises(HTTPException) as caught:
        read(Body([b"x"]), content_type, limit=10)
    assert caught.value.status_code == 415


def test_content_type_parameters_are_allowed():
    assert read(Body([b"x"]), "application/octet-stream; charset=binary", limit=10) == b"x"
