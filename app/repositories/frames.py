"""Queries on the ``frames`` and ``recognitions`` tables."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.repositories import insert_if_absent
from app.tables import FrameRow, RecognitionRow


def get(session: Session, frame_id: str) -> FrameRow | None:
    return session.get(FrameRow, frame_id)


def add_if_absent(session: Session, row: FrameRow) -> bool:
    """Insert ``row`` unless a frame with its id exists; True if it was inserted."""
    return insert_if_absent(session, row, lambda: get(session, row.id))


def add_recognition(session: Session, row: RecognitionRow) -> RecognitionRow:
    """Insert ``row``; its id is set on return."""
    session.add(row)
    session.flush()
    return row


def recognitions_of(session: Session, frame_id: str) -> list[RecognitionRow]:
    """The results stored for ``frame_id``, oldest first."""
    query = select(RecognitionRow).where(RecognitionRow.frame_id == frame_id)
    return list(session.scalars(query.order_by(RecognitionRow.created_at, RecognitionRow.id)))
