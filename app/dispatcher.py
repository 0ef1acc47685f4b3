"""Turns requests and job rows into worker-pool submissions, and stores what comes back.

Two kinds of work:

* :meth:`Dispatcher.run` - a short task a request waits for (detection on one scan);
* :meth:`Dispatcher.start_job` - a long task tracked by a ``jobs`` row (training). The
  row is committed before the task is submitted; a watcher thread waits for the task and
  records its outcome: the caller's ``on_success`` and ``succeeded`` in one transaction,
  or ``failed`` with the reason. Stopping the service cancels the jobs it runs and marks
  them failed; a job cut off by a crash stays ``running`` in the database and is marked
  failed at the next start (:func:`app.repositories.jobs.fail_running`). While it waits,
  the watcher stores the task's latest progress report on the row
  (:mod:`workers.task_progress`) every :data:`PROGRESS_INTERVAL_S`.
"""

from __future__ import annotations

import logging
import threading
import time
import weakref
from collections.abc import Callable
from concurrent.futures import CancelledError
from dataclasses import dataclass

from distributed import Client, Future, KilledWorker
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.errors import TaskFailedError
from app.repositories import jobs as jobs_repo
from app.tables import JobRow, utc_now
from workers.pool import stop_pool
from workers.task_progress import TOPIC

logger = logging.getLogger(__name__)

#: How long closing waits for each watcher thread to record its job, s.
_JOIN_TIMEOUT_S = 10
#: Tries, and the pause between them (s), to record a failed job.
_RECORD_ATTEMPTS, _RECORD_RETRY_S = 3, 1.0
#: How often a watcher stores its job's latest progress report, s.
PROGRESS_INTERVAL_S = 1.0


#: The error of a job a client cancelled.
CANCELLED_BY_CLIENT = "cancelled: a client cancelled it"


class TaskTimeoutError(RuntimeError):
    """A task did not finish in the time the request waits (504)."""


@dataclass(frozen=True)
class _Watcher:
    future: Future
    thread: threading.Thread


def _finished(future: Future) -> threading.Event:
    """An event set once ``future`` has finished (succeeded, failed or cancelled)."""
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    return done


#: The Dask key of a job's task is this prefix and the job's id.
_JOB_KEY_PREFIX = "job-"

#: The dispatchers listening to each client's progress events (a client has one handler
#: per topic; the tests run several dispatchers on one pool).
_listening: weakref.WeakSet[Dispatcher] = weakref.WeakSet()


def _on_progress(event: tuple) -> None:
    """A progress event of :mod:`workers.task_progress`, on the client's event loop."""
    _, report = event
    for dispatcher in list(_listening):
        dispatcher._received(report)


class Dispatcher:
    """Submits tasks to ``client``'s cluster; records jobs with ``session_factory``.
    ``owns_pool``: :meth:`close` stops the pool (else it only stops waiting for it)."""

    def __init__(
        self, client: Client, session_factory: sessionmaker[Session], owns_pool: bool = True
    ):
        self.client = client
        self.session_factory = session_factory
        self.owns_pool = owns_pool
        self._watchers: dict[str, _Watcher] = {}  # by job id
        self._live: set[str] = set()  # job ids whose task may report progress
        self._progress: dict[str, dict] = {}  # latest report by job id, until stored
        self._closing = threading.Event()
        self._lock = threading.Lock()
        _listening.add(self)
        client.subscribe_topic(TOPIC, _on_progress)

    def run(self, task: Callable, *args, timeout_s: float):
        """``task(*args)`` on a worker; its result, or its exception raised here.
        :class:`TaskTimeoutError` after ``timeout_s`` seconds; the task is then cancelled,
        which drops it if it waits for a worker (one that runs finishes: Dask cannot
        stop it). A pool without a worker (a nanny restarting one that died) is waited
        for first: Dask can lose a task handed to a worker that is still registering."""
        deadline = time.monotonic() + timeout_s
        try:
            self.client.wait_for_workers(1, timeout=timeout_s)
        except TimeoutError:
            raise TaskTimeoutError(f"no worker came within {timeout_s:g} s") from None
        future = self.client.submit(task, *args, pure=False)
        left = max(0.0, deadline - time.monotonic())
        if not _finished(future).wait(left):  # not result(timeout): a task's own
            future.cancel()  # TimeoutError is its error, not ours
            raise TaskTimeoutError(f"the task took longer than {timeout_s:g} s")
        return future.result()

    def run_for_request(self, what: str, task: Callable, *args, timeout_s: float):
        """:meth:`run` for a request that waits: the pool's failures become
        :class:`~app.errors.TaskFailedError` naming ``what`` (503 when the worker died or
        the pool is unreachable, 504 on timeout). The task's own exceptions pass."""
        try:
            return self.run(task, *args, timeout_s=timeout_s)
        except TaskTimeoutError as exc:
            raise TaskFailedError(f"{what}: {exc}", 504) from exc
        except KilledWorker as exc:
            raise TaskFailedError(f"the worker {what} died; try again", 503) from exc
        except (OSError, CancelledError) as exc:
            # The connection to the scheduler broke, or it dropped the task.
            raise TaskFailedError(f"{what}: the worker pool is unreachable ({exc})", 503) from exc

    def start_job(
        self,
        job_id: str,
        task: Callable,
        args: tuple,
        on_success: Callable[[Session, JobRow, dict], dict],
    ) -> None:
        """Run ``task(*args)`` for the committed running job ``job_id``, unless it was
        cancelled meanwhile; when it returns ``result``, what ``on_success(session, job,
        result)`` does and the job's ``succeeded`` status, with the dict it returns as the
        job's result, are committed together."""
        with self._lock:  # a cancel sees either the watcher or a job not started
            with self.session_factory() as session:
                job = jobs_repo.get(session, job_id)
                if job is None or job.status != jobs_repo.RUNNING:
                    return
            self._live.add(job_id)
            future = self.client.submit(task, *args, pure=False, key=_JOB_KEY_PREFIX + job_id)
            thread = threading.Thread(
                target=self._watch, args=(job_id, future, on_success), name=f"job-{job_id}"
            )
            thread.start()
            # Forget finished jobs: a held future keeps its result in the cluster's memory.
            self._watchers = {k: w for k, w in self._watchers.items() if w.thread.is_alive()}
            self._watchers[job_id] = _Watcher(future, thread)

    def cancel(self, job_id: str, wait_s: float = _JOIN_TIMEOUT_S) -> None:
        """Cancel the running job ``job_id``: it ends failed ("cancelled: a client
        cancelled it"), recorded before this returns (its watcher is waited for up to
        ``wait_s``). A job whose task has not started yet never starts; a task already
        running finishes on its worker (Dask cannot stop it) and its result is dropped;
        a job that finished first keeps its outcome."""
        with self._lock:
            watcher = self._watchers.get(job_id)
            if watcher is None:
                self._record_failure(job_id, CANCELLED_BY_CLIENT)
                return
        watcher.future.cancel()
        watcher.thread.join(timeout=wait_s)

    def close(self) -> None:
        """Cancel the jobs still running (stopping the pool if it is ours), then wait for
        the watchers to record them."""
        self._closing.set()
        _listening.discard(self)
        if self.owns_pool:
            stop_pool(self.client)
        else:
            self.client.cancel([w.future for w in self._watchers.values()])
        for watcher in self._watchers.values():
            watcher.thread.join(timeout=_JOIN_TIMEOUT_S)

    def _received(self, report: dict) -> None:
        """Keep a progress report of one of this dispatcher's running jobs (on the
        client's event loop: no database here)."""
        key = str(report.get("key"))
        job_id = key.removeprefix(_JOB_KEY_PREFIX)
        if key.startswith(_JOB_KEY_PREFIX) and job_id in self._live:
            fields = {name: report[name] for name in ("stage", "done", "total")}
            self._progress[job_id] = {**fields, "at": utc_now().isoformat()}

    def _store_progress(self, job_id: str) -> None:
        """Store the job's report received since the last call, if any (best effort: a
        report that fails to store is superseded by the next)."""
        report = self._progress.pop(job_id, None)
        if report is None:
            return
        try:
            with self.session_factory() as session:
                job = jobs_repo.get(session, job_id)
                if job is not None and job.status == jobs_repo.RUNNING:
                    job.progress = report
                    session.commit()
        except Exception:
            logger.exception("job %s: storing its progress failed", job_id)

    def _wait(self, job_id: str, future: Future):
        """The task's result (or its exception), storing its progress while it runs.
        CancelledError once the service is closing."""
        done = _finished(future)
        while not done.wait(PROGRESS_INTERVAL_S):
            if self._closing.is_set():
                raise CancelledError
            self._store_progress(job_id)
        return future.result()

    def _watch(self, job_id: str, future, on_success) -> None:
        try:
            self._outcome(job_id, future, on_success)
        finally:
            self._live.discard(job_id)
            self._progress.pop(job_id, None)

    def _outcome(self, job_id: str, future, on_success) -> None:
        stopped = "cancelled: the service stopped before the job finished"
        try:
            result = self._wait(job_id, future)
        except CancelledError:
            self._record_failure(job_id, stopped if self._closing.is_set() else CANCELLED_BY_CLIENT)
            return
        except Exception as exc:
            # A closed client fails its futures in other ways than CancelledError.
            reason = stopped if self._closing.is_set() else f"{type(exc).__name__}: {exc}"
            self._record_failure(job_id, reason)
            return
        try:
            with self.session_factory() as session:
                job = jobs_repo.get(session, job_id)
                if job.status != jobs_repo.RUNNING:
                    return  # cancelled while its result came in
                outcome = on_success(session, job, result)
                job.status, job.result, job.finished_at = jobs_repo.SUCCEEDED, outcome, utc_now()
                job.progress = self._progress.pop(job_id, job.progress)
                session.commit()
        except Exception as exc:
            logger.exception("job %s: storing its result failed", job_id)
            self._record_failure(job_id, f"storing the result failed: {type(exc).__name__}: {exc}")

    def _record_failure(self, job_id: str, reason: str) -> None:
        logger.warning("job %s failed: %s", job_id, reason)
        for attempt in range(_RECORD_ATTEMPTS):
            try:
                with self.session_factory() as session:
                    job = jobs_repo.get(session, job_id)
                    if job is not None and job.status == jobs_repo.RUNNING:
                        job.status, job.error = jobs_repo.FAILED, reason
                        job.finished_at = utc_now()
                        job.progress = self._progress.get(job_id, job.progress)  # how far
                        session.commit()
                return
            except SQLAlchemyError:
                logger.exception("job %s: recording its failure (attempt %d)", job_id, attempt + 1)
                time.sleep(_RECORD_RETRY_S)
        # Still running in the database: the next start marks it failed.
