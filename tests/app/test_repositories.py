from datetime import UTC, datetime

import pytest
from sqlalchemy.exc import StatementError

from app.db import create_db_engine, create_session_factory
from app.migrate import upgrade_database
from app.repositories import scans as scans_repo
from app.tables import ScanRow


@pytest.fixture
def session_factory(settings):
    upgrade_database(settings.database_url)
    engine = create_db_engine(settings.database_url)
    yield create_session_factory(engine)
    engine.dispose()


def row(scan_id: str, when: datetime | None = None) -> ScanRow:
    return ScanRow(
        id=scan_id,
        blob_key=scan_id,
        size_bytes=10,
        n_rot=2,
        n_beam=3,
        valid_fraction=1.0,
        metadata_json={"n_rot": 2},
        created_at=when or datetime.now(UTC),
    )


def test_second_insert_of_the_same_id_loses_quietly(session_factory):
    scan_id = "a" * 64
    with session_factory() as first:
        assert scans_repo.add_if_absent(first, row(scan_id))
        first.commit()
    # A request that raced the first one: its insert conflicts, its transaction lives on.
    with session_factory() as second:
        assert not scans_repo.add_if_absent(second, row(scan_id))
        assert scans_repo.add_if_absent(second, row("b" * 64))
        second.commit()
    with session_factory() as check:
        assert scans_repo.count(check) == 2
        assert scans_repo.get(check, scan_id).metadata_json == {"n_rot": 2}


def test_created_at_round_trips_as_utc(session_factory):
    when = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC)
    with session_factory() as session:
        scans_repo.add_if_absent(session, row("c" * 64, when))
        session.commit()
    with session_factory() as session:
        assert scans_repo.get(session, "c" * 64).created_at == when


def test_list_page_is_oldest_first(session_factory):
    with session_factory() as session:
        for day, scan_id in ((3, "d"), (1, "e"), (2, "f")):
            scans_repo.add_if_absent(session, row(scan_id * 64, datetime(2026, 1, day, tzinfo=UTC)))
        session.commit()
        page = scans_repo.list_page(session, limit=2, offset=1)
    assert [r.id[0] for r in page] == ["f", "d"]


def test_naive_datetimes_are_refused(session_factory):
    with session_factory() as session, pytest.raises(StatementError, match="naive datetimes"):
        scans_repo.add_if_absent(session, row("9" * 64, datetime(2026, 1, 1)))
