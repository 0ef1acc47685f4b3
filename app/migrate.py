"""Run the Alembic migrations from Python (the service does it at startup).

The Alembic project lives in the ``migrations`` package next to ``app``; its
``alembic.ini`` is found through the package, so this works from any directory and
from an installed wheel.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection

import migrations

MIGRATIONS_DIR = Path(migrations.__file__).resolve().parent


def alembic_config(database_url: str | None = None) -> Config:
    """Alembic's config for our migrations, aimed at ``database_url`` when given
    (otherwise ``migrations/env.py`` reads the URL from the settings)."""
    config = Config(MIGRATIONS_DIR / "alembic.ini")
    if database_url is not None:
        config.attributes["database_url"] = database_url
    return config


def upgrade_database(database_url: str) -> None:
    """Bring the database at ``database_url`` to the newest revision (``upgrade head``)."""
    command.upgrade(alembic_config(database_url), "head")


@lru_cache(maxsize=1)
def head_revisions() -> frozenset[str]:
    """The newest revision(s) the migration scripts define (read once per process)."""
    return frozenset(ScriptDirectory.from_config(alembic_config()).get_heads())


def current_revisions(connection: Connection) -> frozenset[str]:
    """The revision(s) the database behind ``connection`` is at (empty if unmigrated)."""
    return frozenset(MigrationContext.configure(connection).get_current_heads())
