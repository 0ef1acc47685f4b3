import shutil

from alembic import command
from fastapi.testclient import TestClient

from app.main import create_app
from app.migrate import alembic_config, head_revisions
from workers.pool import pool_workers


def test_live(client):
    response = client.get("/v1/health/live")
    assert response.status_code == 200
    assert response.json() == {"status": "ok"}


def test_ready(client):
    response = client.get("/v1/health/ready")
    assert response.status_code == 200
    assert response.json() == {"status": "ok"}


def test_not_ready_when_the_database_is_behind(client, settings):
    command.downgrade(alembic_config(settings.database_url), "base")
    response = client.get("/v1/health/ready")
    assert response.status_code == 503
    expected = sorted(head_revisions())  # the newest migration, whichever it is
    assert f"database schema is at revision none, expected {expected}" in response.json()["detail"]


def test_not_ready_when_blobs_cannot_be_written(client, settings):
    shutil.rmtree(settings.blob_dir)
    settings.blob_dir.write_text("a file where the folder should be")
    response = client.get("/v1/health/ready")
    assert response.status_code == 503
    assert f"blob store {settings.blob_dir} is not writable" in response.json()["detail"]


def test_startup_migrates_creates_the_blob_folder_and_starts_a_pool(make_settings):
    settings = make_settings(pool_workers=1)
    assert not settings.data_dir.exists()
    with TestClient(create_app(settings)) as client:
        assert client.get("/v1/health/ready").status_code == 200
        pool = client.app.state.dispatcher.client
        assert pool_workers(pool) == 1
    assert settings.blob_dir.is_dir()
    assert pool.status == "closed"


def test_not_ready_without_workers(client, monkeypatch):
    monkeypatch.setattr("app.services.readiness.pool_workers", lambda _client: 0)
    response = client.get("/v1/health/ready")
    assert response.status_code == 503
    assert response.json()["detail"] == "the worker pool has no workers"
