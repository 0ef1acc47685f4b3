"""Queries on the ``scans`` table."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.repositories import insert_if_absent
from app.tables import ScanRow


def get(session: Session, scan_id: str) -> ScanRow | None:
    return session.get(ScanRow, scan_id)


def add_if_absent(session: Session, row: ScanRow) -> bool:
    """Insert ``row`` unless a scan with its id exists; True if it was inserted
    (:func:`~app.repositories.insert_if_absent`)."""
    return insert_if_absent(session, row, lambda: get(session, row.id))


def list_page(session: Session, limit: int, offset: int) -> list[ScanRow]:
    """Scans oldest first (ties by id), ``limit`` rows after skipping ``offset``."""
    query = select(ScanRow).order_by(ScanRow.created_at, ScanRow.id).limit(limit).offset(offset)
    return list(session.scalars(query))


def count(session: Session) -> int:
    return session.scalar(select(func.count()).select_from(ScanRow)) or 0
