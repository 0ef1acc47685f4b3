"""The FastAPI application factory."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib.metadata import PackageNotFoundError, version

from fastapi import FastAPI
from fastapi.routing import APIRoute

from app.api.errors import install_error_handlers
from app.api.routes import health, scans
from app.blobstore import BlobStore
from app.db import create_db_engine, create_session_factory
from app.migrate import upgrade_database
from app.settings import Settings, get_settings

API_PREFIX = "/v1"

DESCRIPTION = """\
Detection service for indoor 3-D laser scans: upload polar scans (.npz) and get their
bearing-angle, depth, reflectance and mask images and their point clouds.

Errors are JSON `{"detail": ...}`. A rejected scan upload (422) has
`{"detail": {"field": "<npz key or 'file'>", "message": "<key>: <what is wrong>"}}`;
a request parameter that fails validation (422) has FastAPI's list
`{"detail": [{"loc", "msg", "type"}]}`; every other error has `{"detail": "<sentence>"}`.
"""


def _package_version() -> str:
    try:
        return version("scandet")
    except PackageNotFoundError:
        # Running from a source tree that was never installed.
        return "0.1.0"


def _operation_id(route: APIRoute) -> str:
    return f"{route.tags[0]}-{route.name}"


def create_app(settings: Settings | None = None) -> FastAPI:
    """The scandet API, configured by ``settings`` (default: :func:`get_settings`).

    Building the app touches nothing on disk. Its lifespan (startup) migrates the
    database to the newest revision and creates the blob folder; shutdown closes the
    database connections.
    """
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Blocking calls are fine here: no request is served before startup ends.
        upgrade_database(settings.database_url)
        blobs = BlobStore(settings.blob_dir)
        blobs.ensure_root()
        engine = create_db_engine(settings.database_url, settings.sqlite_busy_timeout_ms)
        app.state.engine = engine
        app.state.session_factory = create_session_factory(engine)
        app.state.blobs = blobs
        try:
            yield
        finally:
            engine.dispose()

    app = FastAPI(
        title="scandet",
        version=_package_version(),
        description=DESCRIPTION,
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
    )
    app.state.settings = settings
    app.include_router(health.router, prefix=API_PREFIX)
    app.include_router(scans.router, prefix=API_PREFIX)
    install_error_handlers(app)
    return app
