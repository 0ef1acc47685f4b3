"""All database queries, one module per table. Repositories flush, never commit."""

from __future__ import annotations

from collections.abc import Callable

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session


def insert_if_absent(session: Session, row, existing: Callable[[], object]) -> bool:
    """Insert ``row`` unless its primary key is taken; True if it was inserted.

    The insert runs in a savepoint, so when a concurrent request stored the same row
    first (``existing()`` finds it), only the savepoint is rolled back and the caller's
    transaction goes on.
    """
    try:
        with session.begin_nested():
            session.add(row)
    except IntegrityError:
        if existing() is None:
            raise
        return False
    return True
