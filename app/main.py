"""The FastAPI application factory."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib.metadata import PackageNotFoundError, version

from distributed import Client
from fastapi import FastAPI
from fastapi.routing import APIRoute

from app.api.body_limit import JsonBodyLimit
from app.api.errors import install_error_handlers
from app.api.routes import (
    datasets,
    detections,
    detectors,
    evaluations,
    frames,
    health,
    jobs,
    scans,
)
from app.blobstore import BlobStore
from app.db import create_db_engine, create_session_factory
from app.dispatcher import Dispatcher
from app.migrate import upgrade_database
from app.services.detectors import start_service_jobs
from app.settings import Settings, get_settings
from workers.pool import start_pool
from workers.tasks import remove_scratch_files

API_PREFIX = "/v1"

DESCRIPTION = """\
Detection service for indoor 3-D laser scans: upload polar scans (.npz) and get their
bearing-angle, depth, reflectance and mask images and their point clouds; detect chairs,
monitors, desks and sofas in them with stored, versioned detectors. Detection runs in a
worker pool (a local Dask cluster, or the one SCANDET_DASK_SCHEDULER names). At its first
start the service trains the `default` detector on a simulated dataset (a few minutes;
see GET /v1/jobs); detection requests get 503 with Retry-After until it is ready.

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


def create_app(settings: Settings | None = None, pool: Client | None = None) -> FastAPI:
    """The scandet API, configured by ``settings`` (default: :func:`get_settings`).
    ``pool``, a client of a running Dask cluster, replaces the pool the settings name and
    is left running at shutdown (tests share one).

    Building the app touches nothing on disk. Its lifespan (startup) migrates the
    database to the newest revision, creates the blob and detector folders (removing
    what a crash left half-written in the latter), starts the worker pool and the
    start-up jobs (:func:`~app.services.detectors.start_service_jobs`); shutdown stops
    the pool, then closes the database connections.
    """
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Blocking calls are fine here: no request is served before startup ends.
        upgrade_database(settings.database_url)
        blobs = BlobStore(settings.blob_dir)
        blobs.ensure_root()
        settings.detector_dir.mkdir(parents=True, exist_ok=True)
        remove_scratch_files(settings.detector_dir)
        engine = create_db_engine(settings.database_url, settings.sqlite_busy_timeout_ms)
        app.state.engine = engine
        app.state.session_factory = create_session_factory(engine)
        app.state.blobs = blobs
        # In a thread: the synchronous Dask client must not start inside this event loop.
        client = pool or await asyncio.to_thread(
            start_pool, settings.dask_scheduler, settings.pool_workers
        )
        dispatcher = Dispatcher(client, app.state.session_factory, owns_pool=pool is None)
        app.state.dispatcher = dispatcher
        try:
            await asyncio.to_thread(
                start_service_jobs, app.state.session_factory, dispatcher, settings
            )
            yield
        finally:
            await asyncio.to_thread(dispatcher.close)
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
    app.include_router(detections.router, prefix=API_PREFIX)
    app.include_router(detectors.router, prefix=API_PREFIX)
    app.include_router(datasets.router, prefix=API_PREFIX)
    app.include_router(evaluations.router, prefix=API_PREFIX)
    app.include_router(jobs.router, prefix=API_PREFIX)
    app.include_router(frames.router, prefix=API_PREFIX)
    install_error_handlers(app)
    app.add_middleware(JsonBodyLimit, max_bytes=settings.max_json_bytes)
    return app
