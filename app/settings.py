"""Service configuration, read from ``SCANDET_*`` environment variables and validated.

Every field can be set as ``SCANDET_<FIELD>`` (e.g. ``SCANDET_DATA_DIR=/srv/scandet``)
or passed to ``Settings(...)`` directly. Relative paths are resolved against the
working directory when the settings are built, so a running service never depends on
a later ``chdir``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field, NonNegativeInt, PositiveInt, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError

MIB = 1 << 20
GIB = 1 << 30


def _default_database_url(data: dict) -> str:
    """SQLite file ``<data_dir>/scandet.db``."""
    return URL.create("sqlite", database=str(data["data_dir"] / "scandet.db")).render_as_string()


class Settings(BaseSettings):
    """Validated service settings; see the module docstring for how they are read."""

    model_config = SettingsConfigDict(env_prefix="SCANDET_", frozen=True)

    data_dir: Path = Field(
        default=Path("data"),
        description="Folder holding the default database and blob store; made absolute.",
    )
    database_url: str = Field(
        default_factory=_default_database_url,
        description="SQLAlchemy URL; defaults to the SQLite file <data_dir>/scandet.db.",
    )
    blob_dir: Path = Field(
        default_factory=lambda data: data["data_dir"] / "blobs",
        description="Root of the content-addressed blob store; defaults to <data_dir>/blobs.",
    )
    host: str = Field(default="127.0.0.1", min_length=1, description="Interface to bind.")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port to bind.")
    max_upload_bytes: PositiveInt = Field(
        default=256 * MIB, description="Largest accepted request body, bytes (else 413)."
    )
    max_uncompressed_bytes: PositiveInt = Field(
        default=GIB, description="Largest decompressed size of an uploaded .npz, bytes."
    )
    max_scan_cells: PositiveInt = Field(
        default=1 << 22,
        description="Largest accepted scan, n_rot x n_beam cells (else 422). Bounds the "
        "work of one image request: hole filling is linear in the cells, ~5 s at the default.",
    )
    sqlite_busy_timeout_ms: NonNegativeInt = Field(
        default=5000, description="How long SQLite waits for a lock before failing, ms."
    )

    @field_validator("data_dir", "blob_dir", mode="before")
    @classmethod
    def _reject_empty_path(cls, value: object) -> object:
        # Path("") silently means the working directory; an empty variable is a mistake.
        if isinstance(value, str) and not value.strip():
            raise ValueError("must not be empty")
        return value

    @field_validator("data_dir", "blob_dir")
    @classmethod
    def _resolve_directory(cls, value: Path) -> Path:
        value = value.expanduser().resolve()
        if value.exists() and not value.is_dir():
            raise ValueError(f"{value} exists and is not a directory")
        return value

    @field_validator("database_url")
    @classmethod
    def _check_database_url(cls, value: str) -> str:
        try:
            url = make_url(value)
        except ArgumentError as exc:
            raise ValueError(f"is not a valid SQLAlchemy URL: {value!r}") from exc
        if url.get_backend_name() == "sqlite" and url.database in (None, "", ":memory:"):
            # Each pooled connection would see its own empty in-memory database.
            raise ValueError("must name a SQLite file, not an in-memory database")
        return value


@lru_cache
def get_settings() -> Settings:
    """The settings from the environment, read once per process.

    :func:`app.main.create_app` falls back to this when given no settings; tests build
    their own ``Settings(...)`` and pass it to ``create_app`` instead (call
    ``get_settings.cache_clear()`` after changing the environment).
    """
    return Settings()
