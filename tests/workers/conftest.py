"""Shared by the experiment tests: a reduced ``scandet experiment`` run."""

from __future__ import annotations

import json

import cv2
import pytest

from app.cli import main


@pytest.fixture
def run_experiment(tmp_path_factory, tmp_path, monkeypatch):
    """``run_experiment(name) -> dict``: ``scandet experiment NAME --reduced`` into this
    test's folder, with the experiments' dataset cache shared by the session (so the
    small presets are simulated once); checks that its PNG is readable and returns its
    ``NAME.json``."""
    monkeypatch.setenv("SCANDET_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))

    def run(name: str) -> dict:
        assert main(["experiment", name, "--out", str(tmp_path), "--reduced", "--quiet"]) == 0
        assert cv2.imread(str(tmp_path / f"{name}.png")) is not None
        return json.loads((tmp_path / f"{name}.json").read_text())

    return run


@pytest.fixture(scope="session")
def fusion_series1(tmp_path_factory):
    """The first 42 ``fusion`` samples (paper 001's first series: 7 objects of cabinet,
    chair and sofa, 6 views, 4 frames each), in the cache ``run_experiment`` uses, so
    the reduced ``fusion`` experiment finds it there."""
    from workers.experiments.datasets import ensure_preset

    return ensure_preset(
        "fusion", 0, 42, root=tmp_path_factory.getbasetemp() / "cache" / "datasets"
    )
