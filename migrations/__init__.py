"""Alembic migrations of the scandet database (run by :mod:`app.migrate`)."""
