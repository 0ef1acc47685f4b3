"""Queries on the ``scans`` table."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.tables import ScanRow


def get(session: Session, scan_id: str) -> ScanRow | None:
    return session.get(ScanRow, scan_id)


def add_if_absent(session: Session, row: ScanRow) -> bool:
    """Insert ``row`` unless a scan with its id exists; True if it was inserted.

    The insert runs in a savepoint, so when a concurrent request stored the same scan
    first, only the savepoint is rolled back and the caller's transaction goes on.
    """
    try:
        with session.begin_nested():
            session.add(row)
    except IntegrityError:
        if get(session, row.id) is None:
            raise
        return False
    return True


def list_page(session: Session, limit: int, offset: int) -> list[ScanRow]:
    """Scans oldest first (ties by id), ``limit`` rows after skipping ``offset``."""
    query = select(ScanRow).order_by(ScanRow.created_at, ScanRow.id).limit(limit).offset(offset)
    return list(session.scalars(query))


def count(session: Session) -> int:
    return session.scalar(select(func.count()).select_from(ScanRow)) or 0
