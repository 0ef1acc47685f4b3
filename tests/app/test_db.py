import sqlite3

from sqlalchemy import text

from app.db import create_db_engine
from app.migrate import upgrade_database


def test_sqlite_connections_use_wal_busy_timeout_and_foreign_keys(make_settings):
    settings = make_settings(sqlite_busy_timeout_ms=1234)
    engine = create_db_engine(settings.database_url, settings.sqlite_busy_timeout_ms)
    try:
        with engine.connect() as connection:
            assert connection.execute(text("PRAGMA journal_mode")).scalar() == "wal"
            assert connection.execute(text("PRAGMA busy_timeout")).scalar() == 1234
            assert connection.execute(text("PRAGMA foreign_keys")).scalar() == 1
    finally:
        engine.dispose()


def test_the_database_file_itself_is_in_wal_mode(settings):
    upgrade_database(settings.database_url)
    # A plain sqlite3 connection, no pragma of ours: WAL persists in the file.
    path = settings.data_dir / "scandet.db"
    with sqlite3.connect(path) as connection:
        assert connection.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_a_sqlite_file_in_a_missing_folder_gets_its_folder(tmp_path):
    engine = create_db_engine(f"sqlite:///{tmp_path / 'a' / 'b' / 'x.db'}")
    try:
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
    finally:
        engine.dispose()
    assert (tmp_path / "a" / "b" / "x.db").is_file()
