"""Database engine, sessions and the request-scoped session dependency.

SQLite gets three pragmas on every new connection: WAL (readers never block the
writer), a busy timeout (a writer waits for the lock instead of failing at once) and
foreign keys (SQLite ignores them unless asked). SQLAlchemy, not the ``sqlite3``
driver, emits ``BEGIN``: the driver's legacy mode skips it before SELECT and DDL, which
breaks savepoints and transactional migrations.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from fastapi import Request
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker


def _configure_sqlite(engine: Engine, busy_timeout_ms: int) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection, _connection_record) -> None:
        # Autocommit at the driver level: SQLAlchemy's "begin" hook below owns BEGIN.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        try:
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
            cursor.execute("PRAGMA foreign_keys=ON")
        finally:
            cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection) -> None:
        connection.exec_driver_sql("BEGIN")


def create_db_engine(database_url: str, sqlite_busy_timeout_ms: int = 5000) -> Engine:
    """An engine for ``database_url``; for a SQLite file, also creates its folder.

    ``sqlite_busy_timeout_ms`` is how long a SQLite connection waits for a lock, ms.
    """
    url = make_url(database_url)
    if url.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True)
    Path(url.database).parent.mkdir(parents=True, exist_ok=True)
    # Sessions move between the event loop's worker threads; SQLite's own
    # same-thread check would refuse that although each connection is used serially.
    engine = create_engine(url, connect_args={"check_same_thread": False})
    _configure_sqlite(engine, sqlite_busy_timeout_ms)
    return engine


def create_session_factory(engine: Engine) -> sessionmaker[Session]:
    """Sessions bound to ``engine``; objects stay readable after the commit."""
    return sessionmaker(bind=engine, expire_on_commit=False)


def get_db(request: Request) -> Iterator[Session]:
    """One session per request: committed when the endpoint succeeds, else rolled back.

    Services and repositories never commit; this is the only place that does, but for
    the endpoints that wait on the worker pool, which commit before waiting
    (:mod:`app.api.routes.detections`). Declared
    with ``scope="function"`` (see :mod:`app.api.deps`) so the commit happens before
    the response is sent, and a failed commit becomes an error response.
    """
    session_factory: sessionmaker[Session] = request.app.state.session_factory
    with session_factory() as session:
        try:
            yield session
        except BaseException:
            session.rollback()
            raise
        session.commit()
