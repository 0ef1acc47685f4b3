"""How far a long computation is: ``progress(stage, done, total)``.

A computation that takes minutes (training a detector, simulating a dataset) takes an
optional :data:`Progress` callable and calls it as it goes: ``stage`` is a short phrase
("boosting"), and ``done`` counts ``1..total`` within it. The caller decides what to do
with it: ``scandet train`` draws a progress bar, a task of the service's worker pool
publishes it to the job (:mod:`workers.task_progress`). None reports nothing.
"""

from __future__ import annotations

from collections.abc import Callable

#: ``progress(stage, done, total)``.
Progress = Callable[[str, int, int], None]


def counter(progress: Progress | None, stage: str, total: int) -> Callable[[int], None] | None:
    """A ``step(n)`` that adds ``n`` to what is done of ``stage`` (of ``total``) and
    reports it: the counting callback that :func:`~models.sim.presets.generate` calls.
    None without ``progress``."""
    if progress is None:
        return None
    done = 0

    def step(n: int = 1) -> None:
        nonlocal done
        done += int(n)
        progress(stage, done, total)

    return step


def tracked(items, progress: Progress | None, stage: str):
    """Yield ``items`` and report each one done to ``progress`` (as ``stage``) once the
    loop body that took it has finished, ``continue`` included."""
    items = list(items)
    for done, item in enumerate(items, 1):
        yield item
        if progress is not None:
            progress(stage, done, len(items))
