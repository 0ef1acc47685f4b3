from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import Column, Integer, MetaData, Table, text

from app.db import create_db_engine
from app.migrate import alembic_config, current_revisions, head_revisions, upgrade_database
from app.tables import Base


@pytest.fixture
def engine(settings):
    upgrade_database(settings.database_url)
    engine = create_db_engine(settings.database_url)
    yield engine
    engine.dispose()


def test_migrated_schema_matches_the_table_metadata(engine):
    with engine.connect() as connection:
        diffs = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    assert diffs == []


def test_the_comparison_does_see_a_difference(engine):
    # Guards the test above against comparing nothing with nothing.
    other = MetaData()
    for table in Base.metadata.tables.values():
        table.to_metadata(other)
    Table("extra", other, Column("id", Integer, primary_key=True))
    with engine.connect() as connection:
        diffs = compare_metadata(MigrationContext.configure(connection), other)
    assert [diff[0] for diff in diffs] == ["add_table"]


def test_database_is_at_head_and_upgrading_again_is_a_no_op(settings, engine):
    upgrade_database(settings.database_url)
    # The head is the newest migration file (they are numbered 0001, 0002, ...).
    versions = Path(alembic_config(settings.database_url).get_main_option("script_location"))
    newest = max(path.name.split("_")[0] for path in (versions / "versions").glob("0*.py"))
    with engine.connect() as connection:
        assert current_revisions(connection) == head_revisions() == {newest}


def test_the_newest_migration_keeps_the_rows_before_it(settings, engine):
    """Down one revision and up again: what the older schema held is still there."""
    config = alembic_config(settings.database_url)
    command.downgrade(config, "-1")
    with engine.begin() as connection:
        connection.execute(
            text(
                "INSERT INTO jobs (id, kind, status, params, created_at) "
                "VALUES ('j1', 'train-detector', 'succeeded', '{}', '2026-12-18 00:00:00')"
            )
        )
    upgrade_database(settings.database_url)
    with engine.connect() as connection:
        rows = connection.execute(text("SELECT id, kind, status FROM jobs")).all()
    assert [tuple(row) for row in rows] == [("j1", "train-detector", "succeeded")]


def test_downgrade_to_base_and_back(settings, engine):
    command.downgrade(alembic_config(settings.database_url), "base")
    with engine.connect() as connection:
        assert current_revisions(connection) == set()
        for table in Base.metadata.tables:
            assert not engine.dialect.has_table(connection, table)
    upgrade_database(settings.database_url)
    with engine.connect() as connection:
        for table in ("scans", "jobs", "detectors", "detections"):
            assert engine.dialect.has_table(connection, table)


def test_naming_convention_names_the_constraints(engine):
    with engine.connect() as connection:
        pk = engine.dialect.get_pk_constraint(connection, "scans")
        indexes = engine.dialect.get_indexes(connection, "scans")
    assert pk["name"] == "pk_scans"
    assert [index["name"] for index in indexes] == ["ix_scans_created_at"]
