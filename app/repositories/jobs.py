"""Queries on the ``jobs`` table."""

from __future__ import annotations

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.tables import JobRow, utc_now

RUNNING, SUCCEEDED, FAILED = "running", "succeeded", "failed"


def get(session: Session, job_id: str) -> JobRow | None:
    return session.get(JobRow, job_id)


def latest(session: Session, kind: str) -> JobRow | None:
    """The newest job of ``kind``."""
    query = select(JobRow).where(JobRow.kind == kind)
    return session.scalars(query.order_by(JobRow.created_at.desc()).limit(1)).first()


def fail_running(session: Session, reason: str) -> int:
    """Mark every running job failed with ``reason``; returns how many there were."""
    query = (
        update(JobRow)
        .where(JobRow.status == RUNNING)
        .values(status=FAILED, error=reason, finished_at=utc_now())
    )
    return session.execute(query).rowcount


def list_page(session: Session, limit: int, offset: int) -> list[JobRow]:
    """Jobs newest first (ties by id), ``limit`` rows after skipping ``offset``."""
    query = select(JobRow).order_by(JobRow.created_at.desc(), JobRow.id)
    return list(session.scalars(query.limit(limit).offset(offset)))


def count(session: Session) -> int:
    return session.scalar(select(func.count()).select_from(JobRow)) or 0
