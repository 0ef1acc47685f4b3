"""Whether the service can do its work: database reachable and migrated, blobs writable,
workers in the pool."""

from __future__ import annotations

from sqlalchemy import Engine, text
from sqlalchemy.exc import SQLAlchemyError

from app.blobstore import BlobStore
from app.dispatcher import Dispatcher
from app.migrate import current_revisions, head_revisions
from workers.pool import pool_workers


def readiness_problems(engine: Engine, blobs: BlobStore, dispatcher: Dispatcher) -> list[str]:
    """One sentence per problem found; an empty list means ready."""
    problems = []
    try:
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
            current = current_revisions(connection)
    except SQLAlchemyError as exc:
        problems.append(f"database unreachable: {getattr(exc, 'orig', None) or exc}")
    else:
        heads = head_revisions()
        if current != heads:
            problems.append(
                f"database schema is at revision {sorted(current) or 'none'}, "
                f"expected {sorted(heads)}"
            )
    try:
        blobs.check_writable()
    except OSError as exc:
        problems.append(f"blob store {blobs.root} is not writable: {exc.strerror or exc}")
    try:
        if pool_workers(dispatcher.client) == 0:
            problems.append("the worker pool has no workers")
    except OSError as exc:
        problems.append(f"the worker pool's scheduler is unreachable: {exc}")
    return problems
