"""Failures inside an endpoint: JSON 500, and the request's writes are rolled back."""

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.schemas import ScanPublic

OCTET = {"Content-Type": "application/octet-stream"}


@pytest.fixture
def unraising_client(settings, pool):
    with TestClient(create_app(settings, pool=pool), raise_server_exceptions=False) as client:
        yield client


def test_a_failure_after_the_insert_rolls_the_row_back(
    unraising_client, scan_bytes, stored, monkeypatch
):
    def broken(_row):
        raise RuntimeError("serialisation failed")

    monkeypatch.setattr(ScanPublic, "from_row", broken)
    response = unraising_client.post("/v1/scans", content=scan_bytes, headers=OCTET)
    assert response.status_code == 500
    assert response.json() == {"detail": "internal server error"}
    rows, _blobs = stored()
    assert rows == 0
    assert unraising_client.get("/v1/health/live").status_code == 200


def test_unknown_routes_and_methods_answer_json(unraising_client):
    assert unraising_client.get("/v1/nothing").json() == {"detail": "Not Found"}
    response = unraising_client.delete("/v1/health/live")
    assert response.status_code == 405
    assert response.json() == {"detail": "Method Not Allowed"}
