"""Queries on the ``detectors`` table (detector versions)."""

from __future__ import annotations

from sqlalchemy import func, insert, select
from sqlalchemy.orm import Session

from app.tables import DetectorAliasRow, DetectorRow, utc_now


def get(session: Session, name: str, version: int) -> DetectorRow | None:
    query = select(DetectorRow).where(DetectorRow.name == name, DetectorRow.version == version)
    return session.scalars(query).first()


def latest(session: Session, name: str) -> DetectorRow | None:
    """The highest version of ``name``."""
    query = select(DetectorRow).where(DetectorRow.name == name)
    return session.scalars(query.order_by(DetectorRow.version.desc()).limit(1)).first()


def add_next_version(session: Session, row: DetectorRow) -> DetectorRow:
    """Insert ``row`` as the next version of ``row.name`` (1 for a new name) and return
    it. The version is computed inside the INSERT, so concurrent writers (serialised by
    the database's write lock) never pick the same one."""
    highest = select(func.max(DetectorRow.version)).where(DetectorRow.name == row.name)
    values = {
        "name": row.name,
        "version": func.coalesce(highest.scalar_subquery(), 0) + 1,
        "npz_sha256": row.npz_sha256,
        "metadata_json": row.metadata_json,
        "job_id": row.job_id,
        "created_at": utc_now(),
    }
    new_id = session.scalar(insert(DetectorRow).values(values).returning(DetectorRow.id))
    return session.get(DetectorRow, new_id)


def list_all(session: Session) -> list[DetectorRow]:
    """Every version, by name, then version."""
    query = select(DetectorRow).order_by(DetectorRow.name, DetectorRow.version)
    return list(session.scalars(query))


def stored_digests(session: Session) -> set[str]:
    """The SHA-256 of every version's stored file (versions may share one)."""
    return set(session.scalars(select(DetectorRow.npz_sha256)))


def get_alias(session: Session, name: str, alias: str) -> DetectorAliasRow | None:
    query = select(DetectorAliasRow).where(
        DetectorAliasRow.name == name, DetectorAliasRow.alias == alias
    )
    return session.scalars(query).first()


def aliases(session: Session, name: str) -> list[DetectorAliasRow]:
    """The aliases of ``name``, by alias."""
    query = select(DetectorAliasRow).where(DetectorAliasRow.name == name)
    return list(session.scalars(query.order_by(DetectorAliasRow.alias)))
