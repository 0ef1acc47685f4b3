"""Every bad upload gets a 4xx JSON detail naming the problem, stores nothing, and
leaves the server answering."""

import io
import zipfile

import numpy as np
import pytest

OCTET = {"Content-Type": "application/octet-stream"}


def good_arrays(n_rot=4, n_beam=3):
    return {
        "range": np.full((n_rot, n_beam), 2.0, dtype=np.float32),
        "theta": np.linspace(-0.2, 0.2, n_beam),
        "phi": np.linspace(0.0, 0.3, n_rot),
    }


def without(key):
    arrays = good_arrays()
    del arrays[key]
    return arrays


REJECTED_SCANS = {
    "random bytes": (lambda npz: np.random.default_rng(1).bytes(500), "file", "not an .npz"),
    "object array": (
        lambda npz: npz(**dict(good_arrays(), range=np.array([{"a": 1}], dtype=object))),
        "range",
        "pickled object array",
    ),
    "missing theta": (lambda npz: npz(**without("theta")), "theta", "required key is missing"),
    "mis-shaped phi": (
        lambda npz: npz(**dict(good_arrays(), phi=np.zeros(9))),
        "phi",
        "does not match range's n_rot=4",
    ),
    "phi not an angle list": (
        lambda npz: npz(**dict(good_arrays(), phi=np.zeros((4, 1)))),
        "phi",
        "must have 1 dimension(s)",
    ),
    "empty scan": (
        lambda npz: npz(range=np.zeros((0, 5), np.float32), theta=np.zeros(5), phi=np.zeros(0)),
        "range",
        "is empty",
    ),
    "no valid return": (
        lambda npz: npz(**dict(good_arrays(), range=np.zeros((4, 3), np.float32))),
        "range",
        "no valid return",
    ),
    "empty body": (lambda npz: b"", "file", "empty"),
    "complex offset": (
        lambda npz: npz(**dict(good_arrays(), c=np.complex128(1 + 1j))),
        "c",
        "must be a real number",
    ),
    "timedelta ranges": (
        lambda npz: npz(**dict(good_arrays(), range=np.ones((4, 3), "timedelta64[s]"))),
        "range",
        "must hold real numbers",
    ),
    "angles in degrees": (
        lambda npz: npz(**dict(good_arrays(), phi=np.array([0.0, 30.0, 60.0, 90.0]))),
        "phi",
        "must be radians",
    ),
    "lying array header": (lambda npz: _lying_header_npz(), "range", "header declares shape"),
}


def _lying_header_npz() -> bytes:
    """A 1 kB archive whose range.npy claims 200000 x 200000 float32 (149 GiB)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f4", "fortran_order": False, "shape": (200000, 200000)}
    )
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("range.npy", header.getvalue() + b"\0" * 64)
        for key in ("theta", "phi"):
            member = io.BytesIO()
            np.save(member, good_arrays()[key])
            archive.writestr(f"{key}.npy", member.getvalue())
    return buffer.getvalue()


@pytest.fixture
def assert_nothing_stored(client, stored):
    def check():
        rows, blobs = stored()
        assert (rows, blobs) == (0, [])
        assert client.get("/v1/health/live").json() == {"status": "ok"}

    return check


@pytest.mark.parametrize("case", list(REJECTED_SCANS))
def test_rejected_scan_names_its_field(client, make_npz, assert_nothing_stored, case):
    build, field, message = REJECTED_SCANS[case]
    response = client.post("/v1/scans", content=build(make_npz), headers=OCTET)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail["field"] == field
    assert detail["message"].startswith(f"{field}: ")
    assert message in detail["message"]
    assert_nothing_stored()


def test_rejected_scan_in_a_form_too(client, make_npz, assert_nothing_stored):
    data = make_npz(**without("phi"))
    response = client.post("/v1/scans", files={"file": ("scan.npz", data)})
    assert response.status_code == 422
    assert response.json()["detail"]["field"] == "phi"
    assert_nothing_stored()


def test_form_without_a_file_part(client, assert_nothing_stored):
    response = client.post("/v1/scans", files={"scan": ("scan.npz", b"PK")})
    assert response.status_code == 422
    assert response.json()["detail"] == {
        "field": "file",
        "message": "file: the multipart body has no part named 'file'",
    }
    assert_nothing_stored()


def test_malformed_form(client, assert_nothing_stored):
    response = client.post(
        "/v1/scans",
        content=b"this is not multipart",
        headers={"Content-Type": "multipart/form-data; boundary=xyz"},
    )
    assert response.status_code == 400
    assert "malformed multipart body" in response.json()["detail"]
    assert_nothing_stored()


@pytest.mark.parametrize("content_type", ["text/plain", "application/json", None])
def test_unsupported_content_type(client, make_npz, assert_nothing_stored, content_type):
    headers = {"Content-Type": content_type} if content_type else {}
    response = client.post("/v1/scans", content=make_npz(**good_arrays()), headers=headers)
    assert response.status_code == 415
    assert "unsupported Content-Type" in response.json()["detail"]
    assert_nothing_stored()


@pytest.fixture
def small_limit_client(make_client):
    return make_client(max_upload_bytes=1000)


def test_body_over_the_limit(small_limit_client, stored):
    response = small_limit_client.post("/v1/scans", content=b"x" * 1001, headers=OCTET)
    assert response.status_code == 413
    assert response.json() == {
        "detail": "request body is larger than the upload limit of 1000 bytes"
    }
    assert stored() == (0, [])
    assert small_limit_client.get("/v1/health/live").status_code == 200


def test_chunked_body_without_length_over_the_limit(small_limit_client, stored):
    def chunks():
        for _ in range(30):
            yield b"x" * 100

    request = small_limit_client.build_request("POST", "/v1/scans", content=chunks(), headers=OCTET)
    assert "content-length" not in request.headers
    assert request.headers["transfer-encoding"] == "chunked"
    response = small_limit_client.send(request)
    assert response.status_code == 413
    assert stored() == (0, [])
    assert small_limit_client.get("/v1/health/live").status_code == 200


def test_form_over_the_limit(small_limit_client, stored):
    response = small_limit_client.post("/v1/scans", files={"file": ("scan.npz", b"x" * 1000)})
    assert response.status_code == 413
    assert stored() == (0, [])


def test_scan_over_the_cell_limit(make_client, make_npz, stored):
    client = make_client(max_scan_cells=100)
    response = client.post("/v1/scans", content=make_npz(**good_arrays(20, 6)), headers=OCTET)
    assert response.status_code == 422
    assert response.json()["detail"]["field"] == "range"
    assert "120 cells, over the limit of 100" in response.json()["detail"]["message"]
    assert stored() == (0, [])


def test_archive_that_expands_past_the_limit(make_client, make_npz, stored):
    client = make_client(max_uncompressed_bytes=1000)
    arrays = good_arrays(n_rot=40, n_beam=30)
    response = client.post("/v1/scans", content=make_npz(**arrays), headers=OCTET)
    assert response.status_code == 422
    assert response.json()["detail"]["field"] == "file"
    assert "over the limit of 1000" in response.json()["detail"]["message"]
    assert stored() == (0, [])
