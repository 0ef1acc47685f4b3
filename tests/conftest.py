"""Shared test fixtures: where the real captures live, seeded generators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
REAL_DATA = REPO_ROOT.parent / "shared" / "data" / "real"


@pytest.fixture
def real_data() -> Path:
    """``../shared/data/real``; the test is skipped when it is absent (a user's clone)."""
    if not REAL_DATA.is_dir():
        pytest.skip(f"real captures not available at {REAL_DATA}")
    return REAL_DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261215)
