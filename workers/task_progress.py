"""The progress of a task of the service's worker pool, published for its job.

:func:`task_progress` gives a running task a :data:`~models.progress.Progress` callable
that publishes each report, with the task's Dask key, as an event on :data:`TOPIC`. The
dispatcher listens to that topic and stores the latest report of each of its jobs on the
job's row (:mod:`app.dispatcher`). Reports are thinned to one per :data:`MIN_INTERVAL_S`
within a stage (the first and the last of a stage always go): a training makes
thousands of them, and the scheduler keeps the last 1000 of a topic.
"""

from __future__ import annotations

import time

from distributed import get_worker

from models.progress import Progress

#: The Dask event topic of every task's progress reports.
TOPIC = "scandet-progress"

#: Least time between two published reports of one stage, s.
MIN_INTERVAL_S = 0.5


def task_progress() -> Progress | None:
    """A :data:`~models.progress.Progress` that publishes the reports of the Dask task
    this thread runs; None outside a Dask task (a command-line run, a test)."""
    try:
        worker = get_worker()
        key = worker.get_current_task()
    except (ValueError, KeyError):  # not on a worker / not on a task's thread
        return None
    last = {"stage": None, "at": -float("inf")}

    def publish(stage: str, done: int, total: int) -> None:
        now = time.monotonic()
        if stage == last["stage"] and done < total and now - last["at"] < MIN_INTERVAL_S:
            return
        last.update(stage=stage, at=now)
        report = {"key": str(key), "stage": stage, "done": int(done), "total": int(total)}
        worker.log_event(TOPIC, report)

    return publish
