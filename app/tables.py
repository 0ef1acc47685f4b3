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
    ForeignKey,
    Integer,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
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


class JobRow(Base):
    """A long task run by the worker pool (training the default detector, ...).

    ``status`` goes ``running`` -> ``succeeded`` | ``failed``; a job found ``running``
    when the service starts was cut off by a stop and is marked ``failed``. ``progress``
    is its task's latest report, ``{stage, done, total, at}`` (:mod:`models.progress`).
    """

    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(32))
    status: Mapped[str] = mapped_column(String(16), index=True)
    params: Mapped[dict] = mapped_column(JSON)
    result: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    progress: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, index=True)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime, nullable=True)


class DetectorRow(Base):
    """An immutable detector version: ``NAME:VERSION`` and its files
    (``<detector_dir>/<npz_sha256>.npz`` + ``.json``)."""

    __tablename__ = "detectors"
    __table_args__ = (UniqueConstraint("name", "version"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(64), index=True)
    version: Mapped[int] = mapped_column(Integer)
    npz_sha256: Mapped[str] = mapped_column(String(SHA256_HEX_LENGTH))
    metadata_json: Mapped[dict] = mapped_column("metadata", JSON)
    job_id: Mapped[str | None] = mapped_column(ForeignKey("jobs.id"), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)


class DetectorAliasRow(Base):
    """A movable name for one version of a detector (``NAME:ALIAS``, e.g.
    ``default:production``)."""

    __tablename__ = "detector_aliases"
    __table_args__ = (UniqueConstraint("name", "alias"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(64))
    alias: Mapped[str] = mapped_column(String(64))
    version: Mapped[int] = mapped_column(Integer)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, onupdate=utc_now)


class DetectionRow(Base):
    """The stored result of one detector version on one scan (DESIGN.md's JSON)."""

    __tablename__ = "detections"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id"), index=True)
    detector_id: Mapped[int] = mapped_column(ForeignKey("detectors.id"))
    result: Mapped[dict] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)


class DatasetRow(Base):
    """A named set of annotated scans uploaded over HTTP, to train and evaluate on."""

    __tablename__ = "datasets"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(64), unique=True)
    #: Views per class the annotations' ``view=K`` count (K in 0..n_views-1).
    n_views: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)


class DatasetItemRow(Base):
    """One annotated scan of a dataset: a stored scan, its LabelMe document and split."""

    __tablename__ = "dataset_items"
    __table_args__ = (UniqueConstraint("dataset_id", "name"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    dataset_id: Mapped[int] = mapped_column(ForeignKey("datasets.id"), index=True)
    name: Mapped[str] = mapped_column(String(128))
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id"))
    annotation: Mapped[dict] = mapped_column(JSON)
    split: Mapped[str | None] = mapped_column(String(16), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)


class EvaluationRow(Base):
    """The report of a detector version on a dataset split; ``plots`` maps each PNG's
    name to its blob key."""

    __tablename__ = "evaluations"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    detector_id: Mapped[int] = mapped_column(ForeignKey("detectors.id"))
    dataset_id: Mapped[int] = mapped_column(ForeignKey("datasets.id"))
    split: Mapped[str] = mapped_column(String(16))
    protocol: Mapped[str] = mapped_column(String(16))
    report: Mapped[dict] = mapped_column(JSON)
    plots: Mapped[dict] = mapped_column(JSON)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, index=True)


class FrameRow(Base):
    """An uploaded RGB-D frame. Its id is the SHA-256 over its parts' names and SHA-256s
    (:func:`app.services.frames.frame_id`); ``parts`` maps each part to its blob key."""

    __tablename__ = "frames"

    id: Mapped[str] = mapped_column(String(SHA256_HEX_LENGTH), primary_key=True)
    width: Mapped[int] = mapped_column(Integer)
    height: Mapped[int] = mapped_column(Integer)
    parts: Mapped[dict] = mapped_column(JSON)
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, index=True)


class RecognitionRow(Base):
    """The stored result of one recognizer version on one frame."""

    __tablename__ = "recognitions"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    frame_id: Mapped[str] = mapped_column(ForeignKey("frames.id"), index=True)
    detector_id: Mapped[int] = mapped_column(ForeignKey("detectors.id"))
    result: Mapped[dict] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
