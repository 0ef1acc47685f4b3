import uvicorn
from fastapi import FastAPI

from app.server import serve


def test_serve_runs_one_uvicorn_worker_on_the_configured_address(make_settings, monkeypatch):
    calls = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **options: calls.append((app, options)))
    serve(make_settings(host="0.0.0.0", port=9123))
    [(app, options)] = calls
    assert isinstance(app, FastAPI)
    assert app.state.settings.port == 9123
    assert options == {"host": "0.0.0.0", "port": 9123, "workers": 1}
