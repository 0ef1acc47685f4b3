"""The dispatcher on the shared local pool: tasks run in another process, their errors
come back, and a task that kills its worker fails alone while the pool lives on."""

from __future__ import annotations

import os

import pytest
from distributed import KilledWorker

from app.dispatcher import Dispatcher, TaskTimeoutError

OCTET = {"Content-Type": "application/octet-stream"}


@pytest.fixture
def dispatcher(pool, client):
    return Dispatcher(pool, client.app.state.session_factory, owns_pool=False)


def test_a_task_runs_in_a_worker_process(dispatcher):
    assert dispatcher.run(os.getpid, timeout_s=60) != os.getpid()
    assert dispatcher.run(divmod, 17, 5, timeout_s=60) == (3, 2)


def test_a_task_error_is_raised_in_the_caller(dispatcher):
    with pytest.raises(ValueError, match="invalid literal"):
        dispatcher.run(int, "seven", timeout_s=60)


def test_a_task_that_outruns_its_time_raises(dispatcher):
    with pytest.raises(TaskTimeoutError, match="longer than 0.01 s"):
        dispatcher.run(os.system, "sleep 2", timeout_s=0.01)


def test_a_task_that_kills_its_worker_fails_and_the_pool_lives_on(dispatcher):
    with pytest.raises(KilledWorker):
        dispatcher.run(os._exit, 3, timeout_s=120)
    assert dispatcher.run(divmod, 7, 2, timeout_s=120) == (3, 1)


def _exit_worker(*_args):
    os._exit(3)


def test_detection_on_a_dying_worker_is_a_503(client, model, dataset, monkeypatch):
    monkeypatch.setattr("app.services.detections.detect_stored_scan", _exit_worker)
    client.post("/v1/detectors/small/versions", content=model.read_bytes(), headers=OCTET)
    scan = (dataset / "scan0009.npz").read_bytes()
    response = client.post("/v1/detect", params={"detector": "small"}, content=scan, headers=OCTET)
    assert response.status_code == 503
    assert response.json()["detail"].endswith("died; try again")
    monkeypatch.undo()
    again = client.post("/v1/detect", params={"detector": "small"}, content=scan, headers=OCTET)
    assert again.status_code == 201


def test_a_job_cancelled_before_it_starts_never_starts(dispatcher, client):
    from app.tables import JobRow

    with client.app.state.session_factory() as session:
        session.add(JobRow(id="c" * 32, kind="k", status="running", params={}))
        session.commit()
    dispatcher.cancel("c" * 32)
    dispatcher.start_job("c" * 32, os.getpid, (), lambda session, job, result: {"ran": True})
    job = client.get(f"/v1/jobs/{'c' * 32}").json()
    assert job["status"] == "failed" and job["error"] == "cancelled: a client cancelled it"
    assert dispatcher._watchers == {}
