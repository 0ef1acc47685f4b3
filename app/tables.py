"""SQLAlchemy tables of the service (the schema the migrations build).

The constraint naming convention gives every index and constraint a stable name, which
SQLite batch migrations need to find, drop and recreate them.
"""

from __future__ import annotations

from datetime import UTC, datetime

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    Integer,
    MetaData,
    String,
    TypeDecorator,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

#: Length of a SHA-256 digest in hex: scan ids and blob keys.
SHA256_HEX_LENGTH = 64


class UTCDateTime(TypeDecorator):
    """A timezone-aware UTC datetime, stored naive (SQLite keeps no time zone)."""

    impl = DateTime
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetimes are ambiguous; pass a UTC-aware one")
        return value.astimezone(UTC).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC)


def utc_now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)


class ScanRow(Base):
    """An uploaded scan. Its id is the SHA-256 of the uploaded bytes (the blob key)."""

    __tablename__ = "scans"

    id: Mapped[str] = mapped_column(String(SHA256_HEX_LENGTH), primary_key=True)
    blob_key: Mapped[str] = mapped_column(String(SHA256_HEX_LENGTH))
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    n_rot: Mapped[int] = mapped_column(Integer)
    n_beam: Mapped[int] = mapped_column(Integer)
    valid_fraction: Mapped[float] = mapped_column(Float)
    metadata_json: Mapped[dict] = mapped_column("metadata", JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, index=True)
