"""Queries on the ``detections`` table (stored detection results)."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.tables import DetectionRow


def add(session: Session, row: DetectionRow) -> DetectionRow:
    """Insert ``row``; its id is set on return."""
    session.add(row)
    session.flush()
    return row


def for_scan(session: Session, scan_id: str) -> list[DetectionRow]:
    """The results stored for ``scan_id``, oldest first."""
    query = select(DetectionRow).where(DetectionRow.scan_id == scan_id)
    return list(session.scalars(query.order_by(DetectionRow.created_at, DetectionRow.id)))
