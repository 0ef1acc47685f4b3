"""Queries on the ``detectors`` table (detector versions)."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.tables import DetectorAliasRow, DetectorRow


def get(session: Session, name: str, version: int) -> DetectorRow | None:
    query = select(DetectorRow).where(DetectorRow.name == name, DetectorRow.version == version)
    return session.scalars(query).first()


def latest(session: Session, name: str) -> DetectorRow | None:
    """The highest version of ``name``."""
    query = select(DetectorRow).where(DetectorRow.name == name)
    return session.scalars(query.order_by(DetectorRow.version.desc()).limit(1)).first()


def next_version(session: Session, name: str) -> int:
    """1 for a new name, else one more than its highest version."""
    highest = session.scalar(select(func.max(DetectorRow.version)).where(DetectorRow.name == name))
    return (highest or 0) + 1


def list_all(session: Session) -> list[DetectorRow]:
    """Every version, by name, then version."""
    query = select(DetectorRow).order_by(DetectorRow.name, DetectorRow.version)
    return list(session.scalars(query))


def get_alias(session: Session, name: str, alias: str) -> DetectorAliasRow | None:
    query = select(DetectorAliasRow).where(
        DetectorAliasRow.name == name, DetectorAliasRow.alias == alias
    )
    return session.scalars(query).first()


def aliases(session: Session, name: str) -> list[DetectorAliasRow]:
    """The aliases of ``name``, by alias."""
    query = select(DetectorAliasRow).where(DetectorAliasRow.name == name)
    return list(session.scalars(query.order_by(DetectorAliasRow.alias)))
