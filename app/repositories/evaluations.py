"""Queries on the ``evaluations`` table."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.tables import EvaluationRow


def get(session: Session, evaluation_id: int) -> EvaluationRow | None:
    return session.get(EvaluationRow, evaluation_id)


def list_all(session: Session) -> list[EvaluationRow]:
    """Every evaluation, newest first."""
    query = select(EvaluationRow).order_by(EvaluationRow.created_at.desc(), EvaluationRow.id)
    return list(session.scalars(query))
