"""Fixtures for the service tests: fresh settings in tmp_path, a database built by the
real migrations, a shared worker pool, a live TestClient, small scans written with
``np.savez``, and a small simulated dataset with a detector trained on it."""

from __future__ import annotations

import io
import os
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pytest
from distributed import Client
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.cli import main
from app.db import create_db_engine
from app.main import create_app
from app.migrate import upgrade_database
from app.settings import Settings, get_settings
from app.tables import ScanRow
from models.sim.presets import generate
from workers.pool import start_pool, stop_pool


@pytest.fixture(autouse=True)
def _isolated_environment(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No SCANDET_* variable of the developer's shell reaches a test's settings."""
    for name in list(os.environ):
        if name.startswith("SCANDET_"):
            monkeypatch.delenv(name)
    get_settings.cache_clear()
    yield
    get_settings.cache_clear()


@pytest.fixture
def make_settings(tmp_path: Path) -> Callable[..., Settings]:
    """Settings rooted in this test's tmp_path, without the start-up training of the
    default detector; keyword arguments override fields."""

    def make(**overrides) -> Settings:
        return Settings(data_dir=tmp_path / "data", **{"bootstrap_detector": False, **overrides})

    return make


@pytest.fixture(scope="session")
def pool() -> Iterator[Client]:
    """One local worker pool (a worker process) shared by the service tests."""
    client = start_pool(n_workers=1)
    yield client
    stop_pool(client)


@pytest.fixture
def settings(make_settings) -> Settings:
    return make_settings()


@pytest.fixture
def make_client(make_settings, pool) -> Iterator[Callable[..., TestClient]]:
    """A started TestClient on a database built by the real migrations."""
    with ExitStack() as started:

        def make(**overrides) -> TestClient:
            settings = make_settings(**overrides)
            upgrade_database(settings.database_url)
            # Entering the client runs the app's lifespan (startup, then shutdown).
            return started.enter_context(TestClient(create_app(settings, pool=pool)))

        yield make


@pytest.fixture
def client(make_client) -> TestClient:
    return make_client()


@pytest.fixture
def stored(settings: Settings) -> Callable[[], tuple[int, list[Path]]]:
    """Reads what the service has stored: (number of scan rows, blob files)."""

    def read() -> tuple[int, list[Path]]:
        engine = create_db_engine(settings.database_url)
        try:
            with engine.connect() as connection:
                rows = connection.scalar(select(func.count()).select_from(ScanRow))
        finally:
            engine.dispose()
        blobs = [path for path in settings.blob_dir.rglob("*") if path.is_file()]
        return rows, blobs

    return read


def npz_bytes(**arrays) -> bytes:
    """An .npz archive in memory, written by ``np.savez`` as a client would."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


@pytest.fixture
def make_npz() -> Callable[..., bytes]:
    return npz_bytes


@pytest.fixture
def scan_arrays() -> dict[str, np.ndarray]:
    """A small valid scan: 7 rotations x 5 beams, three missing returns, reflectance.

    ``theta`` increases in the file, so images flip it (row 0 = highest theta).
    """
    rng = np.random.default_rng(7)
    n_rot, n_beam = 7, 5
    ranges = rng.uniform(1.0, 4.0, size=(n_rot, n_beam)).astype(np.float32)
    ranges[0, 0] = 0.0
    ranges[3, 2] = np.nan
    ranges[6, 4] = np.inf
    return {
        "range": ranges,
        "theta": np.linspace(-0.3, 0.3, n_beam),
        "phi": np.linspace(0.0, 0.6, n_rot),
        "reflectance": rng.integers(0, 1000, size=(n_rot, n_beam)).astype(np.uint16),
    }


@pytest.fixture
def scan_bytes(scan_arrays) -> bytes:
    return npz_bytes(**scan_arrays)


#: A detector small enough to train in seconds: ``scandet train`` options and the same
#: as ``train_detector`` options (``SCANDET_BOOTSTRAP_TRAINING``).
SMALL_TRAINING_ARGS = ["--fragments", "200", "--rounds", "20", "--thresholds", "32"]
SMALL_TRAINING_ARGS += ["--bootstrap", "0", "--reclassify-rounds", "10"]
SMALL_TRAINING = {"n_fragments": 200, "n_rounds": 20, "n_thresholds": 32, "bootstrap_rounds": 0}
SMALL_TRAINING["reclassify"] = {"n_rounds": 10}


@pytest.fixture(scope="session")
def small_args() -> list[str]:
    return list(SMALL_TRAINING_ARGS)


@pytest.fixture(scope="session")
def small_training() -> dict:
    return {**SMALL_TRAINING, "reclassify": dict(SMALL_TRAINING["reclassify"])}


@pytest.fixture(scope="session")
def dataset(tmp_path_factory) -> Path:
    """12 simulated dut3d scans: scan0000-0008 to train, scan0009-0011 to test."""
    folder = tmp_path_factory.mktemp("dut3d")
    generate("dut3d", folder, seed=4, n_scenes=12, workers=1)
    (folder / "train.txt").write_text("".join(f"scan{i:04d}\n" for i in range(9)))
    (folder / "test.txt").write_text("".join(f"scan{i:04d}\n" for i in range(9, 12)))
    return folder


@pytest.fixture(scope="session")
def model(dataset, tmp_path_factory) -> Path:
    """A small two-stage detector trained on ``dataset`` by ``scandet train``."""
    path = tmp_path_factory.mktemp("model") / "model.npz"
    assert main(["train", str(dataset), "--out", str(path), "--quiet", *SMALL_TRAINING_ARGS]) == 0
    return path


@pytest.fixture
def wait_for_job() -> Callable[..., dict]:
    """``wait(client, job_id, timeout_s=300)``: the job once it is no longer running."""

    def wait(client: TestClient, job_id: str, timeout_s: float = 300) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            job = client.get(f"/v1/jobs/{job_id}").json()
            if job["status"] != "running":
                return job
            time.sleep(0.5)
        raise AssertionError(f"job {job_id} still running after {timeout_s} s")

    return wait
