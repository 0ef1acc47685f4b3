"""Queries on the ``datasets`` and ``dataset_items`` tables."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.tables import DatasetItemRow, DatasetRow


def get(session: Session, name: str) -> DatasetRow | None:
    return session.scalars(select(DatasetRow).where(DatasetRow.name == name)).first()


def list_all(session: Session) -> list[DatasetRow]:
    return list(session.scalars(select(DatasetRow).order_by(DatasetRow.name)))


def get_item(session: Session, dataset_id: int, name: str) -> DatasetItemRow | None:
    query = select(DatasetItemRow).where(
        DatasetItemRow.dataset_id == dataset_id, DatasetItemRow.name == name
    )
    return session.scalars(query).first()


def items(session: Session, dataset_id: int) -> list[DatasetItemRow]:
    """The dataset's items by name."""
    query = select(DatasetItemRow).where(DatasetItemRow.dataset_id == dataset_id)
    return list(session.scalars(query.order_by(DatasetItemRow.name)))
