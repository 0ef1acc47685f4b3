"""The dispatcher on the shared local pool: tasks run in another process, their errors
come back, and a task that kills its worker fails alone while the pool lives on."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from distributed import KilledWorker

from app.dispatcher import Dispatcher, TaskTimeoutError
from workers.task_progress import task_progress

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


def test_a_tasks_own_timeout_error_is_its_error_not_a_timeout(dispatcher):
    with pytest.raises(TimeoutError, match="the disk did not answer"):
        dispatcher.run(_timing_out_task, timeout_s=60)


def test_a_task_that_outruns_its_time_raises(dispatcher):
    with pytest.raises(TaskTimeoutError, match="longer than 0.01 s"):
        dispatcher.run(os.system, "sleep 2", timeout_s=0.01)


def test_a_pool_without_workers_times_out_naming_it(client):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        with Client(cluster, set_as_default=False) as empty:
            dispatcher = Dispatcher(empty, client.app.state.session_factory, owns_pool=False)
            with pytest.raises(TaskTimeoutError, match="no worker came within 0.5 s"):
                dispatcher.run(divmod, 7, 2, timeout_s=0.5)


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


def _counting_task(flag: str) -> dict:
    """Reports 1 of 2, waits for ``flag`` to exist, reports 2 of 2."""
    progress = task_progress()
    progress("counting", 1, 2)
    deadline = time.monotonic() + 120
    while not Path(flag).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    progress("counting", 2, 2)
    return {"counted": 2}


def _timing_out_task() -> None:
    raise TimeoutError("the disk did not answer")


def _start(dispatcher, client, job_id: str, task, *args) -> None:
    from app.tables import JobRow

    with client.app.state.session_factory() as session:
        session.add(JobRow(id=job_id, kind="k", status="running", params={}))
        session.commit()
    dispatcher.start_job(job_id, task, args, lambda session, job, result: result)


def test_a_running_job_shows_its_tasks_latest_progress(dispatcher, client, tmp_path):
    flag = tmp_path / "go"
    _start(dispatcher, client, "ab" * 16, _counting_task, str(flag))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{'ab' * 16}").json()
        if job["progress"] is not None:
            break
        time.sleep(0.2)
    assert job["status"] == "running"
    assert {k: job["progress"][k] for k in ("stage", "done", "total")} == {
        "stage": "counting",
        "done": 1,
        "total": 2,
    }
    flag.touch()
    dispatcher._watchers["ab" * 16].thread.join(timeout=120)
    job = client.get(f"/v1/jobs/{'ab' * 16}").json()
    assert job["status"] == "succeeded" and job["result"] == {"counted": 2}
    assert (job["progress"]["done"], job["progress"]["total"]) == (2, 2)


def test_a_task_raising_timeout_error_fails_its_job_with_it(dispatcher, client):
    _start(dispatcher, client, "ef" * 16, _timing_out_task)
    dispatcher._watchers["ef" * 16].thread.join(timeout=60)
    job = client.get(f"/v1/jobs/{'ef' * 16}").json()
    assert job["status"] == "failed" and job["error"] == "TimeoutError: the disk did not answer"
