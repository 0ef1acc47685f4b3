"""Run the API with uvicorn (``scandet serve``)."""

from __future__ import annotations

import uvicorn

from app.main import create_app
from app.settings import Settings, get_settings


def serve(settings: Settings | None = None) -> None:
    """Serve the API on ``settings.host:settings.port`` until interrupted.

    One server process: SQLite has one writer, and the startup migration must not race
    another process. Detection and training run in the worker pool; image endpoints
    run in the server's thread pool.
    """
    settings = settings or get_settings()
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, workers=1)
