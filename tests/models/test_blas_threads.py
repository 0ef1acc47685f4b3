"""The fits made of many small linear-algebra problems hold BLAS to one thread while they
run (threadpoolctl), and give the caller's thread count back afterwards."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_info, threadpool_limits

import models.reclassify.boosting as boosting
import models.rgbd.fusion as fusion
from models.detection.jointboost import JointBoostClassifier
from models.reclassify.boosting import RUSSMOTEBoostClassifier
from models.rgbd.fusion import RejectingMLPClassifier


def blas_threads() -> set[int]:
    return {info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"}


@pytest.fixture
def two_threads():
    if not blas_threads():
        pytest.skip("no BLAS library that threadpoolctl can see")
    with threadpool_limits(limits=2, user_api="blas"):
        if blas_threads() != {2}:
            pytest.skip("BLAS cannot run on 2 threads here")
        yield


def recording(base: type, seen: list) -> type:
    """``base`` whose ``fit`` first appends the BLAS thread counts to ``seen``."""

    class Recording(base):
        def fit(self, *args, **kwargs):
            seen.append(blas_threads())
            return super().fit(*args, **kwargs)

    return Recording


@pytest.fixture
def problem():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(120, 6))
    y = (X[:, 0] + 0.3 * rng.normal(size=120) > 0.8).astype(int)
    return X, y


def test_jointboost_fit(two_threads, problem):
    X, y = problem
    seen = []
    JointBoostClassifier(n_rounds=3, n_thresholds=8).fit(
        X, y, progress=lambda *_: seen.append(blas_threads())
    )
    assert seen and all(threads == {1} for threads in seen)
    assert blas_threads() == {2}


def test_rus_smoteboost_fit(two_threads, problem, monkeypatch):
    X, y = problem
    seen = []
    base = recording(LogisticRegression, seen)
    monkeypatch.setattr(boosting, "base_learner", lambda name, random_state=None: base())
    RUSSMOTEBoostClassifier(n_rounds=4, random_state=0).fit(X, y)
    assert len(seen) == 4 and all(threads == {1} for threads in seen)
    assert blas_threads() == {2}


def test_rejecting_mlp_fit(two_threads, problem, monkeypatch):
    X, y = problem
    seen = []
    monkeypatch.setattr(fusion, "StandardScaler", recording(StandardScaler, seen))
    RejectingMLPClassifier(random_state=0).fit(X, y)
    assert seen == [{1}]
    assert blas_threads() == {2}
